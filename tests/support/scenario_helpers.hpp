#pragma once
// Pick-and-place scenarios in process: SimBackend (speed 0) + ControlLoop + Store + ColourRegistry
// + TaskRunner wired as in server/src/main.cpp, and ground-truth checks on the simulated scene.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/server_process.hpp"
#include "youbot/core/scene.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/sim_backend.hpp"
#include "youbot/server/api/colour_registry.hpp"
#include "youbot/server/runtime/control_loop.hpp"
#include "youbot/server/runtime/store.hpp"
#include "youbot/server/runtime/task_runner.hpp"

namespace youbot::test {

// A task resource as a failure message: the error first, then one line per event (the middle
// of a long log is what a CI summary cuts, so nothing important waits for the end), then the
// result's fields one per line.
inline std::string DescribeTask(const nlohmann::json& task) {
  std::ostringstream out;
  out << "status " << task.value("status", "?");
  if (task.contains("error") && task["error"].is_object()) out << ", error " << task["error"].dump();
  out << "\n";
  if (task.contains("events") && task["events"].is_array()) {
    for (const nlohmann::json& e : task["events"]) {
      out << "  t=" << e.value("time", 0.0) << " step " << e.value("step", -1) << ": "
          << e.value("message", "") << "\n";
    }
  }
  if (task.contains("result") && task["result"].is_object()) {
    for (const auto& [key, value] : task["result"].items()) out << "  " << key << ": " << value.dump() << "\n";
  }
  return out.str();
}

inline core::Scene LoadScenarioScene(const std::string& name) {
  auto scene = hw::LoadSceneFile(std::string(YOUBOT_TEST_DATA_DIR) + "/scenes/" + name + ".json");
  if (!scene) throw std::runtime_error(name + ": " + scene.error().message);
  return *scene;
}

inline const core::SceneObject& FindObject(const core::Scene& scene, const std::string& id) {
  for (const auto& o : scene.objects) {
    if (o.id == id) return o;
  }
  throw std::runtime_error("no object " + id);
}

/// Seed of a scenario run: $YOUBOT_SCENARIO_SEED when set (scripts/bench/scenarios.sh runs the
/// suite on several seeds), else `ci_seed`, the one seed CI runs.
inline std::uint64_t ScenarioSeed(std::uint64_t ci_seed) {
  const char* env = std::getenv("YOUBOT_SCENARIO_SEED");
  return env && *env ? std::stoull(env) : ci_seed;
}

namespace internal {

/// Points of `part` (in its own frame S) whose lowest / highest one in W is a vertex: box and
/// prism corners; for a cylinder, 64 points on each rim; for a sphere, its centre (see CalcZ).
inline std::vector<Eigen::Vector3d> CalcSupportPoints(const core::ShapePart& part) {
  std::vector<Eigen::Vector3d> p_S;
  const Eigen::Vector3d h = 0.5 * part.size;
  switch (part.kind) {
    case core::ShapeKind::kBox:
      for (int i = 0; i < 8; ++i) {
        p_S.emplace_back((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(),
                         (i & 4 ? 1 : -1) * h.z());
      }
      break;
    case core::ShapeKind::kPrism:  // base corners and the apex ridge's ends
      for (int i = 0; i < 4; ++i) {
        p_S.emplace_back((i & 1 ? 1 : -1) * h.x(), (i & 2 ? 1 : -1) * h.y(), -h.z());
      }
      p_S.emplace_back(0, h.y(), h.z());
      p_S.emplace_back(0, -h.y(), h.z());
      break;
    case core::ShapeKind::kCylinder:
      for (int k = 0; k < 64; ++k) {
        const double t = 2 * M_PI * k / 64;
        for (double z : {-0.5 * part.length, 0.5 * part.length}) {
          p_S.emplace_back(part.radius * std::cos(t), part.radius * std::sin(t), z);
        }
      }
      break;
    case core::ShapeKind::kSphere:
    case core::ShapeKind::kCompound:
      p_S.emplace_back(0, 0, 0);
      break;
  }
  return p_S;
}

/// Lowest (sign = -1) or highest (sign = +1) z in W [m] of `part` posed at X_WS.
inline double CalcExtremeZ(const core::ShapePart& part, const Eigen::Isometry3d& X_WS,
                           double sign) {
  double z = -sign * 1e9;
  for (const Eigen::Vector3d& p_S : CalcSupportPoints(part)) {
    const double zi = (X_WS * p_S).z();
    z = sign > 0 ? std::max(z, zi) : std::min(z, zi);
  }
  if (part.kind == core::ShapeKind::kSphere) z += sign * part.radius;
  return z;
}

/// Centre of `o` in W (the mean of its parts' centres) [m].
inline Eigen::Vector3d CalcCentre(const core::SceneObject& o) {
  Eigen::Vector3d p_WOc = Eigen::Vector3d::Zero();
  for (const core::ShapePart& part : o.parts) {
    p_WOc += (o.X_WO * part.X_OS).translation() / static_cast<double>(o.parts.size());
  }
  return p_WOc;
}

/// Radius of a ball about CalcCentre(o) that holds all of `o` [m].
inline double CalcBoundingRadius(const core::SceneObject& o) {
  const Eigen::Vector3d p_WOc = CalcCentre(o);
  double r = 0;
  for (const core::ShapePart& part : o.parts) {
    const Eigen::Isometry3d X_WP = o.X_WO * part.X_OS;
    for (const Eigen::Vector3d& p_S : CalcSupportPoints(part)) {
      const double extra = part.kind == core::ShapeKind::kSphere ? part.radius : 0;
      r = std::max(r, (X_WP * p_S - p_WOc).norm() + extra);
    }
  }
  return r;
}

}  // namespace internal

/// Ground truth: `object` (any shape; a compound by its parts) rests with its lowest point on
/// the top of `surface` (within 6 mm) and its centre (the mean of its parts' centres) inside the
/// top outline. The top of a compound surface is its highest part. Outline: a box's (or prism's)
/// x–y extent in its own frame, a cylinder's or sphere's radius about its centre. Surfaces are
/// assumed upright (a cylinder's axis vertical).
inline ::testing::AssertionResult RestsOnSurface(const core::Scene& scene,
                                                 const std::string& object,
                                                 const std::string& surface) {
  const core::SceneObject& o = FindObject(scene, object);
  const core::SceneObject& s = FindObject(scene, surface);
  const core::ShapePart* top_part = nullptr;
  double top = -1e9;
  for (const core::ShapePart& part : s.parts) {
    const double z = internal::CalcExtremeZ(part, s.X_WO * part.X_OS, +1);
    if (z > top) {
      top = z;
      top_part = &part;
    }
  }
  double bottom = 1e9;
  for (const core::ShapePart& part : o.parts) {
    bottom = std::min(bottom, internal::CalcExtremeZ(part, o.X_WO * part.X_OS, -1));
  }
  const Eigen::Vector3d p_WOc = internal::CalcCentre(o);
  const Eigen::Isometry3d X_WS = s.X_WO * top_part->X_OS;
  const Eigen::Vector3d p_S = X_WS.inverse() * p_WOc;
  bool inside = false;
  switch (top_part->kind) {
    case core::ShapeKind::kBox:
    case core::ShapeKind::kPrism:
      inside = std::abs(p_S.x()) <= 0.5 * top_part->size.x() &&
               std::abs(p_S.y()) <= 0.5 * top_part->size.y();
      break;
    case core::ShapeKind::kCylinder:
    case core::ShapeKind::kSphere:
      inside = std::hypot(p_S.x(), p_S.y()) <= top_part->radius;
      break;
    case core::ShapeKind::kCompound:
      break;
  }
  std::ostringstream where;
  where << object << " at (" << p_WOc.transpose() << "), bottom " << bottom << " m; " << surface
        << " top " << top << " m, centre in its frame (" << p_S.x() << ", " << p_S.y() << ")";
  if (!inside) return ::testing::AssertionFailure() << "outside the top outline: " << where.str();
  if (std::abs(bottom - top) > 0.006) {
    return ::testing::AssertionFailure() << "not resting on the top: " << where.str();
  }
  return ::testing::AssertionSuccess() << where.str();
}

/// The server's runtime in process.
struct TaskWorld {
  explicit TaskWorld(const core::Scene& scene, std::uint64_t seed) : start(scene) {
    hw::SimConfig config;
    config.scene = scene;
    config.speed = 0;
    config.seed = seed;
    sim = std::make_unique<hw::SimBackend>(config);
    dir = MakeTempDir("youbot-task");
    store = std::move(*server::Store::Open(dir + "/youbot.db"));
    colours = std::make_unique<server::ColourRegistry>(*store);
    EXPECT_TRUE(colours->Load());
    const double g = scene.gripper_offset;
    loop = std::make_unique<server::ControlLoop>(*sim, arm, g, g + 0.023);
    server::TaskRunnerConfig rc;
    rc.task.arm = arm;
    rc.task.gripper_min = g;
    rc.task.gripper_max = g + 0.023;
    runner = std::make_unique<server::TaskRunner>(*loop, *store, *colours, rc);
    EXPECT_TRUE(runner->Load());
    runner->Attach();
    loop->Start();
  }
  ~TaskWorld() {
    loop->Stop();
    runner->Shutdown();
  }

