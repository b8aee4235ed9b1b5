#pragma once
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"

namespace youbot::engine {

/// Pose at s ∈ [0, 1] of the straight Cartesian segment from X_WFrom to X_WTo (translation
/// linear, rotation by slerp); s is clamped.
Eigen::Isometry3d CalcLinePose(const Eigen::Isometry3d& X_WFrom, const Eigen::Isometry3d& X_WTo,
                               double s);

/// Arm set-point q_u [rad] that puts the TCP at X_WE with the base standing at X_WB (the
/// closed-form arm IK, elbow up, forward reach, limits shrunk by `limit_margin` [rad]).
/// @returns the errors of SolveArmIk (kUnreachable, kJointLimit, kInvalidArgument).
core::Expected<core::ArmVector> SolveArmSetpoint(const ArmModel& model, const core::Pose2d& X_WB,
                                                 const Eigen::Isometry3d& X_WE,
                                                 double limit_margin = 0.02);

/// Twist of B in B that drives the omnidirectional base straight to X_WGoal: P control on the
/// position error in W and on the yaw error, limited to `speed` [m/s] and `yaw_rate` [rad/s].
core::BaseTwist CalcBaseApproachTwist(const core::Pose2d& X_WB, const core::Pose2d& X_WGoal,
                                      double gain, double speed, double yaw_rate);

/// True when the chassis footprint (0.570 × 0.357 m, grown by `clearance` [m]) of a base at
/// X_WB contains none of the points p_W (2×N, in W).
bool IsFootprintClear(const core::Pose2d& X_WB, const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                      double clearance);
/// How far the point p_W lies outside the chassis footprint of a base at X_WB, in the sense of
/// the grown footprints above (it is inside the one grown by c when the gap is below c; negative
/// inside the chassis) [m].
double CalcFootprintGap(const core::Pose2d& X_WB, const Eigen::Vector2d& p_W);
/// How many of the points p_W (2×N, in W) that footprint contains.
int CountFootprintPoints(const core::Pose2d& X_WB, const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                         double clearance);

/// Base pose at the end of a straight TCP segment X_WFrom → X_WTo that the whole robot follows
/// when the arm alone cannot (seed 3: the base takes over what the arm's limits refuse, e.g.
/// joint 4 while lifting an object off a raised support): the base moves linearly from X_WB
/// to the returned pose while the TCP runs the segment, and the arm reaches every one of
/// `samples` + 1 poses along it from the base pose of the same fraction, confirmed on
/// 5 × `samples` + 1 (limits shrunk by limit_margin [rad]). The shift is in the base's own x and y (yaw kept), on a 0.01 m grid up
/// to max_shift [m], the smallest that works and keeps the chassis footprint `clearance` [m]
/// off `keepout` (2×N, W). @returns X_WB when the arm alone follows the segment;
/// kUnreachable when no shift does.
core::Expected<core::Pose2d> SolveSegmentBase(const ArmModel& model, const core::Pose2d& X_WB,
                                              const Eigen::Isometry3d& X_WFrom,
                                              const Eigen::Isometry3d& X_WTo,
                                              const Eigen::Ref<const Eigen::Matrix2Xd>& keepout,
                                              double limit_margin, double clearance = 0.01,
                                              double max_shift = 0.15, int samples = 10);

/// Whole-robot configuration for a TCP pose next to a support (steps 11 and 5): scans ρ2 over
/// its admissible range and, for a vertical tool, ρ4 within ±0.9 rad of the heading from
/// X_WB_now to the target — with ρ1 = 0 first, then ρ1 = ±0.4, ±0.8 rad, then ρ4 all round
/// (15° steps), each tier only when the one before found nothing; keeps the solutions within the joint limits (limit_margin) whose
/// footprint stays `clearance` [m] off `keepout` (2×N, W) and from whose base the arm alone
/// also reaches every pose of `also_reach` (pre-place, retreat) or, failing that, the point 60 %
/// or 35 % of the way from X_WE to it (the task then uses that shorter segment) — or, last of
/// all, with the base shifting along the segment (SolveSegmentBase) — and returns the one whose base
/// is nearest X_WB_now (position plus 0.3 m per radian of yaw). align_rho4 false: ρ4 round the
/// base's current heading instead of the bearing to the target (no ρ4 resolution, seed 7.3).
/// @returns kUnreachable when no scanned solution qualifies.
core::Expected<WholeBodyConfiguration> SolveSupportConfiguration(
    const ArmModel& model, const Eigen::Isometry3d& X_WE, const core::Pose2d& X_WB_now,
    const Eigen::Ref<const Eigen::Matrix2Xd>& keepout, double clearance = 0.04,
    double limit_margin = 0.05, const std::vector<Eigen::Isometry3d>& also_reach = {},
    bool align_rho4 = true);

}  // namespace youbot::engine
