#include "youbot/engine/kinematics/youbot_kinematics.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <kdl/chainfksolverpos_recursive.hpp>

#include "support/kdl_youbot_chain.hpp"
#include "support/kinematics_helpers.hpp"

namespace youbot::engine {
namespace {

using core::ArmVector;
using core::ErrorCode;

const ArmModel& Model() {
  static const ArmModel model = MakeYoubotArmModel();
  return model;
}

Eigen::Isometry3d KdlTcpInBase(const ArmVector& q) {
  static const KDL::Chain chain = test::MakeKdlYoubotChain();
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::JntArray j(5);
  for (int i = 0; i < 5; ++i) j(i) = q[i];
  KDL::Frame f;
  fk.JntToCart(j, f);
  return test::ToEigen(f);
}

TEST(CalcTcpPose, MatchesUrdfChainBuiltWithKdl) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 2000; ++trial) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng, 0.0);
    const auto [dp, dr] = test::PoseError(CalcTcpPose(Model(), {}, q), KdlTcpInBase(q));
    ASSERT_LT(dp, 1e-12) << "q [rad] = " << q.transpose();
    ASSERT_LT(dr, 1e-9) << "q [rad] = " << q.transpose();
  }
}

TEST(CalcTcpPose, CandlePointsStraightUpWithTheWristOffset) {
  ArmVector candle;
  candle << 2.96706, 1.13446, -2.54818, 1.78896, 2.92343;
  const Eigen::Isometry3d X = CalcTcpPose(Model(), {}, candle);
  EXPECT_NEAR(X.linear().col(2).z(), 1.0, 1e-9);  // approach axis up
  // 0.098 (arm_0) + 0.147 + 0.155 + 0.135 + 0.187 above the floor; 0.167 + 0.033 − 0.002 ahead.
  EXPECT_NEAR(X.translation().z(), 0.722, 1e-5);
  EXPECT_NEAR(X.translation().x(), 0.198, 1e-5);
  EXPECT_NEAR(X.translation().y(), 0.0, 1e-5);
  const ArmVector qc = ToCandle(Model(), candle);
  EXPECT_LT(qc.cwiseAbs().maxCoeff(), 1e-5);
}

TEST(CalcTcpPose, BasePoseMovesAndTurnsTheWholeArm) {
  std::mt19937 rng(42);
  const ArmVector q = test::RandomWithinLimits(Model(), rng);
  const core::Pose2d X_WB{1.5, -0.7, 0.9};
  const Eigen::Isometry3d expected = core::ToIsometry(X_WB) * CalcTcpPose(Model(), {}, q);
  const auto [dp, dr] = test::PoseError(CalcTcpPose(Model(), X_WB, q), expected);
  EXPECT_LT(dp, 1e-12);
  EXPECT_LT(dr, 1e-12);
}

TEST(CalcArmJacobian, MatchesFiniteDifferenceOfTcpPose) {
  std::mt19937 rng(42);
  const double h = 1e-7;
  for (int trial = 0; trial < 300; ++trial) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng);
    const core::ArmJacobian J = CalcArmJacobian(Model(), q);
    for (int i = 0; i < 5; ++i) {
      ArmVector qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Eigen::Matrix<double, 6, 1> V =
          test::NumericTwist(CalcArmTcpPose(Model(), qm), CalcArmTcpPose(Model(), qp), 2 * h);
      ASSERT_LT((J.col(i) - V).cwiseAbs().maxCoeff(), 1e-6) << "joint " << i << " q = " << q.transpose();
    }
  }
}

TEST(CalcWholeBodyJacobian, MatchesFiniteDifferenceIncludingBaseYaw) {
  std::mt19937 rng(42);
  const double h = 1e-7;
  for (int trial = 0; trial < 300; ++trial) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng);
    const core::Pose2d X_WB = test::RandomBasePose(rng);
    const core::WholeBodyJacobian J = CalcWholeBodyJacobian(Model(), X_WB, q);
    for (int i = 0; i < 8; ++i) {
      core::Pose2d bp = X_WB, bm = X_WB;
      ArmVector qp = q, qm = q;
      if (i == 0) { bp.x += h; bm.x -= h; }
      if (i == 1) { bp.y += h; bm.y -= h; }
      if (i == 2) { bp.yaw += h; bm.yaw -= h; }
      if (i >= 3) { qp[i - 3] += h; qm[i - 3] -= h; }
      const Eigen::Matrix<double, 6, 1> V = test::NumericTwist(CalcTcpPose(Model(), bm, qm),
                                                               CalcTcpPose(Model(), bp, qp), 2 * h);
      ASSERT_LT((J.col(i) - V).cwiseAbs().maxCoeff(), 1e-6) << "column " << i << " q = " << q.transpose();
    }
  }
}

