// Pick-and-place scenarios on the simulation at speed 0, in process (the runner, the control
// loop and the SimBackend exactly as youbot-server wires them). Each passes only when the
// simulation's ground truth has the object resting inside the release surface's top outline,
// out of the gripper. The demo scene is also run through the real binary (HTTP and --run-task)
// in task_server_test.cpp.
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "support/scenario_helpers.hpp"

namespace youbot::test {
namespace {

// Known failure (left disabled): the cube on the 8 cm block is grasped, but the vertical lift
// runs joint 4 into its limit with the base standing at the grasp; needs the lift planned with
// the whole robot (base moving) rather than the arm alone.
TEST(TaskScenario, DISABLED_RaisedObjectOntoAHigherTable) {
  TaskWorld world(LoadScenarioScene("task_raised"), 7);
  const auto task = world.Run("green", "blue", std::chrono::minutes(4));
  ASSERT_EQ(task.value("status", ""), "succeeded") << task.dump(1);
  EXPECT_TRUE(RestsOnSurface(world.Scene(), "cube", "table"));
}

TEST(TaskScenario, ObstacleBetweenRobotAndObject) {
  TaskWorld world(LoadScenarioScene("task_obstacle"), 3);
  const auto task = world.Run("green", "blue", std::chrono::minutes(4));
  ASSERT_EQ(task.value("status", ""), "succeeded") << task.dump(1);
  EXPECT_TRUE(RestsOnSurface(world.Scene(), "cube", "table"));
}

TEST(TaskScenario, ObjectMovedDuringTheApproachIsFollowed) {
  TaskWorld world(hw::MakeDemoScene(), 5);
  const long long id = world.Submit("green", "blue");
  // Wait for step 2 (approach), then push the cube 0.2 m to the right.
  ASSERT_TRUE(world.WaitForStep(id, 2, std::chrono::seconds(60)));
  Eigen::Isometry3d X_WO = FindObject(world.Scene(), "cube").X_WO;
  const Eigen::Vector3d before = X_WO.translation();
  X_WO.translation() += Eigen::Vector3d(0.1, -0.2, 0);
  ASSERT_TRUE(world.MoveObject("cube", X_WO));
  const auto task = world.Wait(id, std::chrono::minutes(4));
  ASSERT_EQ(task.value("status", ""), "succeeded") << task.dump(1);
  EXPECT_TRUE(RestsOnSurface(world.Scene(), "cube", "table"));
  (void)before;
}

TEST(TaskScenario, InvisibleObjectColourFailsWithObjectNotFound) {
  // The demo scene has no purple object: a full turn, then object_not_found in step 1.
  TaskWorld world(hw::MakeDemoScene(), 2);
  perception::ColourFilter purple;
  purple.hue = {270, 290};
  purple.saturation = {0.5, 1};
  purple.lightness = {0.2, 0.8};
  ASSERT_TRUE(world.colours->Put("purple", purple));
  const auto task = world.Run("purple", "blue", std::chrono::minutes(2));
  EXPECT_EQ(task.value("status", ""), "failed");
  EXPECT_EQ(task["error"].value("code", ""), "object_not_found");
  EXPECT_EQ(task.value("step", -1), 1);
}

TEST(TaskScenario, CancelBringsTheRobotToRest) {
  TaskWorld world(hw::MakeDemoScene(), 4);
  const long long id = world.Submit("green", "blue");
  ASSERT_TRUE(world.WaitForStep(id, 2, std::chrono::seconds(60)));
  auto cancelled = world.runner->Cancel(id);
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->value("status", ""), "cancelled");
  EXPECT_EQ((*cancelled)["error"].value("code", ""), "cancelled");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const core::RobotState s = world.loop->Snapshot().state;
  EXPECT_LT(std::hypot(s.base_velocity.vx, s.base_velocity.vy), 0.01);
  EXPECT_LT(std::abs(s.base_velocity.wz), 0.02);
  // The next task in the queue still runs (FIFO): here it is queued and then cancelled too.
  const long long next = world.Submit("green", "blue");
  EXPECT_GT(next, id);
  auto second = world.runner->Cancel(next);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->value("status", ""), "cancelled");
}

}  // namespace
}  // namespace youbot::test
