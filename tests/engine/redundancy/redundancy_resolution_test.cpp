#include "youbot/engine/redundancy/redundancy_resolution.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "support/kinematics_helpers.hpp"
#include "youbot/core/frames.hpp"

namespace youbot::engine {
namespace {

using core::ArmVector;

const ArmModel& Model() {
  static const ArmModel model = MakeYoubotArmModel();
  return model;
}

Eigen::Isometry3d ToolPose(const Eigen::Vector3d& rpy, const Eigen::Vector3d& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = core::MakeRotationFromRpy(rpy);
  X.translation() = p;
  return X;
}

// Dense sweep of U over the admissible ρ2 range: the reference the ascent must reach.
struct Sweep {
  double best_rho2 = std::nan("");
  double best_u = -1e9;
};
Sweep DenseSweep(const Eigen::Isometry3d& X_WE, Redundancy rho, const RedundancyParams& params) {
  Sweep s;
  const auto range = CalcRho2Range(Model(), X_WE, rho);
  if (!range) return s;
  const double m = params.range_margin;  // the ascent's admissible range
  const int n = 20000;
  for (int i = 0; i <= n; ++i) {
    rho.rho2 = range->lo + (range->hi - range->lo) * i / n;
    if (rho.rho2 < range->lo + m || rho.rho2 > range->hi - m ||
        (rho.rho2 > range->hole_lo - m && rho.rho2 < range->hole_hi + m)) {
      continue;
    }
    const auto u = CalcObjectiveAtRho2(Model(), X_WE, rho, params);
    if (u && *u > s.best_u) {
      s.best_u = *u;
      s.best_rho2 = rho.rho2;
    }
  }
  return s;
}

TEST(CalcJointLimitObjective, IsOneAtMidRangeZeroAtALimitNegativeOutside) {
  const ArmVector mid = 0.5 * (Model().q_min + Model().q_max);
  EXPECT_NEAR(CalcJointLimitObjective(Model(), mid), 1.0, 1e-12);
  ArmVector at = mid;
  at[2] = Model().q_max[2];
  EXPECT_NEAR(CalcJointLimitObjective(Model(), at), 0.0, 1e-12);
  at[2] += 0.1;
  EXPECT_LT(CalcJointLimitObjective(Model(), at), 0.0);
}

TEST(CalcJointLimitPenalty, IsNearOneMidRangeAndZeroAtALimit) {
  const ArmVector mid = 0.5 * (Model().q_min + Model().q_max);
  EXPECT_GT(CalcJointLimitPenalty(Model(), mid, RedundancyParams{}.penalty_k), 0.99);
  ArmVector at = mid;
  at[0] = Model().q_min[0];
  EXPECT_NEAR(CalcJointLimitPenalty(Model(), at, RedundancyParams{}.penalty_k), 0.0, 1e-12);
}

TEST(CalcManipulability, DoesNotDependOnWhereTheBaseStands) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 100; ++trial) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng);
    const double here = CalcManipulability(CalcWholeBodyJacobian(Model(), {}, q));
    const double there = CalcManipulability(CalcWholeBodyJacobian(Model(), test::RandomBasePose(rng), q));
    EXPECT_NEAR(here, there, 1e-9 * std::max(1.0, here));
  }
}

TEST(CalcManipulability, GrowsWhenTheArmReachesFartherFromTheBase) {
  // The base's yaw moves the TCP with a lever = its distance from the base centre (seed 3.6).
  const Eigen::Isometry3d X_WE = ToolPose({0, M_PI, 0}, {1, 0, 0.1});
  Redundancy near, far;
  near.rho2 = 0.15;
  far.rho2 = 0.25;
  const auto a = SolveWholeBodyIk(Model(), X_WE, near);
  const auto b = SolveWholeBodyIk(Model(), X_WE, far);
  ASSERT_TRUE(a && b);
  EXPECT_LT(CalcManipulability(CalcWholeBodyJacobian(Model(), a->base, a->q)),
            CalcManipulability(CalcWholeBodyJacobian(Model(), b->base, b->q)));
}

