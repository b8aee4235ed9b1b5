#pragma once
#include <array>

#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"

namespace youbot::engine {

/// Constant description of the youBot arm on its base (URDF geometry, docs/conventions.md).
/// Built once by MakeYoubotArmModel(), never modified by an algorithm (Model half of a
/// Model/Data split). Joint angles everywhere are q_u, the driver / ROS convention.
struct ArmModel {
  Eigen::Isometry3d X_BA;                            ///< arm_0 in base_footprint B [m]
  std::array<Eigen::Isometry3d, core::kNumArmJoints> X_PJ;  ///< joint frame J_i in its parent
                                                     ///< (arm_0 for J_1, link i-1 otherwise) [m]
  std::array<Eigen::Vector3d, core::kNumArmJoints> axis;    ///< unit joint axis in J_i
  Eigen::Isometry3d X_LE;                            ///< TCP E in arm_link_5 [m]
  core::ArmVector q_min;                             ///< lower joint limits q_u [rad]
  core::ArmVector q_max;                             ///< upper joint limits q_u [rad]
  core::ArmVector v_max;                             ///< joint speed limits [rad/s]
  core::ArmVector tau_max;                           ///< joint torque limits [N·m]

  /// Planar parameters of the closed form, derived from the chain above by MakeArmModel().
  struct Planar {
    double z_A = 0;    ///< height of arm_0 above the floor [m]
    double x_A = 0;    ///< arm_0 ahead of the base centre [m]
    double d1 = 0;     ///< joint-2 axis above arm_0 [m]
    double a1 = 0;     ///< joint-2 axis ahead of the joint-1 axis [m]
    double a2 = 0;     ///< joint 2 → joint 3 [m]
    double a3 = 0;     ///< joint 3 → joint 4 [m]
    double w = 0;      ///< wrist offset, across the last link (URDF: -0.002) [m]
    double d5 = 0;     ///< joint-4 axis → TCP along the approach axis [m]
  } planar;
  /// Candle-zero angles q_c (arm straight up at q_c = 0): q_c = sign ⊙ q_u + offset.
  core::ArmVector candle_sign;
  core::ArmVector candle_offset;
};

/// The KUKA youBot of ../shared/docs/youbot-reference.md (URDF joint origins, driver limits).
ArmModel MakeYoubotArmModel();

/// Completes `planar`, `candle_sign` and `candle_offset` from X_BA, X_PJ, axis and X_LE.
/// @pre the chain has the youBot's structure (z, y, y, y, z axes, planar links 2..4).
ArmModel MakeArmModel(ArmModel chain);

/// Candle-zero angles q_c from q_u, and back (no wrapping).
core::ArmVector ToCandle(const ArmModel& model, const core::ArmVector& q_u);
core::ArmVector FromCandle(const ArmModel& model, const core::ArmVector& q_c);

/// Pose X_AE of the TCP E (grasp centre between the finger pads; z = approach, y = finger
/// sliding direction) in arm_0 A.
Eigen::Isometry3d CalcArmTcpPose(const ArmModel& model, const core::ArmVector& q);

/// Pose X_WE of the TCP in W for base pose X_WB.
Eigen::Isometry3d CalcTcpPose(const ArmModel& model, const core::Pose2d& X_WB,
                              const core::ArmVector& q);

/// Frames in W of arm_0, arm links 1..5 and the TCP (7 poses), for drawing and collisions.
std::array<Eigen::Isometry3d, 7> CalcLinkPoses(const ArmModel& model, const core::Pose2d& X_WB,
                                               const core::ArmVector& q);

/// Geometric Jacobian J_AE_A (6×5), rows [ω; v] of E in A: V_AE_A = J_AE_A · q̇_u.
core::ArmJacobian CalcArmJacobian(const ArmModel& model, const core::ArmVector& q);

/// Whole-robot geometric Jacobian J_WE_W (6×8) with respect to (x_B, y_B, yaw_B, q_u1..5),
/// rows [ω; v] of E in W (seed 3.6, erratum 4: the base-rotation column includes the arm).
core::WholeBodyJacobian CalcWholeBodyJacobian(const ArmModel& model, const core::Pose2d& X_WB,
                                              const core::ArmVector& q);

/// The redundancy parameters of seed chapter 2 (with the approach branch made explicit).
struct Redundancy {
  double rho1 = 0;     ///< arm plane relative to the base x axis = q_c1 [rad] (0 = straight ahead)
  double rho2 = 0.25;  ///< arm extension: horizontal distance from the joint-2 axis to the TCP,
                       ///< along the arm plane [m] (seed 2.12, wrist offset included)
  int rho3 = 1;        ///< +1 elbow up (q_c3 ≥ 0), -1 elbow down
  double rho4 = 0;     ///< heading of the arm plane in W when the tool is vertical [rad]
  bool flipped = false;  ///< approach branch: false = arm plane along the approach's heading;
                         ///< true = arm plane turned by π (tool leans back towards the base)
};

/// A whole-robot configuration: base pose X_WB and arm joints q_u.
struct WholeBodyConfiguration {
  core::Pose2d base;
  core::ArmVector q = core::ArmVector::Zero();
};

struct IkOptions {
  double vertical_tolerance = 1e-6;  ///< |horizontal part of the approach| below which the
                                     ///< tool counts as vertical (erratum 3)
  double limit_margin = 0;           ///< joint limits shrunk by this much [rad]
  bool enforce_limits = true;        ///< false: return the (wrapped) joints even off-limits
};

/// Heading θ of the arm plane and approach pitch φ (from straight up) for a tool pose, on the
/// given branch (vertical tool: θ = ρ4).
struct ArmPlane {
  double theta = 0;  ///< [rad] in W
  double phi = 0;    ///< [rad], π = pointing down
  bool vertical = false;
};
ArmPlane CalcArmPlane(const Eigen::Matrix3d& R_WE, const Redundancy& redundancy,
                      const IkOptions& options = {});

/// Closed-form whole-robot IK (seed 2.3, corrected). Never throws.
/// @returns kInvalidArgument for a non-finite pose or a non-rotation matrix;
///          kUnreachable with condition "dexterous_workspace" when the height cannot be reached
///          at this approach pitch (2.39), "rho2_range" when ρ2 is outside its admissible range
///          (2.40); kJointLimit with condition "joint_limit" naming the joint otherwise.
core::Expected<WholeBodyConfiguration> SolveWholeBodyIk(const ArmModel& model,
                                                        const Eigen::Isometry3d& X_WE,
                                                        const Redundancy& redundancy,
                                                        const IkOptions& options = {});

/// Admissible ρ2 for a tool pose (2.38–2.40, corrected): [lo, hi] minus the open hole
/// (hole_lo, hole_hi) where the wrist would come closer than |a2 − a3| to joint 2 (the hole is
/// empty when hole_lo ≥ hole_hi). Joint limits are not included.
struct Rho2Range {
  double lo = 0, hi = 0;
  double hole_lo = 0, hole_hi = 0;
  bool Contains(double rho2) const {
    return rho2 >= lo && rho2 <= hi && !(rho2 > hole_lo && rho2 < hole_hi);
  }
};
/// @returns kUnreachable "dexterous_workspace" when no ρ2 works at all.
core::Expected<Rho2Range> CalcRho2Range(const ArmModel& model, const Eigen::Isometry3d& X_WE,
                                        const Redundancy& redundancy,
                                        const IkOptions& options = {});

/// The redundancy parameters realised by a configuration (the inverse of SolveWholeBodyIk).
Redundancy CalcRedundancy(const ArmModel& model, const core::Pose2d& X_WB,
                          const core::ArmVector& q, const IkOptions& options = {});

/// Arm-only IK with the base standing still: the joints q_u that put the TCP at p_BE exactly
/// and as close as a 5-DoF arm can to R_BE (the approach is projected onto the arm's vertical
/// plane through joint 1; the rest of the rotation is realised by joint 5).
struct ArmIkSolution {
  core::ArmVector q = core::ArmVector::Zero();
  double orientation_residual = 0;  ///< angle between the asked and the realised rotation [rad]
};
/// @param X_BE desired TCP pose in base_footprint B
/// @param reach_back false: reach forward from joint 1 (ρ2 > 0); true: over the shoulder
/// @returns as SolveWholeBodyIk; kUnreachable "arm_plane" when the approach is perpendicular
///          to the only plane through the target.
core::Expected<ArmIkSolution> SolveArmIk(const ArmModel& model, const Eigen::Isometry3d& X_BE,
                                         int rho3 = 1, bool reach_back = false,
                                         const IkOptions& options = {});

/// Arm-only IK over every branch (elbow up or down, reaching forward or back over the
/// shoulder): of the limit-respecting solutions, those with the smallest orientation residual,
/// and of them the one nearest `q_near` (e.g. the current joints).
/// @returns kJointLimit when some branch reaches the pose but only outside the limits, else the
///          error of SolveArmIk.
core::Expected<ArmIkSolution> SolveArmIkNearest(const ArmModel& model, const Eigen::Isometry3d& X_BE,
                                                const core::ArmVector& q_near,
                                                const IkOptions& options = {});

/// True when every joint is within [q_min + margin, q_max − margin].
bool IsWithinLimits(const ArmModel& model, const core::ArmVector& q, double margin = 0);

}  // namespace youbot::engine
