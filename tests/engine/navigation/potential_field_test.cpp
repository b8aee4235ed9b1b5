#include "youbot/engine/navigation/potential_field.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "youbot/core/frames.hpp"

namespace youbot::engine {
namespace {

using Eigen::Matrix2Xd;
using Eigen::Vector2d;

PotentialFieldParams SeedParams() {
  PotentialFieldParams p;
  p.method = AvoidanceMethod::kRotational;
  return p;
}

// A straight wall of points across the x axis at x = x0, from y0 to y1, every 3 cm.
Matrix2Xd Wall(double x0, double y0, double y1) {
  const int n = static_cast<int>((y1 - y0) / 0.03) + 1;
  Matrix2Xd p(2, n);
  for (int i = 0; i < n; ++i) p.col(i) = Vector2d(x0, y0 + i * 0.03);
  return p;
}

TEST(CalcClusters, SplitsGroupsFartherApartThanMaxEncumbrance) {
  Matrix2Xd p(2, 6);
  p << 0, 0.3, 0.6, 2.0, 2.3, 5.0,  //
      0, 0, 0, 0, 0.1, 5.0;
  int count = 0;
  const std::vector<int> c = CalcClusters(p, 0.672, &count);
  EXPECT_EQ(count, 3);
  EXPECT_EQ(c[0], c[1]);
  EXPECT_EQ(c[1], c[2]);
  EXPECT_EQ(c[3], c[4]);
  EXPECT_NE(c[0], c[3]);
  EXPECT_NE(c[3], c[5]);
}

TEST(CalcClusters, ChainsPointsTransitivelyLikeBruteForceSingleLinkage) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-4, 4);
  for (int trial = 0; trial < 20; ++trial) {
    Matrix2Xd p(2, 200);
    for (int i = 0; i < p.cols(); ++i) p.col(i) = Vector2d(u(rng), u(rng));
    int count = 0;
    const std::vector<int> c = CalcClusters(p, 0.672, &count);
    // Brute force: flood fill over pairs closer than d_max.
    std::vector<int> label(p.cols(), -1);
    int expected = 0;
    for (int i = 0; i < p.cols(); ++i) {
      if (label[i] >= 0) continue;
      std::vector<int> stack{i};
      label[i] = expected;
      while (!stack.empty()) {
        const int a = stack.back();
        stack.pop_back();
        for (int b = 0; b < p.cols(); ++b) {
          if (label[b] < 0 && (p.col(a) - p.col(b)).norm() < 0.672) {
            label[b] = expected;
            stack.push_back(b);
          }
        }
      }
      ++expected;
    }
    ASSERT_EQ(count, expected) << "trial " << trial;
    for (int i = 0; i < p.cols(); ++i) {
      for (int j = i + 1; j < p.cols(); ++j) {
        ASSERT_EQ(c[i] == c[j], label[i] == label[j])
            << "trial " << trial << " points " << i << ", " << j;
      }
    }
  }
}

TEST(CalcBaseTwist, DrivesStraightToGoalAtSpeedLimitInFreeSpaceExpressedInBase) {
  const PotentialFieldParams params = SeedParams();
  const core::Pose2d X_WB{1, 2, core::kPi / 2};  // base facing +y
  const core::Pose2d X_WGoal{5, 2, core::kPi / 2};
  const core::BaseTwist t = CalcBaseTwist(params, X_WB, X_WGoal, Matrix2Xd(2, 0));
  // Goal is along +x in W, i.e. to the right of the base: -y in B.
  EXPECT_NEAR(t.vx, 0, 1e-12);
  EXPECT_NEAR(t.vy, -params.max_speed, 1e-12);
  EXPECT_NEAR(t.wz, 0, 1e-12);
}

TEST(CalcBaseTwist, SlowsDownInProportionNearTheGoal) {
  const PotentialFieldParams params = SeedParams();
  const core::BaseTwist t = CalcBaseTwist(params, {0, 0, 0}, {0.1, 0, 0}, Matrix2Xd(2, 0));
  EXPECT_NEAR(t.vx, params.position_gain * 0.1, 1e-12);  // (4.2) with K_p
}

TEST(CalcAvoidanceVelocity, TurnsAroundAnObstacleOnTheSideTheRobotIsOn) {
  const PotentialFieldParams params = SeedParams();
  const Matrix2Xd wall = Wall(1.2, -0.5, 0.5);  // in the rotational band ahead
  const Vector2d p_WGoal(4, 0);
  for (double side : {+1.0, -1.0}) {
    const Vector2d p_WB(0, 0.05 * side);
    const Vector2d v_g = CalcGoalVelocity(params, p_WB, p_WGoal);
    const Vector2d v = CalcAvoidanceVelocity(params, p_WB, p_WGoal, v_g, wall);
    EXPECT_GT(v.y() * side, 0.1) << "side " << side << ": v = " << v.transpose();
    EXPECT_GT(v.x(), 0) << "keeps moving forward while turning";
  }
}