// (3.13): the on-line ascent reaches the maximum of a dense sweep, for vertical and lateral tools
// (the seed's figures 3.1 and 3.2) and for random reachable poses.
TEST(SolveRho2ByAscent, ConvergesToTheMaximumOfADenseSweep) {
  const RedundancyParams params;
  std::vector<std::pair<Eigen::Isometry3d, Redundancy>> cases;
  cases.push_back({ToolPose({0, M_PI, 0.3}, {1, 0.5, 0.05}), Redundancy{}});   // vertical, floor
  cases.push_back({ToolPose({0, M_PI / 2, 0}, {1, 0, 0.25}), Redundancy{}});   // lateral
  cases.push_back({ToolPose({0, 2.3, 1.0}, {0, 1, 0.35}), Redundancy{}});      // tilted, on a table
  std::mt19937 rng(42);
  while (cases.size() < 40) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng, 0.1);
    const core::Pose2d X_WB = test::RandomBasePose(rng);
    Redundancy rho = CalcRedundancy(Model(), X_WB, q);
    cases.push_back({CalcTcpPose(Model(), X_WB, q), rho});
  }
  int climbed = 0;
  for (const auto& [X_WE, rho0] : cases) {
    const Sweep sweep = DenseSweep(X_WE, rho0, params);
    if (!(sweep.best_u > 0)) continue;  // no limit-free ρ2 for this ρ1/ρ3: nothing to climb to
    ++climbed;
    Redundancy start = rho0;
    start.rho2 = std::nan("");  // start from the middle of the admissible range
    const auto rho2 = SolveRho2ByAscent(Model(), X_WE, start, params, 2000, 1e-9);
    ASSERT_TRUE(rho2.has_value()) << rho2.error().message;
    Redundancy at = rho0;
    at.rho2 = *rho2;
    const double u = *CalcObjectiveAtRho2(Model(), X_WE, at, params);
    EXPECT_GE(u, sweep.best_u * (1 - 1e-3))
        << "rho2 = " << *rho2 << " vs sweep " << sweep.best_rho2 << "; pose\n" << X_WE.matrix();
    EXPECT_NEAR(*rho2, sweep.best_rho2, 2e-3);
  }
  // The three named cases and most random ones have something to climb (the skip above must not
  // empty the test).
  EXPECT_GE(climbed, 30) << "of " << cases.size();
}

TEST(CalcRho2AscentStep, NeverLeavesTheAdmissibleRange) {
  const RedundancyParams params{1e4, 50.0, 0.5};  // absurd gain: every step hits the boundary
  std::mt19937 rng(42);
  for (int trial = 0; trial < 500; ++trial) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng);
    const core::Pose2d X_WB = test::RandomBasePose(rng);
    const Eigen::Isometry3d X_WE = CalcTcpPose(Model(), X_WB, q);
    Redundancy rho = CalcRedundancy(Model(), X_WB, q);
    const auto range = CalcRho2Range(Model(), X_WE, rho);
    ASSERT_TRUE(range.has_value());
    for (int step = 0; step < 5; ++step) {
      const auto next = CalcRho2AscentStep(Model(), X_WE, rho, params);
      ASSERT_TRUE(next.has_value());
      ASSERT_TRUE(range->Contains(*next)) << *next << " outside [" << range->lo << ", " << range->hi << "]";
      rho.rho2 = *next;
    }
  }
}

TEST(CalcRho2AscentStep, PullsJointsBackInsideTheirLimits) {
  // Start where the IK solution violates a limit (U_l < 0): the ascent must end limit-free.
  const Eigen::Isometry3d X_WE = ToolPose({0, M_PI, 0}, {1, 0, 0.05});
  const auto range = CalcRho2Range(Model(), X_WE, Redundancy{});
  ASSERT_TRUE(range.has_value());
  Redundancy rho;
  rho.rho2 = range->lo + 1e-3;
  IkOptions free;
  free.enforce_limits = false;
  ASSERT_LT(CalcJointLimitObjective(Model(), SolveWholeBodyIk(Model(), X_WE, rho, free)->q), 0);
  const auto rho2 = SolveRho2ByAscent(Model(), X_WE, rho, RedundancyParams{}, 2000);
  ASSERT_TRUE(rho2.has_value());
  rho.rho2 = *rho2;
  EXPECT_TRUE(SolveWholeBodyIk(Model(), X_WE, rho).has_value());
}

TEST(CalcRho4Aligned, PointsFromTheArmBaseToTheGoal) {
  const core::Pose2d X_WB{1, 1, M_PI / 2};  // arm base at (1, 1.167)
  EXPECT_NEAR(CalcRho4Aligned(Model(), X_WB, {1, 3, 0}), M_PI / 2, 1e-12);
  EXPECT_NEAR(CalcRho4Aligned(Model(), X_WB, {2, 1.167, 0}), 0, 1e-12);
}

// (3.16–3.17): with the tool heading fixed, ρ1 turns the base so that its camera sees the target.
TEST(CalcRho1ForCameraView, TurnsTheBaseTowardsTheTarget) {
  const double fov = 58 * M_PI / 180;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), xy(-2, 2);
  int in_view = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const double theta_arm = angle(rng);
    const Eigen::Vector2d base(xy(rng), xy(rng)), target(xy(rng), xy(rng));
    const auto r = CalcRho1ForCameraView(Model(), theta_arm, base, target, 0.0, fov);
    const double yaw = theta_arm - r.rho1;
    const double bearing = std::atan2(target.y() - base.y(), target.x() - base.x());
    EXPECT_EQ(r.in_view, std::abs(core::WrapAngle(yaw - bearing)) < fov / 2);
    // joint 1 stays within its limits
    ArmVector qc = ArmVector::Zero();
    qc[0] = r.rho1;
    const double q1 = FromCandle(Model(), qc)[0];
    EXPECT_GE(q1, Model().q_min[0]);
    EXPECT_LE(q1, Model().q_max[0]);
    in_view += r.in_view;
  }
  // Joint 1 spans 334°: only a 26° band of relative headings cannot be compensated.
  EXPECT_GT(in_view, 950);
}

}  // namespace
}  // namespace youbot::engine
