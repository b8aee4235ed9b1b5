#include "youbot/hw/raycast_camera.hpp"

#include <chrono>
#include <cmath>

#include <gtest/gtest.h>

namespace youbot::hw {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

core::SceneObject MakeObject(const std::string& id, core::ShapeKind kind, const Vector3d& p_WO,
                             const Vector3d& size, double radius = 0, double length = 0) {
  core::SceneObject o;
  o.id = id;
  o.kind = kind;
  core::ShapePart part;
  part.kind = kind;
  part.size = size;
  part.radius = radius;
  part.length = length;
  o.parts.push_back(part);
  o.X_WO.translation() = p_WO;
  o.colour = Vector3d(0.13, 0.67, 0.27);
  return o;
}

RaycastCameraConfig IdealConfig() {
  RaycastCameraConfig config;
  config.noise.enabled = false;
  return config;
}

TEST(CalcCameraPose, DefaultMountLooksAtTheFloorAheadPitchedDown) {
  const Isometry3d X_BC = CalcCameraPose(CameraMount{});
  EXPECT_NEAR(X_BC.translation().x(), 0.20, 1e-12);
  EXPECT_NEAR(X_BC.translation().z(), 0.50, 1e-12);
  const Vector3d z_C = X_BC.linear().col(2);  // optical axis
  EXPECT_NEAR(std::atan2(-z_C.z(), z_C.x()), 35 * kDeg, 1e-12);
  EXPECT_NEAR(X_BC.linear().col(0).y(), -1.0, 1e-12);  // image x = robot right
  // The centre ray meets the floor 0.5/tan(35°) ahead of the camera.
  RaycastCamera camera(core::Scene{}, IdealConfig());
  const auto hit = camera.CastRay(X_BC.translation(), z_C, 5.0);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->object, RayHit::kFloor);
  EXPECT_NEAR(hit->p_W.x(), 0.20 + 0.5 / std::tan(35 * kDeg), 1e-9);
}

TEST(MakeCameraIntrinsics, GivesTheRequestedFieldOfView) {
  const core::CameraIntrinsics k = MakeDefaultCameraIntrinsics();
  EXPECT_EQ(k.width, 320);
  EXPECT_EQ(k.height, 240);
  EXPECT_NEAR(2 * std::atan(0.5 * k.width / k.fx), 58 * kDeg, 1e-12);
  EXPECT_NEAR(2 * std::atan(0.5 * k.height / k.fy), 45 * kDeg, 1e-12);
}

TEST(RaycastCameraCastRay, HitsEveryShapeAtItsAnalyticDistance) {
  core::Scene scene;
  scene.objects.push_back(MakeObject("box", core::ShapeKind::kBox, {1, 0, 0.5}, {0.2, 0.4, 0.6}));
  scene.objects.push_back(MakeObject("ball", core::ShapeKind::kSphere, {1, 2, 0.5}, Vector3d::Zero(), 0.1));
  scene.objects.push_back(
      MakeObject("can", core::ShapeKind::kCylinder, {1, 4, 0.5}, Vector3d::Zero(), 0.05, 0.3));
  scene.objects.push_back(
      MakeObject("wedge", core::ShapeKind::kPrism, {1, 6, 0.5}, {0.2, 0.3, 0.1}));
  RaycastCamera camera(scene, IdealConfig());
  const Vector3d x = Vector3d::UnitX();
  const auto box = camera.CastRay({0, 0, 0.5}, x, 10);
  ASSERT_TRUE(box);
  EXPECT_EQ(box->object, 0);
  EXPECT_NEAR(box->distance, 0.9, 1e-12);
  EXPECT_TRUE(box->n_W.isApprox(-x));
  const auto ball = camera.CastRay({0, 2, 0.5}, x, 10);
  ASSERT_TRUE(ball);
  EXPECT_NEAR(ball->distance, 0.9, 1e-12);
  const auto can_side = camera.CastRay({0, 4, 0.5}, x, 10);
  ASSERT_TRUE(can_side);
  EXPECT_NEAR(can_side->distance, 0.95, 1e-12);
  const auto can_top = camera.CastRay({1, 4, 2}, -Vector3d::UnitZ(), 10);
  ASSERT_TRUE(can_top);
  EXPECT_NEAR(can_top->distance, 2 - 0.65, 1e-12);
  EXPECT_TRUE(can_top->n_W.isApprox(Vector3d::UnitZ()));
  // Prism: base 0.2 wide at z = 0.45, apex at z = 0.55. Along x at z = 0.5 the slanted face is
  // half-way: x = 1 − 0.05.
  const auto wedge = camera.CastRay({0, 6, 0.5}, x, 10);
  ASSERT_TRUE(wedge);
  EXPECT_NEAR(wedge->distance, 0.95, 1e-12);
  EXPECT_LT(wedge->n_W.x(), 0);
  EXPECT_GT(wedge->n_W.z(), 0);
  // Past the apex: nothing but the floor (ray points down slightly) / nothing at all.
  EXPECT_FALSE(camera.CastRay({0, 6, 0.56}, x, 10));
  // max_range is respected.
  EXPECT_FALSE(camera.CastRay({0, 0, 0.5}, x, 0.8));
}

