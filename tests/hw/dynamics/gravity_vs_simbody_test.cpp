// engine's recursive Newton–Euler g(q) (tests/engine/dynamics) against the Simbody model of the
// simulation backend, built independently from the same table D.1.
#include <random>

#include <gtest/gtest.h>

#include "youbot/engine/dynamics/arm_dynamics.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot {
namespace {

TEST(CalcGravityTorques, AgreesWithTheSimbodyArmModel) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const engine::ArmDynamicsModel dyn = engine::MakeYoubotArmDynamics();
  std::mt19937 rng(42);
  for (int trial = 0; trial < 20; ++trial) {
    core::ArmVector q;
    for (int i = 0; i < core::kNumArmJoints; ++i) {
      q[i] = std::uniform_real_distribution<double>(model.q_min[i], model.q_max[i])(rng);
    }
    const core::ArmVector ours = engine::CalcGravityTorques(model, dyn, q);
    const core::ArmVector simbody = hw::CalcSimGravityTorques(q);
    // The simulated arm also carries the gripper fingers (≈ 0.01–0.015 N·m at joints 2–4 by
    // measurement, and a little at joint 5 as they sit off its axis).
    const double tol = 0.03;
    for (int i = 0; i < core::kNumArmJoints; ++i) {
      EXPECT_NEAR(ours[i], simbody[i], tol) << "joint " << i + 1 << " q = " << q.transpose()
                                            << "\n ours    " << ours.transpose()
                                            << "\n simbody " << simbody.transpose();
    }
  }
}

}  // namespace
}  // namespace youbot
