#pragma once
// Seeded samplers and numeric references for kinematics tests and benchmarks.
#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "youbot/core/frames.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"

namespace youbot::test {

/// Uniform joint angles q_u within [q_min + margin, q_max − margin].
inline core::ArmVector RandomWithinLimits(const engine::ArmModel& model, std::mt19937& rng,
                                          double margin = 0.02) {
  core::ArmVector q;
  for (int i = 0; i < core::kNumArmJoints; ++i) {
    std::uniform_real_distribution<double> d(model.q_min[i] + margin, model.q_max[i] - margin);
    q[i] = d(rng);
  }
  return q;
}

inline core::Pose2d RandomBasePose(std::mt19937& rng) {
  std::uniform_real_distribution<double> xy(-3, 3), yaw(-M_PI, M_PI);
  return {xy(rng), xy(rng), yaw(rng)};
}

/// Random joints whose tool is exactly vertical (pointing down when `down`), within limits;
/// returns false when the draw failed (retry).
inline bool RandomVerticalWithinLimits(const engine::ArmModel& model, std::mt19937& rng, bool down,
                                       core::ArmVector* q_out, double margin = 0.02) {
  core::ArmVector q = RandomWithinLimits(model, rng, margin);
  core::ArmVector qc = engine::ToCandle(model, q);
  qc[3] = (down ? M_PI : 0.0) - qc[1] - qc[2];
  qc[3] = core::WrapAngle(qc[3]);
  q = engine::FromCandle(model, qc);
  if (!engine::IsWithinLimits(model, q, margin)) return false;
  *q_out = q;
  return true;
}

/// Largest position [m] and rotation [rad] difference between two poses.
inline std::pair<double, double> PoseError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const double dp = (a.translation() - b.translation()).norm();
  const double dr = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
  return {dp, dr};
}

/// Spatial twist [ω; v] between poses X0 → X1 over a step h (first order).
inline Eigen::Matrix<double, 6, 1> NumericTwist(const Eigen::Isometry3d& X0,
                                                const Eigen::Isometry3d& X1, double h) {
  const Eigen::Matrix3d dR = X1.linear() * X0.linear().transpose();
  const Eigen::AngleAxisd aa(dR);
  Eigen::Matrix<double, 6, 1> V;
  V.head<3>() = aa.axis() * aa.angle() / h;
  V.tail<3>() = (X1.translation() - X0.translation()) / h;
  return V;
}

}  // namespace youbot::test
