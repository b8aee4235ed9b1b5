#pragma once
// Pick-and-place scenarios in process: SimBackend (speed 0) + ControlLoop + Store + ColourRegistry
// + TaskRunner wired as in server/src/main.cpp, and ground-truth checks on the simulated scene.
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>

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

/// Ground truth: `object` (a box) rests with its bottom on the top face of `surface` (a box),
/// its centre inside the top outline, not held by the gripper.
inline ::testing::AssertionResult RestsOnSurface(const core::Scene& scene, const std::string& object,
                                                 const std::string& surface) {
  const core::SceneObject& o = FindObject(scene, object);
  const core::SceneObject& s = FindObject(scene, surface);
  const Eigen::Isometry3d X_WS = s.X_WO * s.parts.front().X_OS;
  const Eigen::Vector3d half_s = 0.5 * s.parts.front().size;
  const double top = X_WS.translation().z() + half_s.z();
  const Eigen::Isometry3d X_WP = o.X_WO * o.parts.front().X_OS;
  const Eigen::Vector3d half_o = 0.5 * o.parts.front().size;
  double bottom = 1e9;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner((i & 1 ? 1 : -1) * half_o.x(), (i & 2 ? 1 : -1) * half_o.y(),
                                 (i & 4 ? 1 : -1) * half_o.z());
    bottom = std::min(bottom, (X_WP * corner).z());
  }
  const Eigen::Vector3d p_S = X_WS.inverse() * X_WP.translation();
  std::ostringstream where;
  where << object << " at (" << X_WP.translation().transpose() << "), bottom " << bottom
        << " m; " << surface << " top " << top << " m, centre in its frame (" << p_S.x() << ", "
        << p_S.y() << ")";
  if (std::abs(p_S.x()) > half_s.x() || std::abs(p_S.y()) > half_s.y()) {
    return ::testing::AssertionFailure() << "outside the top outline: " << where.str();
  }
  if (std::abs(bottom - top) > 0.006) {
    return ::testing::AssertionFailure() << "not resting on the top: " << where.str();
  }
  return ::testing::AssertionSuccess() << where.str();
}

/// The server's runtime in process.
struct TaskWorld {
  explicit TaskWorld(const core::Scene& scene, std::uint64_t seed) {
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

  const engine::ArmModel arm = engine::MakeYoubotArmModel();
  std::unique_ptr<hw::SimBackend> sim;
  std::string dir;
  std::unique_ptr<server::Store> store;
  std::unique_ptr<server::ColourRegistry> colours;
  std::unique_ptr<server::ControlLoop> loop;
  std::unique_ptr<server::TaskRunner> runner;
};

}  // namespace youbot::test