  long long Submit(const std::string& object, const std::string& release) {
    auto t = runner->Submit(object, release);
    EXPECT_TRUE(t.has_value());
    return t ? t->at("id").get<long long>() : -1;
  }
  nlohmann::json Wait(long long id, std::chrono::milliseconds timeout) {
    auto done = runner->WaitFinished(id, timeout);
    if (!done) {
      auto now = runner->Get(id);
      ADD_FAILURE() << "task did not end in time: " << (now ? now->dump(1) : "");
      return now ? *now : nlohmann::json::object();
    }
    return *done;
  }
  nlohmann::json Run(const std::string& object, const std::string& release,
                     std::chrono::milliseconds timeout) {
    return Wait(Submit(object, release), timeout);
  }
  bool WaitForStep(long long id, int step, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      auto t = runner->Get(id);
      if (t && t->value("step", 0) >= step) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  }
  core::Scene Scene() {
    auto s = loop->RunOnLoop<core::Scene>(
        [this](hw::RobotBackend&) -> core::Expected<core::Scene> { return sim->CurrentScene(); });
    return s ? *s : core::Scene{};
  }
  bool MoveObject(const std::string& id, const Eigen::Isometry3d& X_WO) {
    auto ok = loop->RunOnLoop<bool>([&](hw::RobotBackend&) -> core::Expected<bool> {
      if (auto r = sim->SetObjectPose(id, X_WO); !r) return tl::unexpected(r.error());
      return true;
    });
    return ok.has_value();
  }