// IK → FK round trip over random reachable poses: each pose comes from random joints within the
// limits and a random base pose, and the redundancy parameters that configuration realises.
TEST(SolveWholeBodyIk, RoundTripsTenThousandRandomReachablePoses) {
  std::mt19937 rng(42);
  double worst_p = 0, worst_r = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng, 1e-3);
    const core::Pose2d X_WB = test::RandomBasePose(rng);
    const Eigen::Isometry3d X_WE = CalcTcpPose(Model(), X_WB, q);
    const Redundancy rho = CalcRedundancy(Model(), X_WB, q);
    const auto solution = SolveWholeBodyIk(Model(), X_WE, rho);
    ASSERT_TRUE(solution.has_value()) << solution.error().message << "\nq = " << q.transpose();
    const auto [dp, dr] = test::PoseError(CalcTcpPose(Model(), solution->base, solution->q), X_WE);
    worst_p = std::max(worst_p, dp);
    worst_r = std::max(worst_r, dr);
    ASSERT_LT(dp, 1e-9) << "q = " << q.transpose();
    ASSERT_LT(dr, 1e-9) << "q = " << q.transpose();
    // ... and it is the same configuration: the parameters fix it uniquely.
    ASSERT_LT((solution->q - q).cwiseAbs().maxCoeff(), 1e-7) << "q = " << q.transpose();
  }
  RecordProperty("worst_position_error_m", std::to_string(worst_p));
  RecordProperty("worst_rotation_error_rad", std::to_string(worst_r));
}

TEST(SolveWholeBodyIk, RoundTripsVerticalToolPosesUpAndDown) {
  std::mt19937 rng(42);
  int solved = 0;
  for (int trial = 0; solved < 2000 && trial < 200000; ++trial) {
    ArmVector q;
    const bool down = trial % 4 != 0;
    if (!test::RandomVerticalWithinLimits(Model(), rng, down, &q, 1e-3)) continue;
    const core::Pose2d X_WB = test::RandomBasePose(rng);
    const Eigen::Isometry3d X_WE = CalcTcpPose(Model(), X_WB, q);
    const Redundancy rho = CalcRedundancy(Model(), X_WB, q);
    const auto solution = SolveWholeBodyIk(Model(), X_WE, rho);
    ASSERT_TRUE(solution.has_value()) << solution.error().message;
    const auto [dp, dr] = test::PoseError(CalcTcpPose(Model(), solution->base, solution->q), X_WE);
    ASSERT_LT(dp, 1e-9) << "q = " << q.transpose();
    ASSERT_LT(dr, 1e-9) << "q = " << q.transpose();
    ++solved;
  }
  EXPECT_EQ(solved, 2000);
}

// Seed 7.1: internal motions. Sweeping a redundancy parameter at a fixed tool pose moves the
// joints and the base but leaves the TCP where it is.
TEST(SolveWholeBodyIk, InternalMotionsLeaveTheToolPoseUnmoved) {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = core::MakeRotationFromRpy({0, M_PI, 0.3});  // pointing down
  X_WE.translation() = Eigen::Vector3d(1.0, 0.5, 0.05);
  Redundancy rho;
  rho.rho2 = 0.22;
  int count = 0;
  for (double rho1 = -1.5; rho1 <= 1.5; rho1 += 0.05) {
    for (double rho2 = 0.10; rho2 <= 0.30; rho2 += 0.01) {
      for (double rho4 = -M_PI; rho4 < M_PI; rho4 += 0.4) {
        rho.rho1 = rho1;
        rho.rho2 = rho2;
        rho.rho4 = rho4;
        const auto solution = SolveWholeBodyIk(Model(), X_WE, rho);
        if (!solution) continue;  // outside the admissible range or a limit
        const auto [dp, dr] = test::PoseError(CalcTcpPose(Model(), solution->base, solution->q), X_WE);
        ASSERT_LT(dp, 1e-9);
        ASSERT_LT(dr, 1e-9);
        EXPECT_NEAR(CalcRedundancy(Model(), solution->base, solution->q).rho2, rho2, 1e-9);
        ++count;
      }
    }
  }
  EXPECT_GT(count, 2000);
}

