#pragma once
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/navigation/occupancy_grid.hpp"
#include "youbot/engine/navigation/perception_memory.hpp"
#include "youbot/engine/navigation/potential_field.hpp"

namespace youbot::engine {

/// Everything constant about the navigator (Params half; built once).
struct NavigatorParams {
  PotentialFieldParams field;
  PerceptionMemoryParams memory;
  OccupancyGridParams grid;      ///< hard_radius should be field.robot_radius + safety_margin
  double goal_tolerance = 0.05;  ///< arrived within this distance [m] …
  double yaw_tolerance = 0.05;   ///< … and this heading error [rad]
  double stall_time = 4.0;       ///< stalled when the best progress has not improved by …
  double stall_progress = 0.15;  ///< … this much [m] for stall_time [s]
  double lookahead = 0.6;        ///< path following: carrot this far along the path [m]
  double replan_period = 2.0;    ///< while following a path, re-plan this often [s]
  double nominal_period = 0.05;  ///< control period assumed on the first call [s]
};

/// What the navigator is doing.
enum class NavigationMode {
  kReactive,    ///< potential field straight to the goal
  kGlobalPath,  ///< potential field along an A* path (after a stall; kRotationalWithFallback)
  kArrived,     ///< within tolerance: the command is zero
};

/// The goal of one navigation.
struct NavigationGoal {
  core::Pose2d X_WGoal;                               ///< base pose to reach in W
  Eigen::Vector2d v_WGoal = Eigen::Vector2d::Zero();  ///< feed-forward velocity of (4.2) [m/s]
  std::optional<ExclusionDisc> target;                ///< perceptions here are the target object,
                                                      ///< not obstacles
};

/// Data half: everything the navigator carries from one control cycle to the next. Start with
/// a default-constructed state; pass the same one to every call of one navigation.
struct NavigationState {
  PerceptionMemory memory;
  bool started = false;
  double last_time = 0;        ///< time of the previous step [s]
  core::BaseTwist last_twist;  ///< previous command (B) for the acceleration limit
  NavigationMode mode = NavigationMode::kReactive;
  double best_progress = 0;           ///< smallest distance-to-go since best_time [m]
  double best_time = 0;               ///< [s]
  bool stalled = false;               ///< a stall was detected (kKhatib / kRotational keep going)
  std::vector<Eigen::Vector2d> path;  ///< A* waypoints in W [m] (kGlobalPath)
  int path_segment = 0;               ///< segment of `path` the robot is on
  double plan_time = 0;               ///< when `path` was planned [s]
  OccupancyGrid grid;                 ///< the grid `path` was planned on
  int plans = 0;                      ///< number of A* plans made so far
};

/// Result of one control step.
struct NavigationStep {
  core::BaseTwist twist;  ///< command: twist of B expressed in B [m/s, rad/s]
  NavigationMode mode = NavigationMode::kReactive;
  bool stalled = false;  ///< no progress for stall_time (only meaningful without fallback)
  double clearance = 0;  ///< distance from the robot disc to the nearest remembered
                         ///< point (negative = inside the disc) [m]
  Eigen::Vector2d p_WCarrot = Eigen::Vector2d::Zero();  ///< point the field is attracted to [m]
};

/// Adds proximity rays (in W) seen at `time` [s] to the state's memory, erasing free space,
/// skipping the goal's target disc, and dropping expired points.
void UpdatePerceptions(const NavigatorParams& params, const NavigationGoal& goal, double time,
                       const std::vector<RayPerception>& rays, NavigationState* state);

/// Adds obstacle points (2×N in W [m], e.g. the depth camera's obstacle cloud projected on the
/// floor) seen at `time` [s].
void UpdatePerceptions(const NavigatorParams& params, const NavigationGoal& goal, double time,
                       const Eigen::Ref<const Eigen::Matrix2Xd>& p_W, NavigationState* state);

/// One control step at `time` [s] for base pose X_WB: goal velocity (4.2), obstacle avoidance
/// (params.field.method) on the perceptions remembered for at most reactive_ttl, acceleration
/// limit against the previous command, safety filter, then (4.3) into B. With
/// kRotationalWithFallback a stall switches to an A* path on the occupancy grid of the memory
/// (map_ttl), followed with the field until the goal is in line of sight.
/// @returns the step, or kNoPathFound when stalled and the grid has no path (trapped),
///          kInvalidArgument for non-finite poses or a time before the previous step.
core::Expected<NavigationStep> SolveNavigationStep(const NavigatorParams& params,
                                                   const NavigationGoal& goal,
                                                   const core::Pose2d& X_WB, double time,
                                                   NavigationState* state);

}  // namespace youbot::engine