  /// Ground truth at the end of a task: `object` is out of the gripper (the TCP farther than 3 cm
  /// beyond its bounding ball), at rest (it moves < 1 mm and turns < 0.01 rad over 0.5 s of
  /// simulated time) and RestsOnSurface(`surface`). The first check that fails is the message.
  ::testing::AssertionResult PlacedOn(const std::string& object, const std::string& surface) {
    const Eigen::Isometry3d X_WO_before = FindObject(Scene(), object).X_WO;
    const double t_end = sim->time() + 0.5;
    const auto wall_end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (sim->time() < t_end && std::chrono::steady_clock::now() < wall_end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const core::Scene scene = Scene();
    const core::SceneObject& o = FindObject(scene, object);
    const Eigen::Isometry3d X_WO = o.X_WO;
    auto X_WE = loop->RunOnLoop<Eigen::Isometry3d>(
        [this](hw::RobotBackend&) -> core::Expected<Eigen::Isometry3d> {
          return sim->ReadTcpPose();
        });
    const double tcp = X_WE ? (X_WE->translation() - internal::CalcCentre(o)).norm() : 0;
    const double clear = internal::CalcBoundingRadius(o) + 0.03;
    if (tcp < clear) {
      return ::testing::AssertionFailure() << object << " in the gripper: TCP " << tcp
                                           << " m from its centre (< " << clear << " m)";
    }
    const double moved = (X_WO.translation() - X_WO_before.translation()).norm();
    const double turned =
        Eigen::AngleAxisd(X_WO_before.linear().transpose() * X_WO.linear()).angle();
    if (moved > 0.001 || turned > 0.01) {
      return ::testing::AssertionFailure() << object << " not at rest: moved " << moved
                                           << " m, turned " << turned << " rad in 0.5 s";
    }
    // What stood upright at the start (an upright can, a box taller than 1.15 × its width)
    // stands upright still: the axis that pointed up within 0.2 rad of up.
    const core::SceneObject& o0 = FindObject(start, object);
    if (o0.parts.size() == 1) {
      const core::ShapePart& part = o0.parts.front();
      const bool tall = part.kind == core::ShapeKind::kCylinder ||
                        (part.kind == core::ShapeKind::kBox &&
                         part.size.z() > 1.15 * std::max(part.size.x(), part.size.y()));
      const Eigen::Vector3d up_in_body = o0.X_WO.linear().transpose() * Eigen::Vector3d::UnitZ();
      const double tilt = std::acos(std::clamp((X_WO.linear() * up_in_body).z(), -1.0, 1.0));
      if (tall && tilt > 0.2) {
        return ::testing::AssertionFailure() << object << " fell over: tilted " << tilt
                                             << " rad from how it stood";
      }
    }
    return RestsOnSurface(scene, object, surface);
  }

  const core::Scene start;  ///< the scene the world began with

  const engine::ArmModel arm = engine::MakeYoubotArmModel();
  std::unique_ptr<hw::SimBackend> sim;
  std::string dir;
  std::unique_ptr<server::Store> store;
  std::unique_ptr<server::ColourRegistry> colours;
  std::unique_ptr<server::ControlLoop> loop;
  std::unique_ptr<server::TaskRunner> runner;
};

}  // namespace youbot::test