TEST(RaycastCameraCastRay, SeesRotatedCompoundPartsAndExtraBoxes) {
  core::Scene scene;
  core::SceneObject bench;
  bench.id = "bench";
  bench.kind = core::ShapeKind::kCompound;
  core::ShapePart top;
  top.kind = core::ShapeKind::kBox;
  top.size = {0.5, 0.3, 0.02};
  top.X_OS.translation() = Vector3d(0, 0, 0.25);
  core::ShapePart leg = top;
  leg.size = {0.02, 0.3, 0.24};
  leg.X_OS.translation() = Vector3d(0.24, 0, 0.12);
  bench.parts = {top, leg};
  bench.X_WO.translation() = Vector3d(2, 0, 0);
  bench.X_WO.linear() = Eigen::AngleAxisd(90 * kDeg, Vector3d::UnitZ()).toRotationMatrix();
  scene.objects.push_back(bench);
  RaycastCamera camera(scene, IdealConfig());
  // The leg is now at y = +0.24 (rotated), seen from the side along +y.
  const auto leg_hit = camera.CastRay({2, -1, 0.1}, Vector3d::UnitY(), 5);
  ASSERT_TRUE(leg_hit);
  EXPECT_EQ(leg_hit->part, 1);
  EXPECT_NEAR(leg_hit->p_W.y(), 0.23, 1e-9);
  const auto top_hit = camera.CastRay({2, 0, 1}, -Vector3d::UnitZ(), 5);
  ASSERT_TRUE(top_hit);
  EXPECT_NEAR(top_hit->p_W.z(), 0.26, 1e-9);
  ExtraBox box;
  box.X_WS.translation() = Vector3d(2, 0, 0.6);
  box.size = Vector3d(0.1, 0.1, 0.1);
  const auto extra_hit = camera.CastRay({2, 0, 1}, -Vector3d::UnitZ(), 5, {box});
  ASSERT_TRUE(extra_hit);
  EXPECT_EQ(extra_hit->object, RayHit::kExtraBox);
  EXPECT_NEAR(extra_hit->p_W.z(), 0.65, 1e-9);
  // Without the floor, a ray under the bench goes nowhere.
  EXPECT_FALSE(camera.CastRay({1, 0.6, 0.05}, Vector3d(0, 0, -1), 5, {}, false));
}

// A frame whose pixels back-project to the true surface (ideal depth).
TEST(RaycastCameraRender, IdealDepthBackProjectsOntoTheSurfaces) {
  core::Scene scene;
  scene.objects.push_back(
      MakeObject("cube", core::ShapeKind::kBox, {1.0, 0.0, 0.02}, {0.04, 0.04, 0.04}));
  RaycastCamera camera(scene, IdealConfig());
  const Isometry3d X_WC = CalcCameraPose(core::Pose2d{0, 0, 0});
  LabelImage labels;
  const core::RgbdFrame frame = camera.Render(X_WC, 1.5, {}, &labels);
  ASSERT_EQ(frame.depth.size(), 320u * 240u);
  ASSERT_EQ(frame.rgb.size(), 3u * 320u * 240u);
  EXPECT_EQ(frame.time, 1.5);
  int cube_pixels = 0;
  const auto& K = frame.intrinsics;
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
      const double z = frame.depth[i];
      if (z <= 0) continue;
      const Vector3d p_W = X_WC * Vector3d((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
      if (labels.labels[i] == RayHit::kFloor) {
        ASSERT_NEAR(p_W.z(), 0.0, 1e-5) << u << "," << v;
      } else {
        ASSERT_EQ(labels.labels[i], 0);
        ++cube_pixels;
        const Vector3d q = p_W - Vector3d(1.0, 0.0, 0.02);
        ASSERT_NEAR(q.cwiseAbs().maxCoeff(), 0.02, 1e-5);
        // The cube is green: G channel dominates.
        ASSERT_GT(frame.rgb[3 * i + 1], frame.rgb[3 * i]);
      }
    }
  }
  EXPECT_GT(cube_pixels, 50);
}

