#pragma once
// Helpers for tests of the simulated youBot (hw::SimBackend).

#include <gtest/gtest.h>

#include <string>

#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot::test {

/// A scene from JSON text; fails the test if it does not parse.
inline core::Scene SceneFromJson(const std::string& json) {
  const core::Expected<core::Scene> scene = hw::ParseScene(json);
  EXPECT_TRUE(scene.has_value()) << (scene ? "" : scene.error().message);
  return scene ? *scene : core::Scene{};
}

/// A fast (speed 0), seeded configuration for `scene`.
inline hw::SimConfig FastSimConfig(const core::Scene& scene, std::uint64_t seed = 42) {
  hw::SimConfig config;
  config.scene = scene;
  config.speed = 0;
  config.seed = seed;
  return config;
}

/// Spins `sim` for `duration` [s] in control cycles of `dt` [s], re-sending `command` each cycle
/// (as the server's control loop does).
inline void SpinFor(hw::SimBackend* sim, double duration, double dt = 0.01,
                    const core::RobotCommand* command = nullptr) {
  const int n = static_cast<int>(duration / dt + 0.5);
  for (int i = 0; i < n; ++i) {
    if (command) {
      ASSERT_TRUE(sim->Send(*command).has_value());
    }
    ASSERT_TRUE(sim->Spin(dt).has_value());
  }
}

/// Pose of object `id` now (fails the test for an unknown id).
inline Eigen::Isometry3d ObjectPose(const hw::SimBackend& sim, const std::string& id) {
  const core::Expected<Eigen::Isometry3d> X = sim.ReadObjectPose(id);
  EXPECT_TRUE(X.has_value());
  return X ? *X : Eigen::Isometry3d::Identity();
}

}  // namespace youbot::test