TEST(CalcAvoidanceVelocity, PenalisesRepulsionOnlyWhenMovingTowardsTheObstacle) {
  PotentialFieldParams params = SeedParams();
  // One point 0.45 m away (repulsive band), beside the robot vs straight ahead.
  Matrix2Xd beside(2, 1), ahead(2, 1);
  beside << 0, 0.45;
  ahead << 0.45, 0;
  const Vector2d p_WB(0, 0), p_WGoal(3, 0);
  const Vector2d v_g = CalcGoalVelocity(params, p_WB, p_WGoal);
  const Vector2d v_beside = CalcAvoidanceVelocity(params, p_WB, p_WGoal, v_g, beside);
  const Vector2d v_ahead = CalcAvoidanceVelocity(params, p_WB, p_WGoal, v_g, ahead);
  EXPECT_NEAR(v_beside.x(), params.max_speed, 1e-9) << "|cos α| = 0: passes at full speed";
  EXPECT_NEAR(v_beside.y(), 0, 1e-9);
  EXPECT_LT(v_ahead.x(), 0.05) << "|cos α| = 1: the approach is cancelled";
}

TEST(CalcAvoidanceVelocity, KhatibFieldHasAnEquilibriumInFrontOfAWall) {
  PotentialFieldParams params = SeedParams();
  params.method = AvoidanceMethod::kKhatib;
  const Matrix2Xd wall = Wall(1.0, -1.0, 1.0);
  // Walk the line towards the wall: somewhere the command changes sign (local minimum).
  bool forward = false, backward = false;
  double max_sideways = 0;
  for (double x = -1.0; x < 0.6; x += 0.01) {
    const Vector2d p_WB(x, 0);
    const Vector2d v_g = CalcGoalVelocity(params, p_WB, Vector2d(3, 0));
    const Vector2d v = CalcAvoidanceVelocity(params, p_WB, Vector2d(3, 0), v_g, wall);
    max_sideways = std::max(max_sideways, std::abs(v.y()));
    forward |= v.x() > 0.01;
    backward |= v.x() < -0.01;
  }
  EXPECT_TRUE(forward && backward);
  EXPECT_LT(max_sideways, 1e-3) << "symmetric: no way around";
}

TEST(CalcAvoidanceVelocity, NeverExceedsTheSpeedLimit) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-2, 2);
  for (AvoidanceMethod m : {AvoidanceMethod::kKhatib, AvoidanceMethod::kRotational}) {
    PotentialFieldParams params = SeedParams();
    params.method = m;
    for (int trial = 0; trial < 300; ++trial) {
      Matrix2Xd p(2, 30);
      for (int i = 0; i < p.cols(); ++i) p.col(i) = Vector2d(u(rng), u(rng));
      const Vector2d p_WB(u(rng), u(rng)), p_WGoal(u(rng), u(rng));
      const Vector2d v =
          CalcAvoidanceVelocity(params, p_WB, p_WGoal, CalcGoalVelocity(params, p_WB, p_WGoal), p);
      ASSERT_LE(v.norm(), params.max_speed + 1e-9) << "trial " << trial;
    }
  }
}

TEST(CalcSafeVelocity, RobotDiscNeverEntersTheMarginWhateverTheCommand) {
  // Integrate adversarial commands (straight at the nearest point) around random point sets:
  // the disc converges to the margin but never crosses it.
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.5, 1.5), angle(0, 2 * core::kPi);
  const PotentialFieldParams params = SeedParams();
  const double d_safe = params.robot_radius + params.safety_margin;
  for (int trial = 0; trial < 100; ++trial) {
    Matrix2Xd p(2, 20);
    for (int i = 0; i < p.cols(); ++i) {
      Vector2d q;
      do q = Vector2d(u(rng), u(rng));
      while (q.norm() < d_safe + 0.05);
      p.col(i) = q;
    }
    Vector2d p_WB(0, 0);
    const double a = angle(rng);
    const Vector2d push(std::cos(a), std::sin(a));
    double closest = 1e9;
    for (int k = 0; k < 400; ++k) {
      const Vector2d v = CalcSafeVelocity(params, p_WB, params.max_speed * push, p);
      p_WB += 0.05 * v;
      for (int i = 0; i < p.cols(); ++i) closest = std::min(closest, (p.col(i) - p_WB).norm());
    }
    ASSERT_GE(closest, d_safe - 0.01) << "trial " << trial << " push " << push.transpose();
  }
}

TEST(CalcSafeVelocity, PushesTheRobotOutWhenAPointIsInsideTheMargin) {
  const PotentialFieldParams params = SeedParams();
  Matrix2Xd p(2, 1);
  p << 0.3, 0;  // inside the disc
  const Vector2d v = CalcSafeVelocity(params, Vector2d::Zero(), Vector2d::Zero(), p);
  EXPECT_LT(v.x(), 0);
}

}  // namespace
}  // namespace youbot::engine