struct WallStats {
  double mean = 0, std = 0;
  int valid = 0;
};

WallStats RenderWall(double distance, std::uint64_t seed) {
  core::Scene scene;
  scene.objects.push_back(
      MakeObject("wall", core::ShapeKind::kBox, {distance + 0.05, 0, 0.5}, {0.1, 8, 4}));
  RaycastCameraConfig config;
  config.seed = seed;
  config.draw_floor = false;
  RaycastCamera camera(scene, config);
  CameraMount mount;
  mount.pitch = 0;
  mount.forward = 0;
  const core::RgbdFrame frame = camera.Render(CalcCameraPose(core::Pose2d{}, mount));
  WallStats s;
  double sum = 0, sum2 = 0;
  for (float z : frame.depth) {
    if (z <= 0) continue;
    sum += z;
    sum2 += double(z) * z;
    ++s.valid;
  }
  s.mean = sum / s.valid;
  s.std = std::sqrt(sum2 / s.valid - s.mean * s.mean);
  return s;
}

TEST(RaycastCameraRender, DepthNoiseGrowsWithTheSquareOfTheDistance) {
  for (double z : {1.0, 2.0}) {
    const WallStats s = RenderWall(z, 7);
    EXPECT_GT(s.valid, 0.95 * 320 * 240);
    EXPECT_NEAR(s.mean, z, 1e-3) << "z = " << z;
    // σ = 1.6e-3 z², plus the quantisation's uniform error step/√12.
    const double sigma = 1.6e-3 * z * z;
    const double step = 2.9e-3 * z * z;
    const double expected = std::sqrt(sigma * sigma + step * step / 12);
    EXPECT_NEAR(s.std, expected, 0.25 * expected) << "z = " << z;
  }
}

TEST(RaycastCameraRender, IsReproducibleFromItsSeedAndFreshEachFrame) {
  core::Scene scene;
  scene.objects.push_back(
      MakeObject("cube", core::ShapeKind::kBox, {1.0, 0.0, 0.02}, {0.04, 0.04, 0.04}));
  RaycastCameraConfig config;
  config.seed = 99;
  const Isometry3d X_WC = CalcCameraPose(core::Pose2d{});
  RaycastCamera a(scene, config), b(scene, config);
  const core::RgbdFrame a0 = a.Render(X_WC), b0 = b.Render(X_WC);
  EXPECT_EQ(a0.depth, b0.depth);
  EXPECT_EQ(a0.rgb, b0.rgb);
  const core::RgbdFrame a1 = a.Render(X_WC);
  EXPECT_NE(a0.depth, a1.depth);
  config.seed = 100;
  RaycastCamera c(scene, config);
  EXPECT_NE(c.Render(X_WC).depth, a0.depth);
}

