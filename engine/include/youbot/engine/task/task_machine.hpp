#pragma once
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/engine/navigation/navigator.hpp"

namespace youbot::engine {

/// Steps of the seed's sequential function chart (section 6.2): start, 1–6 pick, 7–12 place.
/// The wire (task object `step`, events) carries the number, `step_name` the name (TaskSteps()).
enum class TaskStep : int {
  kStart = 0,
  kFindObject,
  kApproachObject,
  kCircleObject,
  kGraspSynthesis,
  kPlanGrasp,
  kGrasp,
  kFindReleaseSurface,
  kApproachReleaseSurface,
  kCircleReleaseSurface,
  kPlacing,
  kPlanPlace,
  kPlace,
};
inline constexpr int kNumTaskSteps = 13;

/// One row of the chart: what the rest of the product (the machine's timeouts, the server's
/// task object and stream, the API's step list, the dashboard) knows of a step.
struct TaskStepInfo {
  TaskStep step;
  std::string_view name;     ///< wire name: step_name, the keys of step_durations
  bool navigates;            ///< drives the base to find or reach a target: bounded by the
                             ///< navigation timeout, not the motion one; its camera looks run
                             ///< beside the motion
  bool carrying;             ///< the object is in the gripper (the place half)
  std::string_view summary;  ///< one line for people (API docs, dashboard)
};

/// The chart, one row per step, in order (row i is step i).
const std::array<TaskStepInfo, kNumTaskSteps>& TaskSteps();
const TaskStepInfo& StepInfo(TaskStep step);
inline int StepNumber(TaskStep step) { return static_cast<int>(step); }
/// The step after `step` in the chart (kPlace: itself).
TaskStep NextStep(TaskStep step);
/// The step's wire name, e.g. "circle_object".
std::string_view TaskStepName(TaskStep step);
/// The same by number; "unknown" outside 0..12.
std::string_view TaskStepName(int step);

enum class TaskOutcome { kRunning, kSucceeded, kFailed, kCancelled };

/// Why a task ended without success (the task object's error.code): one of core::ErrorCode,
/// the vocabulary of every other error too (kObjectNotFound, kReleaseSurfaceNotFound,
/// kNoGraspFound, kUnreachable, kGraspFailed, kNoPathFound, kCancelled, kEStop, kInternal).
using core::ErrorCode;

/// What the machine asks the perception side (server/runtime/task_runner) to compute. The
/// answer comes back as one of the events below, in a later call.
enum class PerceptionRequest {
  kNone,
  kLookForObject,    ///< one frame, object colour → TargetSighted
  kAddObjectView,    ///< one frame, object colour, kept for the merged model → TargetSighted
  kSynthesiseGrasps, ///< merge the views, pre-process, generate and select → GraspsSynthesised
  kTrackObject,      ///< one frame registered (ICP) onto the merged model → ObjectTracked
  kLookForSurface,   ///< one frame, release colour → TargetSighted
  kAddSurfaceView,   ///< one frame, release colour, kept → TargetSighted
  kSolvePlacing,     ///< seed 6.4 placing pose → PlacingSolved
  kPlanPlace,        ///< base + arm configuration for the placing pose → PlaceMotionPlanned
  kVerifyPlacement,  ///< one frame after release, object colour → PlacementVerified
};

/// Everything constant about a task (Params half). Times in seconds of robot time.
struct TaskConfig {
  ArmModel arm = MakeYoubotArmModel();
  NavigatorParams navigator;
  double gripper_min = 0.02;        ///< opening range [m]
  double gripper_max = 0.043;
  core::ArmVector camera_clear_q = (core::ArmVector() << 0.5, 0.02, -0.03, 0.04, 0.12).finished();
  ///< folded arm turned on joint 1 out of the camera's view (START; folded at q1 = 0.02 the
  ///< gripper hides the image's top-left corner) [rad]
  core::ArmVector folded_q = (core::ArmVector() << 0.02, 0.02, -0.03, 0.04, 0.12).finished();
  ///< the folded rest pose: the arm folds there first after a place or a grasp given up (the way
  ///< the folds were tried on), then turns on joint 1 to camera_clear_q [rad]
  core::ArmVector carry_q = core::ArmVector::Zero();  ///< arm pose while carrying; Zero() →
                                                      ///< the candle pose (arm straight up)
  double search_yaw_rate = 0.6;     ///< steps 1, 7: turning speed [rad/s]
  double search_angle = 6.6;        ///< give up after turning this far [rad]
  double look_period = 0.2;         ///< a new camera look at most this often [s]
  double object_standoff = 0.65;    ///< step 2: base centre this far from the object [m]
  double surface_standoff = 0.62;   ///< step 8: base centre this far from the nearest surface point
  int object_views = 4;             ///< step 3: views evenly spread over an arc around the
  double object_view_arc = 4.712;   ///< object, the first where the robot arrived, this far
                                    ///< round counter-clockwise (3π/2: every side face is seen) [rad]
  int surface_views = 1;            ///< step 9 (the top face is seen from one side)
  double surface_view_arc = 0.6;    ///< [rad]
  double base_gain = 1.2;           ///< direct base moves: P gain [1/s]
  double base_speed = 0.25;         ///< direct base moves: speed limit [m/s]
  double base_yaw_rate = 0.6;       ///< [rad/s]
  double base_tolerance = 0.01;     ///< arrived within [m] …
  double base_yaw_tolerance = 0.02; ///< … and [rad]
  double base_stuck_time = 3;       ///< steps 6, 12: no progress to the stand for this long is
                                    ///< blocked: go on from where the base is, if it can [s]
  double arm_tolerance = 0.015;     ///< joint moves converged within [rad]
  double cartesian_speed = 0.05;    ///< TCP speed of the straight-line segments [m/s]
  double lift_height = 0.10;        ///< grasp → lift [m]
  double preplace_height = 0.05;    ///< pre-place above the placing pose [m] (a vertical
                                    ///< tool reaches less far the higher it is)
  double retreat_height = 0.05;     ///< after release [m]
  double segment_limit_margin = 0.002;  ///< joint margin while driving a Cartesian segment
  double segment_limit_slack = 0.006;   ///< … a joint past it is held at it when the TCP then
                                        ///< stays within this of the segment [m]
                                        ///< (the plans keep 0.02–0.05 rad, which covers where
                                        ///< the base actually stopped; this only keeps the arm
                                        ///< off its hard stops) [rad]
  double gripper_settle = 1.6;      ///< closing / opening takes at most this [s]
  double empty_margin = 0.0005;     ///< closed within this of gripper_min = closed on nothing [m]
                                    ///< (the pads give about 0.5 mm each under the squeeze: an
                                    ///< object w wide reads w − 1 mm, nothing reads gripper_min;
                                    ///< with 1 mm a 2.2 cm can held read 2.1 cm, "empty")
  double min_squeeze = 0.004;       ///< a grasp needs the faces under its pads this much
                                    ///< wider than gripper_min [m] (2.5 mm gave the concave
                                    ///< object's walls grasps that slipped: a CI run failed it)
  int max_grasp_attempts = 3;       ///< grasps tried (re-synthesised) before grasp_failed
  int max_place_attempts = 3;       ///< places tried (the surface approached again from
                                    ///< another side) before the object is set down …
  int max_setdowns = 1;             ///< … on the floor to be grasped again with a grasp that
                                    ///< lets go on the surface, this many times; then unreachable
  double drop_confirm = 0.3;        ///< carrying, the gripper holds nothing this long: the
                                    ///< object was dropped on the way [s]
  double navigation_timeout = 90;   ///< steps 2, 8 [s]
  double motion_timeout = 30;       ///< any other phase [s]
  double segment_plan_margin = 0.03;  ///< joint margin a segment is planned with: where the
                                    ///< arm alone keeps less, the base moves along [rad]
  double line_hold_timeout = 4;     ///< a whole-robot segment waits this long at most for
                                    ///< the base to catch up [s]
  double slide_out = 0.10;          ///< step 12: the base's sideways slide after the retreat [m]
                                    ///< (6 cm left the pads 1.4 cm clear of a 3 cm can after a
                                    ///< 3 cm rise, and the fold swept them back into it)
  double verify_backoff = 0.3;      ///< step 12: the base backs off this far after placing,
                                    ///< so the object is beyond the camera's near limit [m] …
  double verify_backoff_timeout = 6;  ///< … for at most this long, then the camera checks [s]
  int verify_looks = 4;             ///< step 12: looks for the placed object before giving up: from
                                    ///< there, from verify_backoff farther back, then turned by
  double verify_turn = 0.5;         ///< ± this each way (it rolled or fell out of view) [rad];
                                    ///< not seen in any is grasp_failed, never a success
  int verify_restands = 2;          ///< step 12: a back-off found blocked (a ray hit ahead on the
                                    ///< way, or no progress) is tried again from this many stands
  double verify_restand_turn = 0.6; ///< … moved round the placed object by ± this [rad], the side
                                    ///< away from what blocked it first
  double verify_block_distance = 0.06;  ///< a ray hit this close to the chassis a step ahead
                                        ///< on the way back, and nearer than now, blocks it [m]
  double verify_progress_time = 1.5;    ///< no 1 cm nearer the back-off stand for this long
                                        ///< blocks it too (pushing against what the rays miss) [s]
  double verify_near = 0.7;         ///< a look from nearer (the object cut off by the view's
                                    ///< upper edge) stands at least this far from it: the depth
                                    ///< camera's 0.5 m near limit ahead of the base centre [m]
  double view_clearance = 0.05;     ///< step 3: a view pose whose chassis comes this close to
  int view_block_points = 4;        ///< this many remembered obstacle points (3 cm cells; fewer
                                    ///< are stray pixels) is blocked [m]
  int approach_turns = 15;          ///< steps 2, 8: a blocked approach goal moves round the
                                    ///< target by ±0.4 rad at a time, this often at most
  double circle_step = 0.5;         ///< steps 3, 9: the base drives round the circle of view
                                    ///< poses towards a point this far ahead on it [rad]
  double circle_step_out = 0.1;     ///< … moved in or out by this when obstacles block it [m]
  double stand_pass_clearance = 0.45;  ///< step 6: the way to the grasp stand goes round the
                                    ///< object when straight it would pass nearer than this [m]
  double circle_min_pass = 0.45;    ///< … or straight to the view pose when that way passes
                                    ///< the object this far off (chassis half-width + 0.27) [m]
  double carry_in_rise = 0.025;     ///< step 6: the base carries the gripper in this much above
                                    ///< the pre-grasp when the headroom allows (the arm then
                                    ///< lowers it) [m]
  double overhang_lift = 0.02;      ///< step 6: under an overhang the grasp rises this much
                                    ///< (within the headroom) before the base backs it out [m]
  double carry_move_time = 10;      ///< step 6: the base carrying the arm in or out from under an
                                    ///< overhang stops after this long [s]
  double carry_block_time = 4;      ///< step 6: the arm not at the carry pose after this long is
  double carry_withdraw = 0.35;     ///< blocked (a board above): the base backs out this far [m]
  double view_timeout = 15;         ///< step 3: a view pose not reached in this long is skipped
                                    ///< when two views are in hand already (an obstacle on
                                    ///< the circle) [s]
  // Steps 1, 7: memory first, then a turn, then exploration (SearchPhase).
  double memory_decay = 300;        ///< a remembered sighting's confidence decays with this time
                                    ///< constant [s] …
  double memory_min_confidence = 0.2;  ///< … and is not recalled below this
  double memory_match = 0.35;       ///< a sighting this near (x, y) a remembered one of the same
                                    ///< colour is the same thing seen again [m]
  double recall_range = 1.6;        ///< kRecall: drive towards what is remembered until this near,
  double recall_timeout = 40;       ///< for at most this long, then turn [s]
  int recall_looks = 3;             ///< looks facing a remembered place that see nothing → forget it
  bool explore = true;              ///< after a full turn without a sighting, drive to new
                                    ///< vantage points and turn there (Machine::NextVantage:
                                    ///< the most floor not looked over yet per metre driven)
  int explore_vantages = 6;         ///< at most this many vantage points reached (and twice as
                                    ///< many given up on) …
  double explore_distance = 18;     ///< … this much base travel while exploring [m] …
  double explore_seconds = 240;     ///< … and this much time exploring [s]
  double explore_radius_max = 3.6;  ///< vantage points within this of where the search began [m]
  double explore_grid = 0.5;        ///< candidate vantage points on a grid of this [m]
  double explore_min_gain = 0.03;   ///< a vantage must look over this share of the area anew
  double view_near = 0.6;           ///< a full turn looks over the floor between these distances
  double view_far = 2.2;            ///< (depth near limit; where the view's top meets the floor) [m]
  double grasp_lookout = 0.0;       ///< step 6: a stand the base drives more than
  double grasp_lookout_drive = 0.25; ///< … this far to, or turns more than 10 × this [m], [rad]
                                    ///< to, is first stopped short of, facing the object from
                                    ///< this far, and the object tracked again (0: never) [m].
                                    ///< Off: at 0.75 a loaded CI run found the base "blocked"
                                    ///< on its way to the lookout in the demo scene
  int grasp_unsticks = 2;           ///< step 6: blocked short of the stand and out of the
  double unstick_backout = 0.25;    ///< arm's reach, the base backs out this far from the
                                    ///< object, turned as at the stand, and comes in again,
                                    ///< this many times, before unreachable [m]
  double vantage_timeout = 35;      ///< a vantage not reached in this long is given up [s]
  bool camera_obstacles = true;     ///< steps 1, 2, 7, 8: the camera's obstacle points feed the
                                    ///< navigator (with or without proximity rays)
};

/// What the camera saw of one of the task's two colours, remembered in W across steps: the
/// object seen while looking for the surface, the surface while looking for the object.
struct RememberedSighting {
  bool surface = false;              ///< release colour (else object colour)
  Eigen::Vector3d p_WCentroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_WNearest = Eigen::Vector3d::Zero();
  int points = 0;                    ///< of the largest sighting
  double top = 0;                    ///< highest its points were seen (95th percentile of z) [m]
  bool top_clipped = false;          ///< … in a view whose top edge cut it: it may be higher
  int sightings = 0;                 ///< frames that saw it
  int misses = 0;                    ///< looks facing it from near that did not
  double first_seen = 0, last_seen = 0;  ///< [s]
};
/// Confidence in [0, 1): more sightings raise it, time and misses lower it.
double Confidence(const RememberedSighting& m, double time, const TaskConfig& config);

/// Where the search looked (task object `result.search`).
struct SearchRecord {
  std::vector<core::Pose2d> looked_from;  ///< poses where a full turn was made (W)
  std::vector<core::Pose2d> vantages;     ///< vantage points driven to while exploring (W)
  std::vector<core::Pose2d> given_up;     ///< vantage points chosen and given up on (no way
                                          ///< there, not reached in time): not counted in the
                                          ///< bound of vantages, never chosen again (W)
  int recalls = 0;                        ///< searches that went to a remembered sighting
  int recalled_found = 0;                 ///< … and saw it there
  double explore_distance = 0;            ///< base travel while exploring [m]
  double explore_seconds = 0;             ///< time exploring [s]
  // The bounds it explored within (TaskConfig).
  int max_vantages = 0;
  double max_distance = 0, max_seconds = 0, max_radius = 0;  ///< [m], [s], [m]
};

/// The grasp chosen by synthesis (step 4), in W (odometry frame of the task).
struct GraspPlan {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();          ///< TCP at the grasp
  Eigen::Isometry3d X_WE_pregrasp = Eigen::Isometry3d::Identity(); ///< before closing in
  core::Pose2d base;                 ///< base pose of the chosen whole-body configuration
  Redundancy redundancy;
  double opening = 0.03;             ///< l1 [m]
  Eigen::Matrix2Xd keepout = Eigen::Matrix2Xd(2, 0);  ///< obstacle points (W) the chassis keeps
                                     ///< off when a segment moves the base [m]
  int admissible = 0;                ///< admissible grasps generated
  int feasible = 0;                  ///< feasible after selection
  double score = 0;
  /// Under an overhang (a bench's board, a shelf's upper board over the object): the gripper
  /// rises no more than `headroom` after closing [m], and the base carries the TCP `withdraw`
  /// along `out` (unit, horizontal, W: from the object towards where the robot stands) in and
  /// out from under it with the arm held still, before and after the arm moves alone [m].
  /// withdraw 0: nothing is overhead.
  double headroom = std::numeric_limits<double>::infinity();
  double withdraw = 0;
  Eigen::Vector2d out = Eigen::Vector2d::Zero();
};

/// Placing motion (steps 10–11).
struct PlacePlan {
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();           ///< TCP at release
  Eigen::Isometry3d X_WE_preplace = Eigen::Isometry3d::Identity();  ///< above it
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();           ///< object at release
  core::Pose2d base;
  core::ArmVector q = core::ArmVector::Zero();
  Eigen::Matrix2Xd keepout = Eigen::Matrix2Xd(2, 0);  ///< the support's points (W) [m]
  std::optional<Eigen::Isometry3d> X_WE_retreat;  ///< after release; unset = straight up
  core::Pose2d preplace_base;       ///< where the pre-place is taken when the arm alone misses
                                    ///< it from `base` (whole-robot lowering)
};

// ---- per-step state ----
// What a step carries only while it runs (its own small chart and bookkeeping), one type per
// kind of step, held in TaskState::in_step; entering a step starts it afresh.

/// Steps 3, 9: drive to the next view pose, then stand still and take the view.
enum class CirclePhase { kDrive, kLook };
/// Step 6: to the grasp stand, the pre-grasp, in along the approach, close, (check), lift, to
/// the carry pose; after an empty grasp: back off upwards, fold, approach again.
/// Under an overhang (GraspPlan::withdraw) the stand and the pre-grasp lie `withdraw` out from
/// under it: the base carries the arm, held as at the grasp, in (kBaseIn; the arm then mends
/// what the base missed, kCloseIn, or goes straight to the grasp when that line is just out of
/// reach, kReachIn) and, after a lift within the headroom, out again (kWithdraw). A carry pose
/// the arm does not reach (raised into a board over the grasp all the same) backs the base out
/// first (kCarryWithdraw) and raises it again.
/// A drive to a far stand first stops at a lookout short of it, facing the object, and tracks
/// it again there (kToLookout, kLookout): the odometry drifts most while the base turns.
enum class GraspPhase {
  kToStand, kToPregrasp, kBaseIn, kCloseIn, kReachIn, kClosing, kLift, kWithdraw, kToCarry,
  kCarryWithdraw, kBackOff, kRefold, kToLookout, kLookout
};
/// Step 12: to the place stand (or, when the arm alone misses the pre-place, a stand from which
/// the whole robot comes down), the pre-place, lower, open, retreat, fold, back away and check;
/// a place given up with the object held low withdraws to the carry pose.
/// After the retreat the open fingers may still reach round the object (a retreat that rose
/// short): the base slides them out sideways along the pads' plane first (kSlideOut), with the
/// arm held, before the fold swings the arm (joint 1 swept a released can over).
enum class PlacePhase {
  kToStand, kToPreplaceStand, kToPreplace, kLower, kOpening, kRetreat, kSlideOut, kFold, kBackAway,
  kWithdraw
};
std::string_view PhaseName(CirclePhase phase);
std::string_view PhaseName(GraspPhase phase);
std::string_view PhaseName(PlacePhase phase);

/// A straight TCP segment being driven (steps 6, 12); a whole-robot one moves the base too.
struct Segment {
  Eigen::Isometry3d from = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d to = Eigen::Isometry3d::Identity();
  core::Pose2d base_from, base_to;
  double paused = 0;  ///< time the segment waited for the base [s]
  int replans = 0;    ///< re-plans from where it got stuck
  double last = 0;    ///< time of the segment's previous cycle [s]
  bool held_at_limit = false;  ///< some pose of it was followed with a joint held at its limit
};
/// Where the base last moved on its way to a stand, and when (steps 6, 12: BaseStuck).
struct StandProgress {
  core::Pose2d pose;
  double time = -1;  ///< [s]
};

/// Step 0.
struct StartState {};
/// Steps 1, 7: to what the memory holds, else turning on the spot, then exploring.
enum class SearchPhase { kRecall, kTurn, kExplore };
std::string_view PhaseName(SearchPhase phase);
struct SearchState {
  SearchPhase phase = SearchPhase::kTurn;
  double searched = 0;  ///< yaw turned in this turn [rad]
  double last_yaw = 0;  ///< at the previous cycle [rad]
  int recalled = -1;    ///< kRecall: index into TaskState::memory
  int facing_looks = 0; ///< kRecall: looks taken facing it from near
  NavigationState navigation;        ///< kRecall, kExplore
  std::optional<core::Pose2d> goal;  ///< kRecall, kExplore: where the base drives (W)
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  ///< where the search began (W) [m]
  int vantage = 0;                   ///< vantage points chosen
  double explore_start = -1;         ///< time exploring began [s]; < 0: not yet
  double travel_start = 0;           ///< TaskState::base_travel then [m]
};
/// Steps 2, 8: potential-field navigation to a goal beside the target.
struct ApproachState {
  NavigationState navigation;
  std::optional<core::Pose2d> goal;  ///< the approach goal (W) [m, rad]
  int turns = 0;      ///< approach goals found blocked so far, and …
  double side = 0;    ///< … the bearing target → robot when the first was [rad]
};
/// Steps 3, 9: views of the target from a circle round it.
struct CircleState {
  CirclePhase phase = CirclePhase::kDrive;
  NavigationState navigation;        ///< step 3: obstacles remembered for choosing view poses
  std::optional<core::Pose2d> goal;  ///< the view pose being driven to (W)
  int view = 0;          ///< view poses done (taken or skipped)
  double direction = 1;  ///< +1 / −1: which way round the views go
  double radius = 0;     ///< of the circle, where the robot arrived [m]
  double heading = 0;    ///< bearing target → robot there [rad]
  bool ending = false;   ///< circling over: the base stops before the next step
};
/// Steps 4, 5, 10, 11: the robot stands while an answer is computed.
struct ThinkState {};
/// Step 6.
struct GraspState {
  GraspPhase phase = GraspPhase::kToStand;
  Segment segment;
  StandProgress progress;
  core::ArmVector q_lifted = core::ArmVector::Zero();  ///< the arm's set-point after the lift
  core::Pose2d withdraw_goal;   ///< kBaseIn, kWithdraw, kCarryWithdraw: where the base drives to
  bool withdrew = false;        ///< … done once
  bool empty = false;           ///< kWithdraw after an empty grasp: fold, then approach again
  bool lookout_decided = false; ///< kToStand: whether to look from a lookout first, decided
  core::Pose2d lookout;         ///< kToLookout: where
  bool lookout_blocked = false; ///< … the base was blocked on its way there
  int unsticks = 0;             ///< kToStand: times backed out after being blocked short of it
  bool backing_out = false;     ///< kToLookout is such a back-out: straight out at …
  double backout_yaw = 0;       ///< … the blocked yaw, then turned there to the stand's [rad]
};
/// Step 12.
struct PlaceState {
  PlacePhase phase = PlacePhase::kToStand;
  Segment segment;
  StandProgress progress;
  core::ArmVector q_preplace = core::ArmVector::Zero();  ///< the pre-place's arm set-point
  core::Pose2d backoff_goal;  ///< kBackAway: where the base backs off to before the check
  int verify_look = 0;        ///< looks for the placed object taken that saw nothing
  int restands = 0;           ///< kBackAway: stands moved round the placed object in this look
  double restand_bearing = 0; ///< … from this bearing (placed object → the blocked stand) [rad]
  double restand_sign = 1;    ///< … first to this side (+1: counter-clockwise)
  double best_to_go = 1e9;    ///< kBackAway: least distance to the stand so far [m] …
  double best_time = 0;       ///< … since this time [s]
  Eigen::Matrix2Xd blockers = Eigen::Matrix2Xd(2, 0);  ///< ray hits within 0.6 m on the way of a
                                                       ///< back-off (W), at most 32 [m]
  int stand_replans = 0;      ///< kToPreplaceStand: stands re-solved from where it stopped
  core::Pose2d slide_goal;    ///< kSlideOut: where the base slides the fingers out to
};
using StepState = std::variant<StartState, SearchState, ApproachState, CircleState, ThinkState,
                               GraspState, PlaceState>;

/// Data half: everything the machine carries from one call to the next. What stays across
/// steps is here; what one step carries is in `in_step`.
struct TaskState {
  TaskStep step = TaskStep::kStart;
  StepState in_step;
  TaskOutcome outcome = TaskOutcome::kRunning;
  std::optional<ErrorCode> failure;  ///< set when the task ended without success
  std::string message;
  bool started = false;
  double time = 0;                  ///< time of the last cycle [s]
  double step_start = 0, phase_start = 0;
  bool awaiting = false;            ///< a perception request is outstanding; the robot waits
  bool look_pending = false;        ///< a look of steps 1, 2, 7, 8 is outstanding; the robot keeps
                                    ///< searching or driving (other steps wait for it)
  double last_look = -1e9;
  bool target_known = false;
  Eigen::Vector3d p_WTarget = Eigen::Vector3d::Zero();   ///< centroid of what is sought [m]
  Eigen::Vector3d p_WNearest = Eigen::Vector3d::Zero();  ///< its point nearest the robot [m]
  GraspPlan grasp;
  PlacePlan place;
  int attempt = 0;                  ///< grasp attempts made
  int place_attempt = 0;            ///< place attempts given up (steps 11, 12)
  int setdowns = 0;                 ///< times the object was set down on the floor to be
                                    ///< grasped again (no place of its grasp could let go)
  bool setting_down = false;        ///< steps 10–12 set the held object down on the floor
  std::string setdown_reason;       ///< why: the last place attempt's error
  double empty_since = -1;          ///< carrying, the gripper has held nothing since [s]
  double place_side = 0;            ///< bearing surface → robot at the first one [rad]
  core::Pose2d pose;                ///< last measured base pose (odometry)
  core::ArmVector q = core::ArmVector::Zero();  ///< last measured arm joints
  core::ArmVector q_target = core::ArmVector::Zero();  ///< the arm's set-point
  double base_travel = 0;           ///< path length of the base [m]
  std::array<double, kNumTaskSteps> step_seconds{};  ///< time spent per step [s]
  double tracking_correction = 0;   ///< how far step 5's ICP correction moved the grasp [m]
  std::vector<RememberedSighting> memory;  ///< every look's sightings of both colours (W)
  SearchRecord search;              ///< where steps 1 and 7 looked
};

/// The base goal the current step drives to (approach goal, view pose), if any.
std::optional<core::Pose2d> BaseGoal(const TaskState& state);
/// The navigator's state of the current step (steps 1, 2, 3, 7, 8, 9), else null.
const NavigationState* StepNavigation(const TaskState& state);
/// The current step's phase name ("close_in"), "" for a step without phases.
std::string_view PhaseName(const TaskState& state);

// ---- events ----
/// Started once, with the first measurement.
struct TaskStarted {
  double time = 0;
  core::RobotState state;
};
/// Every control cycle.
struct CycleMeasured {
  double time = 0;
  core::RobotState state;                 ///< odometry is the pose used
  std::vector<RayPerception> rays;        ///< proximity rays in W
};
/// Answer to kLookFor* / kAdd*View.
struct TargetSighted {
  bool found = false;
  Eigen::Vector3d p_WCentroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_WNearest = Eigen::Vector3d::Zero();  ///< nearest to the base centre (x, y)
  int points = 0;
  double top = 0;  ///< 95th percentile of the target points' z (a surface's top) [m]
  bool top_clipped = false;  ///< some target point at the image's top edge: it may go on above
  Eigen::Matrix2Xd obstacles = Eigen::Matrix2Xd(2, 0);  ///< other points of the view above
                                                         ///< the floor (W, on the floor plane) [m]
  /// A look (kLookFor*) also segments the task's other colour in the same frame: the surface
  /// while looking for the object and the reverse, for the memory.
  struct Other {
    Eigen::Vector3d p_WCentroid = Eigen::Vector3d::Zero();
    Eigen::Vector3d p_WNearest = Eigen::Vector3d::Zero();
    int points = 0;
    double top = 0;  ///< as TargetSighted::top [m]
    bool top_clipped = false;
  };
  std::optional<Other> other;
};
struct GraspsSynthesised {
  bool ok = false;
  GraspPlan plan;
  ErrorCode reason = ErrorCode::kNoGraspFound;
  std::string message;
};
struct ObjectTracked {
  bool ok = false;
  Eigen::Isometry3d X_motion = Eigen::Isometry3d::Identity();  ///< object now = X_motion · before
};
struct PlacingSolved {
  bool ok = false;
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  ErrorCode reason = ErrorCode::kReleaseSurfaceNotFound;
  std::string message;
};
struct PlaceMotionPlanned {
  bool ok = false;
  PlacePlan plan;
  std::string message;
};
/// Answer to kVerifyPlacement: where the camera sees the object after release.
struct PlacementVerified {
  bool seen = false;        ///< object points in the frame
  bool on_surface = false;  ///< they stand on the release surface at the placing pose
  bool fell_over = false;   ///< on it, but much lower than placed (an upright object lying)
  bool cut_off = false;     ///< seen lower than it stood, but the view's upper edge cut it: its
                            ///< height is not known from here (not seen; look again from nearer)
  std::string message;      ///< what was seen (heights, distance)
  Eigen::Vector3d p_WCentroid = Eigen::Vector3d::Zero();  ///< of the points seen (W) [m]
};
struct CancelRequested {};
struct EStopLatched {};
using TaskEvent = std::variant<TaskStarted, CycleMeasured, TargetSighted, GraspsSynthesised,
                               ObjectTracked, PlacingSolved, PlaceMotionPlanned,
                               PlacementVerified, CancelRequested,
                               EStopLatched>;

/// One transition's output: the next state, robot set-points (applied in order), at most one
/// perception request, and human-readable event messages for the task log.
struct TaskTransition {
  TaskState next;
  std::vector<core::RobotCommand> commands;
  PerceptionRequest request = PerceptionRequest::kNone;
  std::vector<std::string> messages;
};

/// All task logic, with no clock, thread or I/O. An event the state cannot accept (a perception
/// answer nobody asked for, anything after the task ended) returns kBusy.
core::Expected<TaskTransition> Transition(const TaskState& state, const TaskEvent& event,
                                          const TaskConfig& config);

}  // namespace youbot::engine
