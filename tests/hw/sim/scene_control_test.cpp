// The sim endpoints' calls: current scene, load, reset, teleport.
#include <gtest/gtest.h>

#include <chrono>

#include "support/sim_helpers.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot::hw {
namespace {

TEST(SimBackendScene, DefaultsToTheDemoScene) {
  SimConfig config;
  config.speed = 0;
  SimBackend sim(config);
  EXPECT_EQ(sim.CurrentScene().name, "demo");
  EXPECT_EQ(sim.name(), "sim");
}

TEST(SimBackendScene, CurrentSceneReportsGroundTruthPosesNow) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(1.5, -0.5, 0.015);
  ASSERT_TRUE(sim.SetObjectPose("cube", X).has_value());
  test::SpinFor(&sim, 0.5);
  const core::Scene now = sim.CurrentScene();
  for (const core::SceneObject& o : now.objects) {
    if (o.id == "cube") {
      EXPECT_NEAR((o.X_WO.translation() - X.translation()).norm(), 0, 2e-3);
    }
  }
  // It is a valid scene again (it can be PUT back).
  EXPECT_TRUE(ParseScene(SceneToJson(now)).has_value());
}

// Fixed walls that meet (a U whose ends overlap) run in the simulation: a cube dropped inside
// the U comes to rest on the floor between them, the walls where they were.
TEST(SimBackendScene, OverlappingFixedWallsHoldAFreeCube) {
  SimBackend sim(test::FastSimConfig(test::SceneFromJson(R"({"objects": [
      {"id": "back", "shape": "box", "size": [0.1, 0.8, 0.3], "position": [1.5, 0, 0.15], "fixed": true},
      {"id": "left", "shape": "box", "size": [0.6, 0.1, 0.3], "position": [1.25, 0.4, 0.15], "fixed": true},
      {"id": "right", "shape": "box", "size": [0.6, 0.1, 0.3], "position": [1.25, -0.4, 0.15], "fixed": true},
      {"id": "cube", "shape": "box", "size": [0.03, 0.03, 0.03], "position": [1.3, 0.0, 0.1]}]})")));
  test::SpinFor(&sim, 1.5);
  const auto cube = sim.ReadObjectPose("cube");
  ASSERT_TRUE(cube) << cube.error().message;
  EXPECT_NEAR(cube->translation().z(), 0.015, 2e-3) << "resting on the floor";
  EXPECT_NEAR((cube->translation().head<2>() - Eigen::Vector2d(1.3, 0.0)).norm(), 0, 0.01);
  const auto back = sim.ReadObjectPose("back");
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_NEAR((back->translation() - Eigen::Vector3d(1.5, 0, 0.15)).norm(), 0, 1e-9);
}

TEST(SimBackendScene, TeleportedObjectFallsAndRests) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0.4, 1.1, 0.3);  // above the blue table (top at 0.12)
  ASSERT_TRUE(sim.SetObjectPose("cube", X).has_value());
  test::SpinFor(&sim, 1.5);
  EXPECT_NEAR(test::ObjectPose(sim, "cube").translation().z(), 0.135, 0.003) << "on the table";
}

TEST(SimBackendScene, SetObjectPoseRefusesUnknownAndFixedObjects) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  const Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  EXPECT_EQ(sim.SetObjectPose("unicorn", X).error().code, core::ErrorCode::kNotFound);
  EXPECT_EQ(sim.SetObjectPose("table", X).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(sim.ReadObjectPose("unicorn").error().code, core::ErrorCode::kNotFound);
}

TEST(SimBackendScene, LoadSceneReplacesTheWorldAndResetsTheRobot) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  core::RobotCommand c;
  c.has_base = true;
  c.base = {0.3, 0, 0};
  test::SpinFor(&sim, 1.0, 0.01, &c);
  const core::Scene other = test::SceneFromJson(R"({"name": "other", "robot": {"x": 2, "y": 1},
      "objects": [{"id": "ball", "shape": "sphere", "radius": 0.03, "position": [3, 1, 0.03]}]})");
  ASSERT_TRUE(sim.LoadScene(other).has_value());
  const core::RobotState s = *sim.ReadState();
  EXPECT_EQ(s.time, 0);
  EXPECT_EQ(s.ground_truth.x, 2);
  EXPECT_EQ(s.odometry.y, 1);
  EXPECT_EQ(sim.CurrentScene().name, "other");
  EXPECT_EQ(sim.CurrentScene().objects.size(), 1u);
}

TEST(SimBackendScene, LoadSceneRefusesAnInvalidSceneAndKeepsTheOldOne) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  core::Scene bad = MakeDemoScene();
  bad.objects[0].parts[0].size.x() = -0.1;
  EXPECT_EQ(sim.LoadScene(bad).error().code, core::ErrorCode::kInvalidArgument);
  core::Scene inside = MakeDemoScene();
  inside.objects[0].X_WO.translation() = Eigen::Vector3d(0.1, 0, 0.1);  // in the chassis
  EXPECT_EQ(sim.LoadScene(inside).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(sim.CurrentScene().name, "demo");
}

TEST(SimBackendScene, ResetReturnsToTheStart) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  const core::RobotState start = *sim.ReadState();
  core::RobotCommand c;
  c.has_base = true;
  c.base = {0.3, 0, 0.3};
  test::SpinFor(&sim, 1.0, 0.01, &c);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(2, 2, 0.015);
  ASSERT_TRUE(sim.SetObjectPose("cube", X).has_value());
  sim.Reset();
  const core::RobotState s = *sim.ReadState();
  EXPECT_EQ(s.time, 0);
  EXPECT_EQ(s.ground_truth.x, start.ground_truth.x);
  EXPECT_EQ(s.q, start.q);
  EXPECT_NEAR(test::ObjectPose(sim, "cube").translation().x(), 1.0, 1e-9);
}

TEST(SimBackendPacing, SpeedOneRunsInRealTime) {
  SimConfig config = test::FastSimConfig(test::SceneFromJson(R"({"objects": []})"));
  config.speed = 1;
  SimBackend sim(config);
  const auto start = std::chrono::steady_clock::now();
  test::SpinFor(&sim, 0.3);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(wall, 0.25) << "paced to the wall clock";
}

}  // namespace
}  // namespace youbot::hw