TEST(SolveWholeBodyIk, RejectsAPoseAboveTheArmWithDexterousWorkspace) {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.translation() = Eigen::Vector3d(1, 0, 0.80);  // above the candle TCP (0.722 m)
  const auto result = SolveWholeBodyIk(Model(), X_WE, Redundancy{});
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().code, ErrorCode::kUnreachable);
  EXPECT_EQ(result.error().condition, "dexterous_workspace");
}

TEST(SolveWholeBodyIk, RejectsAnOverstretchedArmWithRho2Range) {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = core::MakeRotationFromRpy({0, M_PI, 0});
  X_WE.translation() = Eigen::Vector3d(1, 0, 0.1);
  Redundancy rho;
  rho.rho2 = 0.60;  // wrist 0.6 m from joint 2: a2 + a3 = 0.29 m
  const auto result = SolveWholeBodyIk(Model(), X_WE, rho);
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().code, ErrorCode::kUnreachable);
  EXPECT_EQ(result.error().condition, "rho2_range");
}

TEST(SolveWholeBodyIk, RejectsAJointBeyondItsLimitWithJointLimit) {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = core::MakeRotationFromRpy({0, M_PI, 0});
  X_WE.translation() = Eigen::Vector3d(1, 0, 0.1);
  Redundancy rho;
  rho.rho2 = 0.2;
  rho.rho1 = 3.05;  // q_u1 = 170° − 3.05 rad < 0.0101 rad
  const auto result = SolveWholeBodyIk(Model(), X_WE, rho);
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().code, ErrorCode::kJointLimit);
  EXPECT_EQ(result.error().condition, "joint_limit");
}

TEST(SolveWholeBodyIk, RejectsNonFiniteInputWithInvalidArgument) {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.translation().x() = std::nan("");
  EXPECT_EQ(SolveWholeBodyIk(Model(), X_WE, Redundancy{}).error().code, ErrorCode::kInvalidArgument);
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2;
  EXPECT_EQ(SolveWholeBodyIk(Model(), scaled, Redundancy{}).error().code, ErrorCode::kInvalidArgument);
  Redundancy bad;
  bad.rho3 = 0;
  EXPECT_EQ(SolveWholeBodyIk(Model(), Eigen::Isometry3d::Identity(), bad).error().code,
            ErrorCode::kInvalidArgument);
}

TEST(SolveWholeBodyIk, FlippedBranchTurnsTheBaseByHalfATurn) {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = core::MakeRotationFromRpy({0, 2.2, 0.4});  // tilted, not vertical
  X_WE.translation() = Eigen::Vector3d(0.5, 0.2, 0.2);
  Redundancy normal, flipped;
  flipped.flipped = true;
  for (Redundancy* r : {&normal, &flipped}) {  // the middle of each branch's admissible range
    const auto range = CalcRho2Range(Model(), X_WE, *r);
    ASSERT_TRUE(range.has_value());
    r->rho2 = 0.5 * (range->lo + range->hi) + 0.01;
  }
  const auto a = SolveWholeBodyIk(Model(), X_WE, normal, {1e-6, 0, false});
  const auto b = SolveWholeBodyIk(Model(), X_WE, flipped, {1e-6, 0, false});
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(std::abs(core::WrapAngle(a->base.yaw - b->base.yaw)), M_PI, 1e-9);
  for (const auto* s : {&*a, &*b}) {
    const auto [dp, dr] = test::PoseError(CalcTcpPose(Model(), s->base, s->q), X_WE);
    EXPECT_LT(dp, 1e-9);
    EXPECT_LT(dr, 1e-9);
  }
}

TEST(CalcRho2Range, ContainsTheExtensionOfEveryReachableConfiguration) {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 2000; ++trial) {
    const ArmVector q = test::RandomWithinLimits(Model(), rng);
    const core::Pose2d X_WB = test::RandomBasePose(rng);
    const Redundancy rho = CalcRedundancy(Model(), X_WB, q);
    const auto range = CalcRho2Range(Model(), CalcTcpPose(Model(), X_WB, q), rho);
    ASSERT_TRUE(range.has_value());
    EXPECT_TRUE(range->Contains(rho.rho2 + 0 * 1e-12) || std::abs(rho.rho2 - range->lo) < 1e-9 ||
                std::abs(rho.rho2 - range->hi) < 1e-9)
        << rho.rho2 << " not in [" << range->lo << ", " << range->hi << "]";
  }
}

