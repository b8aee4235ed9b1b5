#pragma once
// Private to hw/src/sim: the youBot's dynamic parameters and collision boxes, Simbody-free.

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"

namespace youbot::hw::internal {

/// Mass properties of one arm link in its URDF link frame L (the frame CalcLinkPoses gives).
struct LinkInertia {
  double mass = 0;                                   ///< [kg]
  Eigen::Vector3d p_LCm = Eigen::Vector3d::Zero();   ///< centre of mass in L [m]
  Eigen::Matrix3d I_Cm_L = Eigen::Matrix3d::Zero();  ///< inertia about the CoM, in L [kg m²]
};

/// Seed table D.1 (mass, principal inertias, CoM in the seed's Denavit–Hartenberg frame D_i,
/// which sits at the distal joint of link i), re-expressed in the URDF link frames of `model`:
/// X_LD is found by evaluating both chains at the same q (q_dh = offset − q_u, seed A.4).
std::array<LinkInertia, 5> MakeArmLinkInertias(const engine::ArmModel& model);

/// Pose X_AD_i of the seed's DH frame i (1..5) in arm_0 for q_u (index 0 = D_1).
std::array<Eigen::Isometry3d, 5> CalcDhFrames(const engine::ArmModel& model,
                                              const core::ArmVector& q);

/// Chassis mass and the total mass of the robot used for the base drive limits.
inline constexpr double kBaseMass = 20.0;  ///< [kg] youBot platform (datasheet ~20 kg)

/// A collision/render box fixed on a robot body.
struct RobotBox {
  int body = -1;  ///< -1 = base (in base_footprint B), 0..4 = arm link 1..5 (in L_i)
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          ///< full extents [m]
  Eigen::Isometry3d X_BS = Eigen::Isometry3d::Identity();  ///< in the body frame
};

/// Chassis (0.570 × 0.357 × 0.122 m, 0.015 m above the floor) and arm link boxes (approximate
/// shells around the URDF links), without the fingers.
std::vector<RobotBox> MakeRobotBoxes(const engine::ArmModel& model);

/// Finger pad size (x across, y along the sliding direction, z along the approach) [m].
inline const Eigen::Vector3d kPadSize(0.019, 0.014, 0.045);
/// Pad centre along the TCP approach axis: fingertips at 0.2175 − 0.187 = 0.0305 m past the TCP.
inline constexpr double kPadCentreZ = 0.0305 - 0.0225;  ///< [m] in E

/// Pose X_ES of finger pad `side` (+1 = +y of E, −1 = −y) for a pad-to-pad opening [m].
Eigen::Isometry3d CalcPadPose(int side, double opening);

/// Palm box behind the pads, in E.
inline const Eigen::Vector3d kPalmSize(0.05, 0.09, 0.03);
inline constexpr double kPalmCentreZ = -0.0145 - 0.02;  ///< [m] in E

}  // namespace youbot::hw::internal
