#include "youbot/engine/navigation/navigator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "support/nav_worlds.hpp"

namespace youbot::engine {
namespace {

using test::MakeNavParams;
using test::NavRunResult;
using test::NavWorld;
using test::RunNavigation;

const char* Name(AvoidanceMethod m) {
  switch (m) {
    case AvoidanceMethod::kKhatib:
      return "khatib";
    case AvoidanceMethod::kRotational:
      return "seed_rotational";
    case AvoidanceMethod::kRotationalWithFallback:
      return "rotational_with_fallback";
  }
  return "?";
}

constexpr AvoidanceMethod kMethods[] = {AvoidanceMethod::kKhatib, AvoidanceMethod::kRotational,
                                        AvoidanceMethod::kRotationalWithFallback};

std::vector<NavWorld> RandomWorlds(int count) {
  std::mt19937 rng(42);
  std::vector<NavWorld> worlds;
  for (int i = 0; i < count; ++i) worlds.push_back(test::MakeRandomWorld(&rng, i));
  return worlds;
}

TEST(Navigation, KhatibStallsInTheUTrapWhereTheSeedRotationalFieldArrives) {
  const NavWorld world = test::MakeUTrapWorld();
  const NavRunResult khatib = RunNavigation(world, MakeNavParams(AvoidanceMethod::kKhatib));
  EXPECT_FALSE(khatib.arrived);
  EXPECT_LT(khatib.final_pose.x, 3.3) << "stuck in front of the trap's bottom";
  EXPECT_LT(std::abs(khatib.final_pose.y), 0.7) << "between its arms";
  const NavRunResult seed = RunNavigation(world, MakeNavParams(AvoidanceMethod::kRotational));
  EXPECT_TRUE(seed.arrived);
  EXPECT_EQ(seed.collisions, 0);
  EXPECT_LT(seed.path_length / seed.straight, 1.5);
}

TEST(Navigation, GlobalFallbackEscapesADeepTrapWhereTheSeedFieldStalls) {
  const NavWorld world = test::MakeDeepUTrapWorld();
  const NavRunResult seed = RunNavigation(world, MakeNavParams(AvoidanceMethod::kRotational));
  EXPECT_FALSE(seed.arrived);
  const NavRunResult ours =
      RunNavigation(world, MakeNavParams(AvoidanceMethod::kRotationalWithFallback));
  EXPECT_TRUE(ours.arrived);
  EXPECT_GE(ours.plans, 1) << "arrived through the A* fallback";
  EXPECT_EQ(ours.collisions, 0);
}

TEST(Navigation, NoMethodEverCollidesOrComesCloserThanTheMargin) {
  std::vector<NavWorld> worlds = test::MakeScenarioWorlds();
  for (NavWorld& w : RandomWorlds(10)) worlds.push_back(std::move(w));
  for (const NavWorld& world : worlds) {
    for (AvoidanceMethod m : kMethods) {
      const NavRunResult r = RunNavigation(world, MakeNavParams(m));
      EXPECT_EQ(r.collisions, 0) << world.name << " / " << Name(m);
      // The footprint lies inside the disc, so its clearance is at least the margin minus what
      // the rays missed between them.
      EXPECT_GT(r.min_clearance, 0.02) << world.name << " / " << Name(m);
    }
  }
}

TEST(Navigation, FallbackReachesEveryRandomGoalThatHasAPath) {
  const NavigatorParams params = MakeNavParams(AvoidanceMethod::kRotationalWithFallback);
  const double radius = params.field.robot_radius + params.field.safety_margin;
  int with_path = 0;
  for (const NavWorld& world : RandomWorlds(20)) {
    if (!test::HasDiscPath(world, radius)) continue;
    ++with_path;
    const NavRunResult r = RunNavigation(world, params);
    EXPECT_TRUE(r.arrived) << world.name << " ended at (" << r.final_pose.x << ", "
                           << r.final_pose.y << ") after " << r.time << " s";
    EXPECT_EQ(r.collisions, 0) << world.name;
  }
  EXPECT_GE(with_path, 15) << "the random worlds should mostly be solvable";
}

TEST(Navigation, ReachesTheGoalPastAMovingObstacle) {
  const NavRunResult r = RunNavigation(test::MakeMovingObstacleWorld(),
                                       MakeNavParams(AvoidanceMethod::kRotationalWithFallback));
  EXPECT_TRUE(r.arrived);
  EXPECT_EQ(r.collisions, 0);
}

TEST(Navigation, ReturnsNoPathFoundWhenEnclosed) {
  NavWorld world;
  world.name = "enclosed";
  world.start = {0, 0, 0};
  world.goal = {5, 0, 0};
  test::AddArena(-1.2, 1.2, -1.2, 1.2, &world.obstacles);  // a closed room around the start
  world.time_limit = 60;
  const NavRunResult r =
      RunNavigation(world, MakeNavParams(AvoidanceMethod::kRotationalWithFallback));
  EXPECT_TRUE(r.trapped);
  EXPECT_FALSE(r.arrived);
  EXPECT_EQ(r.collisions, 0);
}

TEST(SolveNavigationStep, RespectsSpeedAndAccelerationLimitsInFreeSpace) {
  const NavigatorParams params = MakeNavParams(AvoidanceMethod::kRotationalWithFallback);
  NavigationState state;
  NavigationGoal goal;
  goal.X_WGoal = {5, 3, 1.0};
  core::Pose2d X_WB{0, 0, 0};
  core::BaseTwist last;
  const double dt = 0.05;
  bool arrived = false;
  for (double t = 0; t < 40 && !arrived; t += dt) {
    const auto step = SolveNavigationStep(params, goal, X_WB, t, &state);
    ASSERT_TRUE(step.has_value());
    arrived = step->mode == NavigationMode::kArrived;
    const core::BaseTwist& v = step->twist;
    EXPECT_LE(std::hypot(v.vx, v.vy), params.field.max_speed + 1e-9);
    EXPECT_LE(std::abs(v.wz), params.field.max_yaw_rate + 1e-9);
    if (!arrived) {
      // In B; the base turns by at most wz·dt in between, which adds |v|·wz·dt.
      const double dv = std::hypot(v.vx - last.vx, v.vy - last.vy);
      EXPECT_LE(dv, params.field.max_acceleration * dt +
                        params.field.max_speed * params.field.max_yaw_rate * dt + 1e-9);
    }
    last = v;
    const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
    X_WB.x += (c * v.vx - s * v.vy) * dt;
    X_WB.y += (s * v.vx + c * v.vy) * dt;
    X_WB.yaw += v.wz * dt;
  }
  EXPECT_TRUE(arrived);
  EXPECT_NEAR(X_WB.x, 5, params.goal_tolerance);
  EXPECT_NEAR(X_WB.y, 3, params.goal_tolerance);
  EXPECT_NEAR(X_WB.yaw, 1.0, params.yaw_tolerance);
}

TEST(SolveNavigationStep, RejectsNonFinitePosesAndTimeGoingBackwards) {
  const NavigatorParams params;
  NavigationState state;
  NavigationGoal goal;
  goal.X_WGoal = {1, 0, 0};
  const auto bad = SolveNavigationStep(
      params, goal, {std::numeric_limits<double>::quiet_NaN(), 0, 0}, 0.0, &state);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, core::ErrorCode::kInvalidArgument);
  ASSERT_TRUE(SolveNavigationStep(params, goal, {0, 0, 0}, 1.0, &state).has_value());
  const auto back = SolveNavigationStep(params, goal, {0, 0, 0}, 0.5, &state);
  ASSERT_FALSE(back.has_value());
  EXPECT_EQ(back.error().code, core::ErrorCode::kInvalidArgument);
}

TEST(SolveNavigationStep, TargetObjectAtTheGoalIsNotAnObstacle) {
  // The goal is 0.45 m in front of a small object (closer than the robot radius + margin is
  // not, but its points would block the last approach if they were obstacles).
  NavigatorParams params = MakeNavParams(AvoidanceMethod::kRotationalWithFallback);
  NavigationState state;
  NavigationGoal goal;
  goal.X_WGoal = {2.0, 0, 0};
  goal.target = ExclusionDisc{Eigen::Vector2d(2.3, 0), 0.1};
  Eigen::Matrix2Xd object(2, 3);
  object << 2.28, 2.3, 2.32, 0, 0.02, -0.02;
  core::Pose2d X_WB{0, 0, 0};
  bool arrived = false;
  for (double t = 0; t < 30 && !arrived; t += 0.05) {
    UpdatePerceptions(params, goal, t, object, &state);
    const auto step = SolveNavigationStep(params, goal, X_WB, t, &state);
    ASSERT_TRUE(step.has_value());
    arrived = step->mode == NavigationMode::kArrived;
    X_WB.x += step->twist.vx * 0.05;
    X_WB.y += step->twist.vy * 0.05;
  }
  EXPECT_TRUE(arrived);
  EXPECT_TRUE(state.memory.points.empty());
}

}  // namespace
}  // namespace youbot::engine