TEST(CalcRho2Range, EveryRho2InsideTheRangeSolvesWithoutLimits) {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = core::MakeRotationFromRpy({0, 2.5, 0});
  X_WE.translation() = Eigen::Vector3d(0.8, 0, 0.15);
  const auto range = CalcRho2Range(Model(), X_WE, Redundancy{});
  ASSERT_TRUE(range.has_value());
  IkOptions no_limits;
  no_limits.enforce_limits = false;
  for (double r = range->lo; r <= range->hi; r += (range->hi - range->lo) / 500) {
    Redundancy rho;
    rho.rho2 = r;
    EXPECT_EQ(SolveWholeBodyIk(Model(), X_WE, rho, no_limits).has_value(), range->Contains(r)) << r;
  }
  Redundancy outside;
  outside.rho2 = range->hi + 1e-3;
  EXPECT_FALSE(SolveWholeBodyIk(Model(), X_WE, outside, no_limits).has_value());
}

}  // namespace
}  // namespace youbot::engine

namespace youbot::engine {
namespace {

TEST(SolveArmIk, RecoversTheJointsOfEveryArmPoseWithTheBaseStill) {
  const ArmModel model = MakeYoubotArmModel();
  std::mt19937 rng(42);
  for (int trial = 0; trial < 5000; ++trial) {
    const core::ArmVector q = test::RandomWithinLimits(model, rng, 1e-3);
    const Eigen::Isometry3d X_BE = CalcTcpPose(model, {}, q);
    const Redundancy rho = CalcRedundancy(model, {}, q);
    // Whether the TCP is ahead of or behind the joint-1 axis along the arm plane.
    const bool back = rho.rho2 + model.planar.a1 < 0;
    const auto solution = SolveArmIk(model, X_BE, rho.rho3, back);
    ASSERT_TRUE(solution.has_value()) << solution.error().message << " q = " << q.transpose();
    EXPECT_LT(solution->orientation_residual, 1e-7);
    const auto [dp, dr] = test::PoseError(CalcTcpPose(model, {}, solution->q), X_BE);
    ASSERT_LT(dp, 1e-9) << "q = " << q.transpose();
    ASSERT_LT(dr, 1e-7) << "q = " << q.transpose();
  }
}

// Given only the pose, as a user of PUT /robot/arm gives it: every pose the arm can take
// (FK of joints inside the limits) is reached, exactly, whatever branch it was made on.
TEST(SolveArmIkNearest, RefusesNoReachablePoseOverEveryBranch) {
  const ArmModel model = MakeYoubotArmModel();
  std::mt19937 rng(20261218);
  int refused = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    const core::ArmVector q = test::RandomWithinLimits(model, rng, 0.0);
    const Eigen::Isometry3d X_BE = CalcTcpPose(model, {}, q);
    const core::ArmVector near = test::RandomWithinLimits(model, rng, 0.0);  // wherever the arm is
    const auto solution = SolveArmIkNearest(model, X_BE, near);
    if (!solution) {
      if (++refused <= 5) ADD_FAILURE() << solution.error().message << " q = " << q.transpose();
      continue;
    }
    EXPECT_LT(solution->orientation_residual, 1e-7);
    EXPECT_TRUE(IsWithinLimits(model, solution->q));
    const auto [dp, dr] = test::PoseError(CalcTcpPose(model, {}, solution->q), X_BE);
    ASSERT_LT(dp, 1e-9) << "q = " << q.transpose();
    ASSERT_LT(dr, 1e-7) << "q = " << q.transpose();
  }
  EXPECT_EQ(refused, 0) << "of 10000 reachable poses";
}

TEST(SolveArmIk, ReachesThePositionAndReportsTheRotationItCouldNotRealise) {
  const ArmModel model = MakeYoubotArmModel();
  Eigen::Isometry3d X_BE = Eigen::Isometry3d::Identity();
  X_BE.translation() = Eigen::Vector3d(0.40, 0.05, 0.10);  // off the arm's current plane
  X_BE.linear() = core::MakeRotationFromRpy({0, M_PI, 0.0});
  X_BE.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()) * X_BE.linear();  // tilt sideways
  const auto solution = SolveArmIk(model, X_BE);
  ASSERT_TRUE(solution.has_value()) << solution.error().message;
  const Eigen::Isometry3d X = CalcTcpPose(model, {}, solution->q);
  EXPECT_LT((X.translation() - X_BE.translation()).norm(), 1e-9);
  EXPECT_GT(solution->orientation_residual, 0.05);
  EXPECT_LT(solution->orientation_residual, 0.3 + 1e-9);
}

}  // namespace
}  // namespace youbot::engine
