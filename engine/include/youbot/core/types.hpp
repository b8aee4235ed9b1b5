#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace youbot::core {

inline constexpr int kNumArmJoints = 5;

using ArmVector = Eigen::Matrix<double, kNumArmJoints, 1>;       ///< arm joints [rad]
using ArmJacobian = Eigen::Matrix<double, 6, kNumArmJoints>;     ///< rows [ω; v]
using WholeBodyVector = Eigen::Matrix<double, 8, 1>;             ///< (x, y, yaw, q1..q5)
using WholeBodyJacobian = Eigen::Matrix<double, 6, 8>;           ///< rows [ω; v], cols as above

/// Planar pose of a frame on the floor: position [m] and yaw [rad] in its parent (usually W).
struct Pose2d {
  double x = 0;
  double y = 0;
  double yaw = 0;
};

/// Twist of the base B expressed in B: vx, vy [m/s], wz [rad/s].
struct BaseTwist {
  double vx = 0;
  double vy = 0;
  double wz = 0;
};

/// Pinhole intrinsics of a camera C (optical frame: x right, y down, z forward) [px].
struct CameraIntrinsics {
  int width = 320;
  int height = 240;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

/// One RGB-D frame: colour row-major RGB8, depth row-major [m] (0 = no reading), both
/// width × height; X_WC is the pose of the optical frame in W when the frame was taken.
struct RgbdFrame {
  double time = 0;  ///< [s] backend time
  CameraIntrinsics intrinsics;
  std::vector<std::uint8_t> rgb;  ///< 3 bytes per pixel
  std::vector<float> depth;       ///< [m]
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
};

}  // namespace youbot::core

namespace youbot::core {

/// Measured state of the whole robot. Joint angles in the youBot driver / ROS joint_states
/// convention q_u (zero at the folded calibration stop), see docs/conventions.md.
struct RobotState {
  double time = 0;                 ///< [s] backend time of the measurement
  Pose2d odometry;                 ///< X_WB estimated from the wheels (drifts)
  bool has_ground_truth = false;   ///< true in simulation
  Pose2d ground_truth;             ///< X_WB true (simulation only)
  BaseTwist base_velocity;         ///< measured twist of B in B
  ArmVector q = ArmVector::Zero();      ///< arm joint angles q_u [rad]
  ArmVector v = ArmVector::Zero();      ///< arm joint speeds [rad/s]
  ArmVector tau = ArmVector::Zero();    ///< arm joint torques [N·m]
  double gripper_opening = 0;      ///< distance between the finger pads [m]
  bool gripper_holding = false;    ///< fingers stopped on an object (sim: grasp constraint on)
  bool fault = false;              ///< backend fault (drive error, stale data)
  std::string fault_message;
};

enum class ArmMode { kNone, kPosition, kVelocity, kTorque };

/// One set-point for the robot. Fields left empty are not changed.
struct RobotCommand {
  bool has_base = false;
  BaseTwist base;                  ///< twist of B in B [m/s, rad/s]; zero = stop
  ArmMode arm_mode = ArmMode::kNone;
  ArmVector arm = ArmVector::Zero();  ///< q_u [rad] / [rad/s] / [N·m] per arm_mode
  bool has_gripper = false;
  double gripper_opening = 0;      ///< set-point [m], clamped by the backend to its range
};

/// One proximity ray around the base: where it points (in B) and what it measured.
struct ProximityReading {
  Eigen::Vector3d p_BS = Eigen::Vector3d::Zero();  ///< sensor origin in B [m]
  Eigen::Vector3d u_B = Eigen::Vector3d::UnitX();  ///< unit direction in B
  double range = 0;       ///< [m] distance to the first hit, or max_range when nothing
  double max_range = 1.5; ///< [m]
  bool hit = false;
};

}  // namespace youbot::core
