#include "youbot_dynamics.hpp"

#include <algorithm>
#include <cmath>

#include "youbot/core/frames.hpp"

namespace youbot::hw::internal {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

Isometry3d DhTransform(double theta, double d, double a, double alpha) {
  Isometry3d X = Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(theta, Vector3d::UnitZ()).toRotationMatrix();
  X = X * Eigen::Translation3d(0, 0, d) * Eigen::Translation3d(a, 0, 0) *
      Eigen::AngleAxisd(alpha, Vector3d::UnitX());
  return X;
}

}  // namespace

std::array<Isometry3d, 5> CalcDhFrames(const engine::ArmModel& model, const core::ArmVector& q) {
  // Seed table A.4. The DH joint angles follow from the candle-zero angles of the kinematics
  // (found by matching the DH frame origins to the URDF joint origins and the TCP; checked in
  // tests/hw/sim/youbot_dynamics_test.cpp): θ = (q_c1, π/2 − q_c2, −q_c3, π/2 − q_c4, q_c5 + π).
  const double kD[5] = {0.147, 0, 0, 0, 0.187};
  const double kA[5] = {0.033, 0.155, 0.135, 0, 0};
  const double kAlpha[5] = {core::kPi / 2, 0, 0, core::kPi / 2, 0};
  const core::ArmVector q_c = engine::ToCandle(model, q);
  const double theta[5] = {q_c[0], core::kPi / 2 - q_c[1], -q_c[2], core::kPi / 2 - q_c[3],
                           q_c[4] + core::kPi};
  std::array<Isometry3d, 5> out;
  Isometry3d X = Isometry3d::Identity();
  for (int i = 0; i < 5; ++i) {
    X = X * DhTransform(theta[i], kD[i], kA[i], kAlpha[i]);
    out[i] = X;
  }
  return out;
}

std::array<LinkInertia, 5> MakeArmLinkInertias(const engine::ArmModel& model) {
  // Seed table D.1.
  const double mass[5] = {1.39, 1.318, 0.821, 0.769, 0.678};
  const Vector3d inertia[5] = {{0.002952, 0.006009, 0.0058821},
                               {0.003114, 0.0005483, 0.003163},
                               {0.0017276, 0.0004196, 0.0018468},
                               {0.006764, 0.0010573, 0.000661},
                               {0.001934, 0.001602, 0.00689}};
  const Vector3d com[5] = {
      {-0.016, -0.0735, 0}, {-0.077, 0, 0}, {-0.067, 0, 0}, {0, 0, 0.062}, {0, 0, -0.062}};
  const core::ArmVector q = 0.5 * (model.q_min + model.q_max);
  const std::array<Isometry3d, 5> X_AD = CalcDhFrames(model, q);
  const std::array<Isometry3d, 7> X_WL = engine::CalcLinkPoses(model, core::Pose2d{}, q);
  const Isometry3d X_WA = X_WL[0];
  std::array<LinkInertia, 5> out;
  for (int i = 0; i < 5; ++i) {
    const Isometry3d X_LD = X_WL[i + 1].inverse() * X_WA * X_AD[i];
    // Erratum: the seed's link-4 moments (0.006764, 0.0010573, 0.000661) violate the triangle
    // inequality no rigid body can break; the largest is cut to the sum of the other two.
    Vector3d I_D = inertia[i];
    for (int a = 0; a < 3; ++a) {
      I_D[a] = std::min(I_D[a], I_D[(a + 1) % 3] + I_D[(a + 2) % 3]);
    }
    out[i].mass = mass[i];
    out[i].p_LCm = X_LD * com[i];
    const Eigen::Matrix3d R = X_LD.linear();
    out[i].I_Cm_L = R * I_D.asDiagonal() * R.transpose();
  }
  return out;
}

std::vector<RobotBox> MakeRobotBoxes(const engine::ArmModel& model) {
  std::vector<RobotBox> boxes;
  const auto add = [&](int body, const Vector3d& size, const Vector3d& p) {
    RobotBox b;
    b.body = body;
    b.size = size;
    b.X_BS = Isometry3d(Eigen::Translation3d(p));
    boxes.push_back(b);
  };
  add(-1, Vector3d(0.570, 0.357, 0.122), Vector3d(0, 0, 0.015 + 0.061));  // chassis
  // Links in their URDF frames: link i+1's joint origin is X_PJ[i+1].translation().
  add(0, Vector3d(0.09, 0.09, 0.09), Vector3d(0.0, 0, -0.04));  // turret
  const double l2 = model.X_PJ[2].translation().z(), l3 = model.X_PJ[3].translation().z();
  add(1, Vector3d(0.05, 0.07, l2 + 0.05), Vector3d(0, 0, 0.5 * l2));
  add(2, Vector3d(0.05, 0.06, l3 + 0.04), Vector3d(0, 0, 0.5 * l3));
  add(3, Vector3d(0.05, 0.05, 0.09), Vector3d(0, 0, 0.05));  // wrist up to the palm
  return boxes;
}

Isometry3d CalcPadPose(int side, double opening) {
  return Isometry3d(
      Eigen::Translation3d(0, side * (0.5 * opening + 0.5 * kPadSize.y()), kPadCentreZ));
}

}  // namespace youbot::hw::internal
