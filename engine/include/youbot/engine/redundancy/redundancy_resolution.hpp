#pragma once
#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"

namespace youbot::engine {

/// Tuning of the redundancy resolution of seed chapter 3.
struct RedundancyParams {
  /// k of the joint-limit penalty P (3.12), which the seed leaves open. Each factor
  /// (q−q_min)(q_max−q)/(q_max−q_min)² is at most 1/4, so the product of five is at most 1/1024;
  /// k = 1e4 gives P ≈ 1 mid-range, P ≈ 0.65 when every joint is 20 % of its range from a limit
  /// and P ≈ 0.06 at 10 %. (The whole-robot U_m grows with the arm's extension, so P is what
  /// keeps the optimum off the limits.)
  double penalty_k = 1e4;
  double gamma = 0.05;        ///< gradient-ascent gain of (3.13) [m per unit of ∂U/∂ρ2]
  double max_step = 0.01;     ///< largest ρ2 change per ascent step [m]
  double fd_step = 1e-5;      ///< central-difference step for ∂U/∂ρ2 [m]
  /// Distance kept from the ends of the admissible ρ2 range [m]. Those ends are the stretched
  /// (and folded) elbow, a singularity of the arm that the whole-robot U_m does not see (the
  /// base covers the lost direction), so U_m alone would drive the arm into it.
  double range_margin = 5e-3;
  IkOptions ik;
};

/// Joint-limit distance U_l (3.2): 1 at mid-range, 0 at a limit, negative outside (q in q_u).
double CalcJointLimitObjective(const ArmModel& model, const core::ArmVector& q);

/// Penalty factor P (3.12): ≈ 1 away from limits, 0 at a limit.
double CalcJointLimitPenalty(const ArmModel& model, const core::ArmVector& q, double k);

/// Manipulability U_m = √det(J_v J_vᵀ) (3.4) of the translational rows J_v (3×8) of the
/// whole-robot Jacobian, as in the seed's (3.6) [m³ per rad/m units of the columns].
double CalcManipulability(const core::WholeBodyJacobian& J);

/// Objective U (3.11): U_l when a limit is violated, U_m·P otherwise.
double CalcRedundancyObjective(const ArmModel& model, const core::Pose2d& X_WB,
                               const core::ArmVector& q, const RedundancyParams& params);

/// U as a function of ρ2 for a fixed tool pose and the other parameters (IK, then (3.11)).
/// @returns the IK's error where ρ2 admits no solution.
core::Expected<double> CalcObjectiveAtRho2(const ArmModel& model, const Eigen::Isometry3d& X_WE,
                                           const Redundancy& redundancy,
                                           const RedundancyParams& params);

/// One on-line gradient-ascent step on ρ2 (3.13) from redundancy.rho2: returns the next ρ2,
/// never outside the admissible range (kept range_margin inside it, hole included).
/// @returns kUnreachable when the pose admits no ρ2 at all.
core::Expected<double> CalcRho2AscentStep(const ArmModel& model, const Eigen::Isometry3d& X_WE,
                                          const Redundancy& redundancy,
                                          const RedundancyParams& params);

/// Runs CalcRho2AscentStep to convergence (|Δρ2| < tol) or max_iterations from redundancy.rho2
/// (when admissible) and from the two best points of a coarse scan of the admissible range;
/// returns the best summit (U(ρ2) has several hills where joint limits cut the range).
core::Expected<double> SolveRho2ByAscent(const ArmModel& model, const Eigen::Isometry3d& X_WE,
                                         Redundancy redundancy, const RedundancyParams& params = {},
                                         int max_iterations = 200, double tol = 1e-7);

/// ρ4 aligned with the goal (3.15): heading [rad] from the arm base (x_A ahead of the base
/// centre) to the goal position p_WG, so that a vertical tool needs the least base motion.
double CalcRho4Aligned(const ArmModel& model, const core::Pose2d& X_WB,
                       const Eigen::Vector3d& p_WG);

/// ρ1 that keeps a target in a base-fixed camera's horizontal field of view (3.16–3.17).
struct CameraViewResult {
  double rho1 = 0;       ///< [rad], within joint 1's range
  bool in_view = false;  ///< (3.16) holds for the resulting base heading
  double bearing_error = 0;  ///< |θ_B + camera yaw − bearing to target| [rad]
};
/// @param theta_arm heading of the arm plane in W required by the tool pose [rad]
/// @param p_WB_xy planned base position [m]; @param p_WT target position [m]
/// @param camera_yaw camera heading relative to the base x axis [rad]; @param fov full angle [rad]
CameraViewResult CalcRho1ForCameraView(const ArmModel& model, double theta_arm,
                                       const Eigen::Vector2d& p_WB_xy, const Eigen::Vector2d& p_WT,
                                       double camera_yaw, double fov, double limit_margin = 0.02);

}  // namespace youbot::engine
