#include "youbot/engine/dynamics/arm_dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <random>

#include "support/kdl_youbot_chain.hpp"

namespace youbot::engine {
namespace {

using core::ArmVector;

ArmVector RandomQ(const ArmModel& model, std::mt19937* rng) {
  ArmVector q;
  for (int i = 0; i < core::kNumArmJoints; ++i) {
    q[i] = std::uniform_real_distribution<double>(model.q_min[i], model.q_max[i])(*rng);
  }
  return q;
}

TEST(CalcGravityTorques, IsTheGradientOfThePotentialEnergy) {
  const ArmModel model = MakeYoubotArmModel();
  const ArmDynamicsModel dyn = MakeYoubotArmDynamics();
  std::mt19937 rng(42);
  for (int trial = 0; trial < 200; ++trial) {
    const ArmVector q = RandomQ(model, &rng);
    const double payload = trial % 2 ? 0.2 : 0.0;
    const ArmVector g = CalcGravityTorques(model, dyn, q, payload);
    ArmVector numeric;
    const double h = 1e-6;
    for (int i = 0; i < core::kNumArmJoints; ++i) {
      ArmVector qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      numeric[i] = (CalcPotentialEnergy(model, dyn, qp, payload) -
                    CalcPotentialEnergy(model, dyn, qm, payload)) /
                   (2 * h);
    }
    ASSERT_TRUE(g.isApprox(numeric, 1e-6) || (g - numeric).norm() < 1e-7)
        << "q [rad] = " << q.transpose() << "\n g = " << g.transpose()
        << "\n dV/dq = " << numeric.transpose();
  }
}

TEST(CalcGravityTorques, VerticalJointOneAndTheWristRollCarryNoGravityTorque) {
  // Joint 1's axis is vertical; every mass beyond joint 5 (link 5, payload) lies on its axis.
  const ArmModel model = MakeYoubotArmModel();
  const ArmDynamicsModel dyn = MakeYoubotArmDynamics();
  std::mt19937 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    const ArmVector g = CalcGravityTorques(model, dyn, RandomQ(model, &rng), 0.3);
    EXPECT_NEAR(g[0], 0, 1e-12);
    EXPECT_NEAR(g[4], 0, 1e-12);
  }
}

TEST(CalcGravityTorques,
     StretchedOutArmNeedsMoreShoulderTorqueThanTheCandleButWithinTheMotorLimit) {
  const ArmModel model = MakeYoubotArmModel();
  const ArmDynamicsModel dyn = MakeYoubotArmDynamics();
  ArmVector q_c_up = ArmVector::Zero();
  ArmVector q_c_out = ArmVector::Zero();
  q_c_out[1] = M_PI / 2;  // shoulder turned 90° from the candle: arm horizontal
  const ArmVector up = CalcGravityTorques(model, dyn, FromCandle(model, q_c_up));
  const ArmVector out = CalcGravityTorques(model, dyn, FromCandle(model, q_c_out));
  // Candle: only the 2 mm wrist offset leaves a lever.
  EXPECT_LT(up.segment<3>(1).cwiseAbs().maxCoeff(), 0.05);
  // Horizontal: the weight of links 2–5 on their lever arms, by hand from table D.1.
  const double arm = 9.81 * (1.318 * 0.078 + 0.821 * (0.155 + 0.068) +
                             0.769 * (0.155 + 0.135 + 0.062) + 0.678 * (0.155 + 0.135 + 0.125));
  EXPECT_NEAR(std::abs(out[1]), arm, 0.03 * arm);
  EXPECT_LT(std::abs(out[1]), model.tau_max[1]);
}

TEST(CalcGravityTorques, PayloadAddsItsWeightTimesItsLever) {
  const ArmModel model = MakeYoubotArmModel();
  const ArmDynamicsModel dyn = MakeYoubotArmDynamics();
  ArmVector q_c = ArmVector::Zero();
  q_c[1] = M_PI / 2;
  const ArmVector q = FromCandle(model, q_c);
  const ArmVector without = CalcGravityTorques(model, dyn, q);
  const ArmVector with = CalcGravityTorques(model, dyn, q, 0.1);
  const Eigen::Isometry3d X_AE = CalcArmTcpPose(model, q);
  const double lever = std::hypot(X_AE.translation().x() - 0.033, X_AE.translation().y());
  EXPECT_NEAR(std::abs(with[1] - without[1]), 0.1 * 9.81 * lever, 1e-3);
}

// The seed's DH chain (table A.4, q_dh = (170°, 155°, −146°, 192.5°, 167.5°) − q_u from
// youbot-reference.md) with table D.1's CoMs in its own frames: the mapped CoMs must land on
// the same points (up to the 2 mm wrist offset the DH table omits).
TEST(MakeYoubotArmDynamics, CentresOfMassMatchTheSeedsDhFramesOnTheUrdfChain) {
  const ArmModel model = MakeYoubotArmModel();
  const ArmDynamicsModel dyn = MakeYoubotArmDynamics();
  const double deg = M_PI / 180;
  const double offset[5] = {170 * deg, 155 * deg, -146 * deg, 192.5 * deg, 167.5 * deg};
  const double d[5] = {0.147, 0, 0, 0, 0.187}, a[5] = {0.033, 0.155, 0.135, 0, 0},
               alpha[5] = {M_PI / 2, 0, 0, M_PI / 2, 0};
  const Eigen::Vector3d com_dh[5] = {
      {-0.016, -0.0735, 0}, {-0.077, 0, 0}, {-0.067, 0, 0}, {0, 0, 0.062}, {0, 0, -0.062}};
  std::mt19937 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    const ArmVector q = RandomQ(model, &rng);
    const std::array<Eigen::Isometry3d, 7> X_BL = CalcLinkPoses(model, core::Pose2d{}, q);
    Eigen::Isometry3d X_BD = model.X_BA;  // DH frame 0 = arm_0
    for (int i = 0; i < 5; ++i) {
      const double theta = offset[i] - q[i];
      X_BD = X_BD * Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()) *
             Eigen::Translation3d(a[i], 0, d[i]) *
             Eigen::AngleAxisd(alpha[i], Eigen::Vector3d::UnitX());
      const Eigen::Vector3d p_dh = X_BD * com_dh[i];
      const Eigen::Vector3d p_urdf = X_BL[i + 1] * dyn.links[i].p_LCm;
      EXPECT_LT((p_dh - p_urdf).norm(), 0.003)
          << "link " << i + 1 << " q = " << q.transpose() << "\n DH " << p_dh.transpose()
          << "\n URDF " << p_urdf.transpose();
    }
  }
}