TEST(RaycastCameraRender, DropsDepthAtEdgesAndOutsideTheRange) {
  core::Scene scene;
  scene.objects.push_back(
      MakeObject("cube", core::ShapeKind::kBox, {1.0, 0.0, 0.03}, {0.06, 0.06, 0.06}));
  RaycastCameraConfig config;
  config.noise.random_dropout_probability = 0;
  RaycastCamera camera(scene, config);
  LabelImage labels;
  const core::RgbdFrame frame = camera.Render(CalcCameraPose(core::Pose2d{}), 0, {}, &labels);
  const int W = frame.intrinsics.width, H = frame.intrinsics.height;
  int edge = 0, edge_missing = 0, interior = 0, interior_missing = 0;
  for (int v = 1; v + 1 < H; ++v) {
    for (int u = 1; u + 1 < W; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * W + u;
      if (labels.labels[i] != 0) continue;
      const bool on_edge = labels.labels[i - 1] != 0 || labels.labels[i + 1] != 0 ||
                           labels.labels[i - W] != 0 || labels.labels[i + W] != 0;
      (on_edge ? edge : interior)++;
      if (frame.depth[i] == 0) (on_edge ? edge_missing : interior_missing)++;
    }
  }
  ASSERT_GT(edge, 10);
  EXPECT_GT(edge_missing, 0.2 * edge);
  EXPECT_LT(interior_missing, 0.02 * interior + 1);
  // Closer than 0.5 m: no reading.
  core::Scene near_scene;
  near_scene.objects.push_back(
      MakeObject("wall", core::ShapeKind::kBox, {0.6, 0, 1}, {0.1, 8, 2}));
  RaycastCamera near_camera(near_scene, config);
  CameraMount mount;
  mount.pitch = 0;
  const core::RgbdFrame near = near_camera.Render(CalcCameraPose(core::Pose2d{}, mount));
  const std::size_t centre = static_cast<std::size_t>(H / 2) * W + W / 2;
  EXPECT_EQ(near.depth[centre], 0.0f);
}

TEST(RaycastCameraRender, FollowsObjectPosesAndExtraBoxes) {
  core::Scene scene;
  scene.objects.push_back(
      MakeObject("cube", core::ShapeKind::kBox, {1.0, 0.0, 0.02}, {0.04, 0.04, 0.04}));
  RaycastCamera camera(scene, IdealConfig());
  const Isometry3d X_WC = CalcCameraPose(core::Pose2d{});
  auto count = [&](int object, const std::vector<ExtraBox>& extra) {
    LabelImage labels;
    camera.Render(X_WC, 0, extra, &labels);
    return std::count(labels.labels.begin(), labels.labels.end(), object);
  };
  EXPECT_GT(count(0, {}), 0);
  Isometry3d X_WO = Isometry3d::Identity();
  X_WO.translation() = Vector3d(-3, 0, 0.02);  // behind the camera
  ASSERT_TRUE(camera.SetObjectPose("cube", X_WO));
  EXPECT_EQ(count(0, {}), 0);
  EXPECT_EQ(camera.SetObjectPose("nope", X_WO).error().code, core::ErrorCode::kNotFound);
  ExtraBox link;
  link.X_WS.translation() = Vector3d(1.0, 0, 0.1);
  link.size = Vector3d(0.05, 0.05, 0.2);
  EXPECT_GT(count(RayHit::kExtraBox, {link}), 50);
}

// Thirty objects in front of the camera: they are in the image (nearer than the floor behind
// them would be), and the floor still fills the rest. The render time is a benchmark figure
// (youbot-bench BM_RaycastCamera320x240), not asserted here.
TEST(RaycastCameraRender, RendersAClutteredScene) {
  core::Scene scene;
  for (int i = 0; i < 30; ++i) {
    const double x = 0.8 + 0.1 * (i % 6), y = -0.4 + 0.15 * (i / 6);
    scene.objects.push_back(MakeObject("o" + std::to_string(i),
                                       i % 2 ? core::ShapeKind::kBox : core::ShapeKind::kCylinder,
                                       {x, y, 0.03}, {0.05, 0.05, 0.06}, 0.025, 0.06));
  }
  RaycastCamera camera(scene);
  const Isometry3d X_WC = CalcCameraPose(core::Pose2d{});
  const core::RgbdFrame frame = camera.Render(X_WC);
  const core::RgbdFrame empty = RaycastCamera(core::Scene{}).Render(X_WC);
  ASSERT_EQ(frame.depth.size(), empty.depth.size());
  int nearer = 0, valid = 0;
  for (std::size_t i = 0; i < frame.depth.size(); ++i) {
    if (!(frame.depth[i] > 0) || !(empty.depth[i] > 0)) continue;
    ++valid;
    if (frame.depth[i] < empty.depth[i] - 0.02f) ++nearer;
  }
  EXPECT_GT(valid, static_cast<int>(frame.depth.size()) / 2);
  EXPECT_GT(nearer, 1000);  // the objects' pixels
  EXPECT_LT(nearer, valid / 2);
}

}  // namespace
}  // namespace youbot::hw
