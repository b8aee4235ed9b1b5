#pragma once
#include <Eigen/Core>
#include <vector>

#include "youbot/core/types.hpp"

namespace youbot::engine {

/// Which obstacle-avoidance field turns the goal velocity into a command (seed chapter 4).
enum class AvoidanceMethod {
  kKhatib,      ///< classic attractive + repulsive gradient field (Khatib 1986): stalls in traps
  kRotational,  ///< the seed's field: repulsive below d_rep, rotational between d_rep and d_rot
  kRotationalWithFallback,  ///< kRotational, plus stall detection and an A* path on a
                            ///< short-term occupancy grid (navigator.hpp); the default
};

/// Constant parameters of the base controller and of the avoidance fields. Distances are from the
/// base centre (origin of base_footprint B) to a perceived point, as in errata 6 and 13.
struct PotentialFieldParams {
  AvoidanceMethod method = AvoidanceMethod::kRotationalWithFallback;
  double position_gain = 1.0;         ///< K_p of (4.2) [1/s]
  double yaw_gain = 1.5;              ///< heading gain [1/s]
  double max_speed = 0.4;             ///< translational speed limit [m/s] (hardware: 0.8)
  double max_acceleration = 1.0;      ///< translational acceleration limit [m/s²]
  double max_yaw_rate = 1.0;          ///< [rad/s]
  double max_yaw_acceleration = 3.0;  ///< [rad/s²]
  double robot_radius = 0.336;    ///< circumscribed radius of the 0.570 × 0.357 m footprint [m]
  double safety_margin = 0.05;    ///< the robot disc never comes closer than this to a point [m]
  double safety_gain = 2.0;       ///< approach speed to a point ≤ gain × clearance [1/s]
  double d_rep = 0.50;            ///< repulsive field below this distance [m]
  double d_rot = 1.70;            ///< rotational field between d_rep and d_rot [m]
  bool rotate_ahead_only = true;  ///< the rotational band ignores points behind the robot
                                  ///< (p_BO · v_g ≤ 0); false = the seed's formula as printed
  double d_max = 0.672;           ///< clustering distance (4.11): robot's max encumbrance [m]
  double cluster_range = 3.0;     ///< only points this close to the base are clustered [m]
  double khatib_gain = 0.02;      ///< η of the classic repulsive potential [m³/s]
  double khatib_range = 0.8;      ///< ρ0: clearance beyond which Khatib's field vanishes [m]
};

/// Single-linkage clusters of perceived points (4.11): two points closer than `d_max` share a
/// cluster. @returns the cluster index of each column of p_W (0 … count−1).
std::vector<int> CalcClusters(const Eigen::Ref<const Eigen::Matrix2Xd>& p_W, double d_max,
                              int* count);

/// Goal velocity v_g of (4.2): feed-forward v_WGoal plus K_p (p_WGoal − p_WB), limited to
/// max_speed. Expressed in W [m/s].
Eigen::Vector2d CalcGoalVelocity(const PotentialFieldParams& params, const Eigen::Vector2d& p_WB,
                                 const Eigen::Vector2d& p_WGoal,
                                 const Eigen::Vector2d& v_WGoal = Eigen::Vector2d::Zero());

/// The obstacle-avoidance map A_oa(v_g, S_o) of (4.4) for params.method (kKhatib, or the seed's
/// field (4.6)–(4.14) with errata 5–7 for both rotational methods), followed by the speed limit
/// and the safety filter (erratum 13, see CalcSafeVelocity). Pure, allocation-free apart from the
/// clustering scratch.
/// @param p_WB base position in W [m]. @param p_WGoal goal position in W [m] (used for the
///        rotation direction (4.9)–(4.10)). @param v_WGoal goal velocity v_g in W [m/s].
/// @param p_WO perceived points in W, 2×N [m].
/// @returns the commanded translational velocity in W [m/s].
Eigen::Vector2d CalcAvoidanceVelocity(const PotentialFieldParams& params,
                                      const Eigen::Vector2d& p_WB, const Eigen::Vector2d& p_WGoal,
                                      const Eigen::Vector2d& v_WGoal,
                                      const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO);

/// Safety filter (erratum 13): limits the approach speed towards each perceived point to
/// safety_gain × (distance − robot_radius − safety_margin), so the robot disc converges to, but
/// does not cross, the margin; inside the margin the robot is pushed out. Also limits to max_speed.
/// @returns the filtered velocity in W [m/s].
Eigen::Vector2d CalcSafeVelocity(const PotentialFieldParams& params, const Eigen::Vector2d& p_WB,
                                 const Eigen::Vector2d& v_W,
                                 const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO);

/// One memoryless control step (4.4): twist of B in B that drives X_WB towards X_WGoal around
/// the perceived points p_WO (2×N, in W [m]); yaw goes to X_WGoal.yaw. No acceleration limit
/// (that needs the previous command: see SolveNavigationStep).
core::BaseTwist CalcBaseTwist(const PotentialFieldParams& params, const core::Pose2d& X_WB,
                              const core::Pose2d& X_WGoal,
                              const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO);

}  // namespace youbot::engine