// The same chain in Orocos KDL with the mapped inertias: its RNE is an independent check of
// the velocity and acceleration terms too.
KDL::Chain MakeKdlChainWithInertia(const ArmDynamicsModel& dyn) {
  const KDL::Chain bare = test::MakeKdlYoubotChain();
  KDL::Chain chain;
  int joint = 0;
  for (const KDL::Segment& s : bare.segments) {
    if (s.getJoint().getType() == KDL::Joint::None) {
      chain.addSegment(s);
      continue;
    }
    const LinkInertia& l = dyn.links[joint++];
    const Eigen::Matrix3d& I = l.I_Cm_L;
    chain.addSegment(KDL::Segment(
        s.getJoint(), s.getFrameToTip(),
        KDL::RigidBodyInertia(
            l.mass, KDL::Vector(l.p_LCm.x(), l.p_LCm.y(), l.p_LCm.z()),
            KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)))));
  }
  return chain;
}

TEST(CalcInverseDynamics, MatchesOrocosKdlRecursiveNewtonEuler) {
  const ArmModel model = MakeYoubotArmModel();
  const ArmDynamicsModel dyn = MakeYoubotArmDynamics();
  const KDL::Chain chain = MakeKdlChainWithInertia(dyn);
  ASSERT_EQ(chain.getNrOfJoints(), 5u);
  KDL::ChainIdSolver_RNE solver(chain, KDL::Vector(0, 0, -9.81));
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> speed(-1.5, 1.5), accel(-3, 3);
  for (int trial = 0; trial < 100; ++trial) {
    const ArmVector q = RandomQ(model, &rng);
    ArmVector v, a;
    for (int i = 0; i < 5; ++i) {
      v[i] = speed(rng);
      a[i] = accel(rng);
    }
    KDL::JntArray kq(5), kv(5), ka(5), ktau(5);
    for (int i = 0; i < 5; ++i) {
      kq(i) = q[i];
      kv(i) = v[i];
      ka(i) = a[i];
    }
    KDL::Wrenches f_ext(chain.getNrOfSegments(), KDL::Wrench::Zero());
    ASSERT_GE(solver.CartToJnt(kq, kv, ka, f_ext, ktau), 0);
    const ArmVector tau = CalcInverseDynamics(model, dyn, q, v, a);
    for (int i = 0; i < 5; ++i) {
      ASSERT_NEAR(tau[i], ktau(i), 1e-9) << "joint " << i + 1 << " q = " << q.transpose()
                                         << " v = " << v.transpose() << " a = " << a.transpose();
    }
  }
}

}  // namespace
}  // namespace youbot::engine
