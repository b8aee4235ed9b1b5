#pragma once
#include <Eigen/Core>
#include <array>

#include "youbot/core/types.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"

namespace youbot::engine {

/// Mass properties of one arm link, in its URDF link frame L_i (the frame CalcLinkPoses gives).
struct LinkInertia {
  double mass = 0;                                  ///< [kg]
  Eigen::Vector3d p_LCm = Eigen::Vector3d::Zero();  ///< centre of mass in L_i [m]
  Eigen::Matrix3d I_Cm_L = Eigen::Matrix3d::Zero();  ///< inertia about the CoM, axes of L_i [kg·m²]
};

/// Constant dynamic parameters of the arm (Model half), links 1..5.
struct ArmDynamicsModel {
  std::array<LinkInertia, core::kNumArmJoints> links;
  Eigen::Vector3d g_A = Eigen::Vector3d(0, 0, -9.81);  ///< gravity in arm_0 A (base level) [m/s²]
};

/// The seed's table D.1 mapped from its DH link frames onto the URDF link frames of
/// MakeYoubotArmModel(): DH frame i sits on joint i+1 (the TCP for i = 5) with x_i along the
/// link, so the CoM is re-expressed from there (link 1: (0.017, 0, −0.0545); 2: (0, 0, 0.078);
/// 3: (0, 0, 0.068); 4: (−0.002, 0, 0.062) on the joint-5 axis; 5: (0, 0, −0.005)) and the
/// principal inertias are permuted onto the matching URDF axes.
ArmDynamicsModel MakeYoubotArmDynamics();

/// Recursive Newton–Euler inverse dynamics of the arm on a still, level base: the joint
/// torques τ [N·m] (about each joint's axis, sign of q_u) that produce joint accelerations
/// `a` [rad/s²] at positions q (q_u) [rad] and speeds v [rad/s] under gravity, with an optional
/// point payload of `payload_mass` [kg] at the TCP (a grasped object).
core::ArmVector CalcInverseDynamics(const ArmModel& kinematics, const ArmDynamicsModel& dynamics,
                                    const core::ArmVector& q, const core::ArmVector& v,
                                    const core::ArmVector& a, double payload_mass = 0);

/// Gravity torques g(q) of (D.1) [N·m]: CalcInverseDynamics at v = a = 0. Commanding τ = g(q)
/// (D.2) holds the arm wherever it is put (manual guidance).
core::ArmVector CalcGravityTorques(const ArmModel& kinematics, const ArmDynamicsModel& dynamics,
                                   const core::ArmVector& q, double payload_mass = 0);

/// Potential energy of the links (and payload) in gravity, relative to arm_0 [J].
double CalcPotentialEnergy(const ArmModel& kinematics, const ArmDynamicsModel& dynamics,
                           const core::ArmVector& q, double payload_mass = 0);

}  // namespace youbot::engine
