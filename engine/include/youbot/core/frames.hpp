#pragma once
#include <cmath>

#include <Eigen/Geometry>

#include "youbot/core/types.hpp"

namespace youbot::core {

inline constexpr double kPi = 3.14159265358979323846;

/// Wraps an angle to (-π, π] [rad].
inline double WrapAngle(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a <= 0) a += 2 * kPi;
  return a - kPi;
}

inline double DegToRad(double deg) { return deg * kPi / 180.0; }

/// X_WB of a planar pose as a 3-D isometry (z = 0, rotation about z).
inline Eigen::Isometry3d ToIsometry(const Pose2d& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(p.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(p.x, p.y, 0);
  return X;
}

/// Roll-pitch-yaw [rad] (R = Rz(yaw)·Ry(pitch)·Rx(roll), the ROS/URDF convention) of a rotation.
inline Eigen::Vector3d CalcRpy(const Eigen::Matrix3d& R) {
  const double pitch = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  if (std::abs(std::cos(pitch)) < 1e-9) {  // gimbal lock: put everything in yaw
    return {0.0, pitch, std::atan2(-R(0, 1), R(1, 1))};
  }
  return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

/// Rotation from roll-pitch-yaw [rad], R = Rz(yaw)·Ry(pitch)·Rx(roll).
inline Eigen::Matrix3d MakeRotationFromRpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

}  // namespace youbot::core
