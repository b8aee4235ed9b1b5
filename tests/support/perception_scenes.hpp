#pragma once
// Grasp-synthesis test scenes (tests/data/scenes/grasp_*.json) rendered by the ray-cast
// camera, the four-stage pipeline on them, and ground-truth geometry sampled from the scene
// (independent of the perception code) for checking grasps. Shared by tests/perception and
// bench/perception_bench.cpp.
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "youbot/core/frames.hpp"
#include "youbot/core/scene.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/perception/cloud/acquisition.hpp"
#include "youbot/perception/cloud/preprocessing.hpp"
#include "youbot/perception/grasp/grasp_generation.hpp"
#include "youbot/perception/grasp/grasp_selection.hpp"

namespace youbot::test {

/// The seed's grasp test cases 1–4, 6, 7 (chapter 7.5) and a cluttered scene.
inline const std::vector<std::string>& GraspSceneNames() {
  static const std::vector<std::string> names = {
      "grasp_small_cube", "grasp_bar", "grasp_concave", "grasp_small_sphere",
      "grasp_cube_on_cube", "grasp_cylinder_on_cube", "grasp_cluttered"};
  return names;
}

/// Seed figures (youbot-reference.md): total time [s] and admissible grasps of the same case.
struct SeedFigure {
  double seconds = 0;
  int grasps = 0;
};
inline SeedFigure SeedFigureFor(const std::string& name) {
  if (name == "grasp_small_cube") return {0.295, 258};
  if (name == "grasp_bar") return {1.04, 312};
  if (name == "grasp_concave") return {1.39, 417};
  if (name == "grasp_small_sphere") return {0.17, 646};
  if (name == "grasp_cube_on_cube") return {0.485, 688};
  if (name == "grasp_cylinder_on_cube") return {0.84, 873};
  if (name == "grasp_cluttered") return {0.08, 19};  // test case 8, cube between obstacles
  return {};
}

inline std::string ScenePath(const std::string& name) {
#ifdef YOUBOT_TEST_DATA_DIR
  return std::string(YOUBOT_TEST_DATA_DIR) + "/scenes/" + name + ".json";
#else
  return "tests/data/scenes/" + name + ".json";
#endif
}

/// Loads a test scene; throws on failure (a broken fixture is a bug).
inline core::Scene LoadTestScene(const std::string& name) {
  auto scene = hw::LoadSceneFile(ScenePath(name));
  if (!scene) throw std::runtime_error(name + ": " + scene.error().message);
  return *scene;
}

inline const core::SceneObject& FindObject(const core::Scene& scene, const std::string& id) {
  for (const auto& o : scene.objects) {
    if (o.id == id) return o;
  }
  throw std::runtime_error("no object " + id);
}

/// Base poses from which the default camera looks at p_WO: `n` poses on a circle arc around
/// the object (step 3 of the task chart), the first one straight from the scene's robot side.
inline std::vector<core::Pose2d> ViewPoses(const core::Scene& scene, const Eigen::Vector3d& p_WO,
                                           int n, double arc = 1.5 * M_PI) {
  const hw::CameraMount mount;
  // The optical axis meets the object's height this far ahead of the base centre.
  const double reach = mount.forward + (mount.height - p_WO.z()) / std::tan(mount.pitch);
  const double heading0 =
      std::atan2(p_WO.y() - scene.robot.y, p_WO.x() - scene.robot.x);
  std::vector<core::Pose2d> poses;
  for (int k = 0; k < n; ++k) {
    const double offset = n == 1 ? 0.0 : -0.5 * arc + arc * k / (n - 1);
    const double heading = heading0 + (k == 0 ? 0.0 : offset);
    poses.push_back({p_WO.x() - reach * std::cos(heading), p_WO.y() - reach * std::sin(heading),
                     heading});
  }
  return poses;
}

/// Renders the scene from each base pose and acquires the green target, merging the views
/// (ground-truth camera poses: registration is tested on its own).
inline core::Expected<perception::SegmentedClouds> AcquireViews(
    const core::Scene& scene, const std::vector<core::Pose2d>& poses, std::uint64_t seed = 42,
    const std::string& colour = "green") {
  hw::RaycastCameraConfig config;
  config.seed = seed;
  hw::RaycastCamera camera(scene, config);
  const perception::ColourFilter filter = perception::MakeDefaultColourFilters().at(colour);
  perception::SegmentedClouds merged;
  bool first = true;
  for (const core::Pose2d& pose : poses) {
    const core::RgbdFrame frame = camera.Render(hw::CalcCameraPose(pose));
    auto clouds = perception::AcquireClouds(frame, filter);
    if (!clouds) return clouds;
    if (first) {
      merged = std::move(*clouds);
      first = false;
    } else {
      perception::AppendCloud(clouds->target, &merged.target);
      perception::AppendCloud(clouds->obstacles, &merged.obstacles);
    }
  }
  return merged;
}

/// The four stages on one scene.
struct PipelineRun {
  perception::SegmentedClouds clouds;
  perception::OrientedCloud target;
  std::vector<perception::GraspCandidate> candidates;
  core::Expected<std::vector<perception::ScoredGrasp>> grasps =
      core::MakeError(core::ErrorCode::kInternal, "not run");
};

inline perception::GripperParams GripperFor(const core::Scene& scene) {
  perception::GripperParams g;
  g.finger_offset = scene.gripper_offset;
  return g;
}

inline PipelineRun RunGraspPipeline(const core::Scene& scene, perception::GraspAlgorithm algorithm,
                                    int views = 4, bool use_spatial_index = true,
                                    std::uint64_t seed = 42) {
  PipelineRun run;
  const Eigen::Vector3d p_WO = FindObject(scene, "target").X_WO.translation();
  const std::vector<core::Pose2d> poses = ViewPoses(scene, p_WO, views);
  auto clouds = AcquireViews(scene, poses, seed);
  if (!clouds) {
    run.grasps = tl::unexpected(clouds.error());
    return run;
  }
  run.clouds = std::move(*clouds);
  auto target = perception::PreprocessCloud(run.clouds.target);
  if (!target) {
    run.grasps = tl::unexpected(target.error());
    return run;
  }
  run.target = std::move(*target);
  perception::GenerationParams gen;
  gen.algorithm = algorithm;
  gen.gripper = GripperFor(scene);
  gen.use_spatial_index = use_spatial_index;
  run.candidates = perception::GenerateGrasps(run.target, gen);
  perception::SelectionParams sel;
  sel.gripper = gen.gripper;
  sel.X_WB_now = poses.front();
  sel.use_spatial_index = use_spatial_index;
  run.grasps = perception::SelectGrasps(engine::MakeYoubotArmModel(), run.candidates, run.target,
                                        run.clouds.obstacles.points, sel);
  return run;
}

/// Points on the true surface of one object, about `spacing` apart [m], in W.
inline Eigen::Matrix3Xd SampleObjectSurface(const core::SceneObject& object, double spacing) {
  std::vector<Eigen::Vector3d> pts;
  for (const core::ShapePart& part : object.parts) {
    const Eigen::Isometry3d X_WS = object.X_WO * part.X_OS;
    auto add = [&](const Eigen::Vector3d& p_S) { pts.push_back(X_WS * p_S); };
    auto grid = [&](double extent) { return std::max(2, static_cast<int>(std::ceil(extent / spacing)) + 1); };
    switch (part.kind) {
      case core::ShapeKind::kBox:
      case core::ShapeKind::kPrism: {
        const Eigen::Vector3d h = 0.5 * part.size;
        const int nx = grid(part.size.x()), ny = grid(part.size.y()), nz = grid(part.size.z());
        for (int i = 0; i < nx; ++i) {
          for (int j = 0; j < ny; ++j) {
            for (int k = 0; k < nz; ++k) {
              const Eigen::Vector3d f(-h.x() + 2 * h.x() * i / (nx - 1), -h.y() + 2 * h.y() * j / (ny - 1),
                                      -h.z() + 2 * h.z() * k / (nz - 1));
              const bool on_face = i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1;
              if (part.kind == core::ShapeKind::kBox) {
                if (on_face) add(f);
              } else {
                // Prism: scale x by the width left at this height (apex up), surfaces only.
                const double frac = 0.5 - f.z() / (2 * h.z());  // 1 at the base, 0 at the apex
                const Eigen::Vector3d g(f.x() * frac, f.y(), f.z());
                if (on_face) add(g);
              }
            }
          }
        }
        break;
      }
      case core::ShapeKind::kSphere: {
        const int n = std::max(50, static_cast<int>(4 * M_PI * part.radius * part.radius /
                                                    (spacing * spacing)));
        for (int i = 0; i < n; ++i) {
          const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - z * z);
          const double phi = i * 2.399963229728653;
          add(part.radius * Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z));
        }
        break;
      }
      case core::ShapeKind::kCylinder: {
        const int na = std::max(24, static_cast<int>(2 * M_PI * part.radius / spacing));
        const int nz = grid(part.length);
        for (int i = 0; i < na; ++i) {
          const double t = 2 * M_PI * i / na;
          for (int k = 0; k < nz; ++k) {
            add({part.radius * std::cos(t), part.radius * std::sin(t),
                 -0.5 * part.length + part.length * k / (nz - 1)});
          }
          for (double rr = 0; rr < part.radius; rr += spacing) {
            add({rr * std::cos(t), rr * std::sin(t), 0.5 * part.length});
            add({rr * std::cos(t), rr * std::sin(t), -0.5 * part.length});
          }
        }
        break;
      }
      case core::ShapeKind::kCompound: break;
    }
  }
  Eigen::Matrix3Xd out(3, static_cast<int>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) out.col(static_cast<int>(i)) = pts[i];
  return out;
}

}  // namespace youbot::test
