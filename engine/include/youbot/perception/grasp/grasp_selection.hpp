#pragma once
#include <vector>

#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/perception/cloud/point_cloud.hpp"
#include "youbot/perception/grasp/grasp_generation.hpp"

namespace youbot::perception {

/// Tuning of grasp selection (seed 5.5).
struct SelectionParams {
  GripperParams gripper;
  core::Pose2d X_WB_now;                          ///< current base pose (S_RM, ρ4)
  core::ArmVector q_now = core::ArmVector::Zero();  ///< current arm joints q_u (S_RM)
  double pregrasp_distance = 0.08;   ///< pre-grasp TCP this far back along −a_G [m]
  double limit_margin = 0.02;        ///< joint-limit safety margin [rad]
  int rho2_samples = 9;              ///< coarse ρ2 scan over the admissible range
  double limit_clearance = 0;        ///< the scan stops at a ρ2 whose joints keep this off their
                                     ///< limits (else takes the one that keeps the most) [rad];
                                     ///< 0: the first collision-free one
  double floor_clearance = 0.002;    ///< gripper and links stay this far above z = 0 [m]
  /// A grasp whose gripper would reach below floor_clearance is raised (along z) to
  /// floor_clearance + floor_lift_clearance, by at most max_floor_lift, when each pad then
  /// still holds floor_lift_contact of its object points and at least min_pad_points [m].
  double floor_lift_clearance = 0.004;
  double max_floor_lift = 0.03;
  double floor_lift_contact = 0.5;
  /// A gripper that meets P_obst at the grasp or the pre-grasp (the board or pedestal the object
  /// stands on) is raised in these steps, up to max_floor_lift, while the pads hold as above;
  /// 0: not raised [m].
  double support_lift_step = 0.003;
  int min_pad_points = 5;
  double obstacle_margin = 0.0;      ///< cuboids grown by this against P_obst [m]
  double link_width = 0.06;          ///< cross-section of the arm-link cuboids [m]
  double contact_epsilon = 0.008;    ///< ε of C_f1, C_f2 (5.16): depth in front of each pad in
                                     ///< which object points count as contact [m]
  double vertical_weight = 2.0;      ///< W of (5.20) for a vertical approach
  int refine_top = 3;                ///< best grasps whose ρ2 is refined by SolveRho2ByAscent
  bool use_spatial_index = true;
  bool align_rho4 = true;            ///< ρ4 aligned with the grasp (3.15); false: ρ4 is the base's
                                     ///< current heading (no resolution: seed 7.3's baseline)
};

/// A feasible grasp with its indices (5.13–5.19) and the motion that executes it.
struct ScoredGrasp {
  GraspCandidate grasp;
  double s_com = 0, s_ecom = 0, s_contact = 0, s_rm = 0, w = 1;
  double score = 0;                          ///< S (5.19) = W·S_CONTACT·S_ECOM
  engine::WholeBodyConfiguration configuration;  ///< base pose + q_u at the grasp
  engine::Redundancy redundancy;
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();           ///< TCP at the grasp
  Eigen::Isometry3d X_WE_pregrasp = Eigen::Isometry3d::Identity();  ///< TCP before closing in
};

/// The robot's collision cuboids (chassis, arm links 2–5 with the wrist, gripper fingers and
/// palm) for a configuration, in W.
std::vector<Cuboid> CalcRobotCuboids(const engine::ArmModel& model,
                                     const engine::WholeBodyConfiguration& configuration,
                                     const GripperParams& gripper, double opening,
                                     double link_width);

/// Feasibility (5.5.1, erratum 11): the whole-robot IK has a solution within the joint limits
/// for some ρ2 of a coarse scan (ρ1 = 0, elbow up, ρ4 = CalcRho4Aligned for a vertical tool, or
/// the base's heading without ρ4 resolution: SelectionParams::align_rho4),
/// the robot's cuboids at the grasp touch neither P_obst nor the floor nor (links and chassis)
/// the target, and the gripper at the pre-grasp is free too. A grasp whose fingers would reach
/// into the floor is first raised off it while its pads still hold the object (see
/// SelectionParams::floor_lift_clearance); the ScoredGrasp's grasp.position is then the raised
/// one. Then the stability and motion indices; the result is ranked by S, best first, and the
/// refine_top best get ρ2 from engine::SolveRho2ByAscent (seed 3.1) when that configuration is collision-free.
/// @param target the pre-processed object cloud P; @param obstacles P_obst [m], in W
/// @returns kNoGraspFound (condition "no_candidates" or "infeasible") when nothing is left.
core::Expected<std::vector<ScoredGrasp>> SelectGrasps(const engine::ArmModel& model,
                                                      const std::vector<GraspCandidate>& candidates,
                                                      const OrientedCloud& target,
                                                      const Eigen::Matrix3Xd& obstacles,
                                                      const SelectionParams& params = {});

}  // namespace youbot::perception
