#include "youbot/engine/task/task_machine.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "youbot/core/frames.hpp"
#include "youbot/engine/task/motion_planner.hpp"

namespace youbot::engine {

const std::array<TaskStepInfo, kNumTaskSteps>& TaskSteps() {
  using S = TaskStep;
  static const std::array<TaskStepInfo, kNumTaskSteps> steps = {{
      {S::kStart, "start", false, false, "arm out of the camera's view, gripper open"},
      {S::kFindObject, "find_object", true, false, "turn on the spot until the object's colour is seen"},
      {S::kApproachObject, "approach_object", true, false, "drive to the object (potential fields)"},
      {S::kCircleObject, "circle_object", false, false, "views of the object from around it"},
      {S::kGraspSynthesis, "grasp_synthesis", false, false, "merge the views, generate and select grasps"},
      {S::kPlanGrasp, "plan_grasp", false, false, "track the object (ICP) before grasping"},
      {S::kGrasp, "grasp", false, false, "reach, close, check, lift, carry pose"},
      {S::kFindReleaseSurface, "find_release_surface", true, true, "turn until the release colour is seen"},
      {S::kApproachReleaseSurface, "approach_release_surface", true, true, "drive to the surface"},
      {S::kCircleReleaseSurface, "circle_release_surface", false, true, "views of the surface"},
      {S::kPlacing, "placing", false, true, "the placing pose on the surface (seed 6.4)"},
      {S::kPlanPlace, "plan_place", false, true, "base and arm configuration for the release"},
      {S::kPlace, "place", false, true, "lower, release, retreat, check the placement"},
  }};
  return steps;
}

const TaskStepInfo& StepInfo(TaskStep step) { return TaskSteps()[static_cast<std::size_t>(step)]; }

TaskStep NextStep(TaskStep step) {
  return step == TaskStep::kPlace ? step : static_cast<TaskStep>(StepNumber(step) + 1);
}

std::string_view TaskStepName(TaskStep step) { return StepInfo(step).name; }

std::string_view TaskStepName(int step) {
  return step >= 0 && step < kNumTaskSteps ? TaskSteps()[static_cast<std::size_t>(step)].name
                                           : std::string_view("unknown");
}

std::string_view PhaseName(CirclePhase phase) {
  switch (phase) {
    case CirclePhase::kDrive: return "drive";
    case CirclePhase::kLook: return "look";
  }
  return "unknown";
}

std::string_view PhaseName(GraspPhase phase) {
  switch (phase) {
    case GraspPhase::kToStand: return "to_stand";
    case GraspPhase::kToPregrasp: return "to_pregrasp";
    case GraspPhase::kCloseIn: return "close_in";
    case GraspPhase::kClosing: return "closing";
    case GraspPhase::kLift: return "lift";
    case GraspPhase::kToCarry: return "to_carry";
    case GraspPhase::kBackOff: return "back_off";
    case GraspPhase::kRefold: return "refold";
  }
  return "unknown";
}

std::string_view PhaseName(PlacePhase phase) {
  switch (phase) {
    case PlacePhase::kToStand: return "to_stand";
    case PlacePhase::kToPreplaceStand: return "to_preplace_stand";
    case PlacePhase::kToPreplace: return "to_preplace";
    case PlacePhase::kLower: return "lower";
    case PlacePhase::kOpening: return "opening";
    case PlacePhase::kRetreat: return "retreat";
    case PlacePhase::kFold: return "fold";
    case PlacePhase::kBackAway: return "back_away";
    case PlacePhase::kWithdraw: return "withdraw";
  }
  return "unknown";
}

std::string_view PhaseName(const TaskState& state) {
  if (const auto* c = std::get_if<CircleState>(&state.in_step)) return PhaseName(c->phase);
  if (const auto* g = std::get_if<GraspState>(&state.in_step)) return PhaseName(g->phase);
  if (const auto* p = std::get_if<PlaceState>(&state.in_step)) return PhaseName(p->phase);
  return "";
}

std::optional<core::Pose2d> BaseGoal(const TaskState& state) {
  if (const auto* a = std::get_if<ApproachState>(&state.in_step)) return a->goal;
  if (const auto* c = std::get_if<CircleState>(&state.in_step)) return c->goal;
  return std::nullopt;
}

const NavigationState* StepNavigation(const TaskState& state) {
  if (const auto* a = std::get_if<ApproachState>(&state.in_step)) return &a->navigation;
  if (const auto* c = std::get_if<CircleState>(&state.in_step)) return &c->navigation;
  return nullptr;
}


namespace {

using core::ArmVector;
using core::Pose2d;
using core::RobotCommand;


RobotCommand BaseCommand(const core::BaseTwist& twist) {
  RobotCommand c;
  c.has_base = true;
  c.base = twist;
  return c;
}
RobotCommand StopBase() { return BaseCommand({}); }
RobotCommand ArmCommand(const ArmVector& q) {
  RobotCommand c;
  c.arm_mode = core::ArmMode::kPosition;
  c.arm = q;
  return c;
}
RobotCommand GripperCommand(double opening) {
  RobotCommand c;
  c.has_gripper = true;
  c.gripper_opening = opening;
  return c;
}

double Distance(const Pose2d& a, const Pose2d& b) { return std::hypot(a.x - b.x, a.y - b.y); }
bool Navigates(TaskStep step) { return StepInfo(step).navigates; }
std::string Num(TaskStep step) { return std::to_string(StepNumber(step)); }
bool Arrived(const Pose2d& a, const Pose2d& goal, double tol, double yaw_tol) {
  return Distance(a, goal) < tol && std::abs(core::WrapAngle(a.yaw - goal.yaw)) < yaw_tol;
}
// How near the straight way from a to b passes the point c [m].
double PassDistance(const Pose2d& a, const Pose2d& b, const Eigen::Vector2d& c) {
  const Eigen::Vector2d pa(a.x, a.y), pb(b.x, b.y);
  const double t = std::clamp((c - pa).dot(pb - pa) / std::max(1e-9, (pb - pa).squaredNorm()), 0.0, 1.0);
  return (pa + t * (pb - pa) - c).norm();
}
ArmVector CarryPose(const TaskConfig& config) {
  return config.carry_q.isZero() ? FromCandle(config.arm, ArmVector::Zero()) : config.carry_q;
}
std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << v;
  return s.str();
}

class Machine {
 public:
  Machine(const TaskState& state, const TaskConfig& config) : config_(config) { out_.next = state; }

  core::Expected<TaskTransition> operator()(const TaskStarted& e) {
    if (s().started) return Busy("the task has already started");
    s().started = true;
    s().time = e.time;
    s().step_start = s().phase_start = e.time;
    s().pose = e.state.odometry;
    s().q = e.state.q;
    s().step = TaskStep::kStart;
    s().in_step = StartState{};
    s().q_target = config_.camera_clear_q;
    Emit(StopBase());
    Emit(ArmCommand(config_.camera_clear_q));
    Emit(GripperCommand(config_.gripper_max));
    Say("task started: arm out of the camera's view, gripper open");
    return Done();
  }

  core::Expected<TaskTransition> operator()(const CycleMeasured& e) {
    if (!s().started) return Busy("the task has not started");
    const Pose2d& pose = e.state.odometry;
    s().base_travel += Distance(s().pose, pose);
    s().pose = pose;
    s().q = e.state.q;
    s().time = e.time;
    // Waiting for an answer: only time and pose move on. A look of the search or the approach
    // lets the base go on (the answer comes a few cycles later); any other step waits for it.
    const bool navigation = Navigates(s().step);
    if (s().awaiting || (s().look_pending && !navigation)) return Done();
    const double in_phase = e.time - s().phase_start;
    if (!navigation && in_phase > config_.motion_timeout) {
      const std::string_view phase = PhaseName(s());
      return Fail(ErrorCode::kUnreachable,
                  "the " + std::string(TaskStepName(s().step)) +
                      (phase.empty() ? "" : " (" + std::string(phase) + ")") + " motion did not complete in " +
                      Fmt(config_.motion_timeout) + " s (base at (" + Fmt(pose.x) + ", " +
                      Fmt(pose.y) + ", " + Fmt(pose.yaw) + "))");
    }
    return (this->*kSteps[static_cast<std::size_t>(s().step)].cycle)(e);
  }

  core::Expected<TaskTransition> operator()(const TargetSighted& e) {
    if (!s().awaiting && !s().look_pending) return Busy("no camera look was requested");
    const bool look = s().look_pending;
    s().awaiting = s().look_pending = false;
    const TaskStep step = s().step;
    if (look && !Navigates(step)) return Done();  // answered after the step had moved on
    if (e.found) {
      s().target_known = true;
      s().p_WTarget = e.p_WCentroid;
      s().p_WNearest = e.p_WNearest;
    }
    const bool search = step == TaskStep::kFindObject || step == TaskStep::kFindReleaseSurface;
    const bool circle = step == TaskStep::kCircleObject || step == TaskStep::kCircleReleaseSurface;
    if (search && e.found) {
      Emit(StopBase());
      Say(std::string(step == TaskStep::kFindObject ? "object" : "release surface") + " found at (" +
          Fmt(e.p_WCentroid.x()) + ", " + Fmt(e.p_WCentroid.y()) + ", " + Fmt(e.p_WCentroid.z()) +
          ") m, " + std::to_string(e.points) + " points");
      EnterStep(NextStep(step));
    } else if (circle) {
      CircleState& c = std::get<CircleState>(s().in_step);
      if (step == TaskStep::kCircleObject && e.obstacles.cols() > 0) {  // remembered for choosing the next view poses
        NavigationGoal keep;
        keep.target = ExclusionDisc{s().p_WTarget.head<2>(), 0.2};
        UpdatePerceptions(config_.navigator, keep, s().time, e.obstacles, &c.navigation);
      }
      ++c.view;
      Say("view " + std::to_string(c.view) + ": " + std::to_string(e.points) + " points");
      const int views = step == TaskStep::kCircleObject ? config_.object_views : config_.surface_views;
      if (c.view >= views) {
        EnterStep(NextStep(step));
      } else {
        EnterPhase(CirclePhase::kDrive);
      }
    }
    return Done();
  }

  core::Expected<TaskTransition> operator()(const GraspsSynthesised& e) {
    if (!s().awaiting || s().step != TaskStep::kGraspSynthesis) return Busy("no grasp synthesis was requested");
    s().awaiting = false;
    if (!e.ok) {
      // Noise decides a marginal synthesis: view the object again from where the robot is now
      // (other viewpoints), counted against the grasp attempts.
      if (e.reason != ErrorCode::kObjectNotFound &&
          s().attempt + 1 < config_.max_grasp_attempts) {
        ++s().attempt;
        Say(std::string(to_string(e.reason)) + ": " + e.message + "; viewing again (attempt " +
            std::to_string(s().attempt + 1) + ")");
        EnterStep(TaskStep::kApproachObject);
        return Done();
      }
      return Fail(e.reason, e.message);
    }
    s().grasp = e.plan;
    Say(std::to_string(e.plan.admissible) + " admissible grasps, " +
        std::to_string(e.plan.feasible) + " feasible; chosen score " + Fmt(e.plan.score) +
        ", opening " + Fmt(e.plan.opening) + " m");
    EnterStep(TaskStep::kPlanGrasp);
    return Done();
  }

  core::Expected<TaskTransition> operator()(const ObjectTracked& e) {
    if (!s().awaiting || s().step != TaskStep::kPlanGrasp) return Busy("no tracking was requested");
    s().awaiting = false;
    if (e.ok) {
      GraspPlan& g = s().grasp;
      g.X_WE = e.X_motion * g.X_WE;
      g.X_WE_pregrasp = e.X_motion * g.X_WE_pregrasp;
      IkOptions options;
      options.limit_margin = 0.02;
      if (auto c = SolveWholeBodyIk(config_.arm, g.X_WE, g.redundancy, options)) g.base = c->base;
      s().tracking_correction = e.X_motion.translation().norm();
      Say("grasp updated by registration: " + Fmt(s().tracking_correction) + " m");
    } else {
      Say("registration failed: grasp kept as synthesised");
    }
    // The base pose of synthesis reaches the grasp; if the arm alone cannot also reach the
    // pre-grasp from there, pick a base pose (ρ2 / ρ4 scan) from which it reaches both.
    GraspPlan& g = s().grasp;
    if (!SolveArmSetpoint(config_.arm, g.base, g.X_WE_pregrasp)) {
      if (auto c = SolveSupportConfiguration(config_.arm, g.X_WE, s().pose, Eigen::Matrix2Xd(2, 0),
                                             0.0, 0.05, {g.X_WE_pregrasp})) {
        g.base = c->base;
        Say("grasp base pose moved so that the arm reaches the pre-grasp");
      }
    }
    EnterStep(TaskStep::kGrasp);
    return Done();
  }

  core::Expected<TaskTransition> operator()(const PlacingSolved& e) {
    if (!s().awaiting || s().step != TaskStep::kPlacing) return Busy("no placing was requested");
    s().awaiting = false;
    if (!e.ok) return Fail(e.reason, e.message);
    s().place.X_WE = e.X_WE;
    s().place.X_WO = e.X_WO;
    Say("placing pose at (" + Fmt(e.X_WO.translation().x()) + ", " +
        Fmt(e.X_WO.translation().y()) + ", " + Fmt(e.X_WO.translation().z()) + ") m");
    EnterStep(TaskStep::kPlanPlace);
    return Done();
  }

  core::Expected<TaskTransition> operator()(const PlacementVerified& e) {
    if (!s().awaiting || s().step != TaskStep::kPlace) return Busy("no placement check was requested");
    s().awaiting = false;
    if (e.seen && !e.on_surface) {
      return Fail(ErrorCode::kGraspFailed, "released, but the object is not on the release "
                                               "surface: " + e.message);
    }
    Close();
    s().step_start = s().time;  // closed: no double counting
    s().outcome = TaskOutcome::kSucceeded;
    s().message = e.seen ? "object placed" : "object placed (not confirmed by the camera)";
    Say(e.seen ? "object placed, seen on the surface (" + e.message + "); arm folded"
               : "object placed; not in the camera's view to confirm; arm folded");
    return Done();
  }

  core::Expected<TaskTransition> operator()(const PlaceMotionPlanned& e) {
    if (!s().awaiting || s().step != TaskStep::kPlanPlace) return Busy("no place planning was requested");
    s().awaiting = false;
    if (!e.ok) return RetryPlace(e.message, false);
    const Eigen::Isometry3d X_WO = s().place.X_WO;
    s().place = e.plan;
    s().place.X_WO = X_WO;
    Say("place base pose (" + Fmt(e.plan.base.x) + ", " + Fmt(e.plan.base.y) + ", " +
        Fmt(e.plan.base.yaw) + ")");
    EnterStep(TaskStep::kPlace);
    return Done();
  }

  core::Expected<TaskTransition> operator()(const CancelRequested&) {
    s().outcome = TaskOutcome::kCancelled;
    s().failure = ErrorCode::kCancelled;
    s().message = "cancelled in step " + Num(s().step);
    Close();
    Emit(StopBase());
    Emit(ArmCommand(s().q));  // hold where it is
    Say(s().message);
    return Done();
  }

  core::Expected<TaskTransition> operator()(const EStopLatched&) {
    s().outcome = TaskOutcome::kFailed;
    s().failure = ErrorCode::kEStop;
    s().message = "emergency stop in step " + Num(s().step);
    Close();
    Say(s().message);
    return Done();  // no commands: the e-stop holds the robot
  }

 private:
  // What each step does on a cycle and the state it starts with, in the chart's order
  // (TaskSteps(); row i is step i).
  using Handler = core::Expected<TaskTransition> (Machine::*)(const CycleMeasured&);
  struct StepRow {
    Handler cycle;
    StepState initial;
  };
  static const std::array<StepRow, kNumTaskSteps> kSteps;
  template <class T>
  T& In() { return std::get<T>(s().in_step); }
  core::Expected<TaskTransition> FindObject(const CycleMeasured& e) {
    return Search(e, PerceptionRequest::kLookForObject, ErrorCode::kObjectNotFound);
  }
  core::Expected<TaskTransition> FindSurface(const CycleMeasured& e) {
    return Search(e, PerceptionRequest::kLookForSurface, ErrorCode::kReleaseSurfaceNotFound);
  }
  core::Expected<TaskTransition> ApproachObject(const CycleMeasured& e) { return Approach(e, false); }
  core::Expected<TaskTransition> ApproachSurface(const CycleMeasured& e) { return Approach(e, true); }
  core::Expected<TaskTransition> CircleObject(const CycleMeasured& e) {
    return Circle(e, PerceptionRequest::kAddObjectView);
  }
  core::Expected<TaskTransition> CircleSurface(const CycleMeasured& e) {
    return Circle(e, PerceptionRequest::kAddSurfaceView);
  }
  core::Expected<TaskTransition> SynthesiseGrasps(const CycleMeasured&) {
    return Ask(PerceptionRequest::kSynthesiseGrasps);
  }
  core::Expected<TaskTransition> TrackObject(const CycleMeasured&) {
    return Ask(PerceptionRequest::kTrackObject);
  }
  core::Expected<TaskTransition> SolvePlacing(const CycleMeasured&) {
    return Ask(PerceptionRequest::kSolvePlacing);
  }
  core::Expected<TaskTransition> PlanPlace(const CycleMeasured&) {
    return Ask(PerceptionRequest::kPlanPlace);
  }

  TaskState& s() { return out_.next; }
  core::Expected<TaskTransition> Done() { return std::move(out_); }
  core::Expected<TaskTransition> Busy(const std::string& why) {
    return core::MakeError(core::ErrorCode::kBusy, why);
  }
  void Emit(const RobotCommand& c) { out_.commands.push_back(c); }
  void Say(const std::string& m) { out_.messages.push_back(m); }

  void Close() { s().step_seconds[static_cast<std::size_t>(s().step)] += s().time - s().step_start; }

  core::Expected<TaskTransition> Fail(ErrorCode reason, const std::string& message) {
    s().outcome = TaskOutcome::kFailed;
    s().failure = reason;
    s().message = message;
    Close();
    Emit(StopBase());
    Emit(ArmCommand(s().q));
    Say(std::string(to_string(reason)) + ": " + message);
    return Done();
  }

  void EnterStep(TaskStep step) {
    Close();
    s().step = step;
    s().step_start = s().phase_start = s().time;
    s().awaiting = false;
    s().in_step = kSteps[static_cast<std::size_t>(step)].initial;
    if (auto* search = std::get_if<SearchState>(&s().in_step)) search->last_yaw = s().pose.yaw;
    if (auto* c = std::get_if<CircleState>(&s().in_step)) {
      const Eigen::Vector2d d(s().pose.x - s().p_WTarget.x(), s().pose.y - s().p_WTarget.y());
      c->radius = d.norm();
      c->heading = std::atan2(d.y(), d.x());
    }
    Say("step " + Num(step) + " " + std::string(TaskStepName(step)));
  }
  void EnterPhase(CirclePhase phase) { In<CircleState>().phase = phase; s().phase_start = s().time; }
  void EnterPhase(GraspPhase phase) { In<GraspState>().phase = phase; s().phase_start = s().time; }
  void EnterPhase(PlacePhase phase) { In<PlaceState>().phase = phase; s().phase_start = s().time; }
  // The segment and the stand progress of step 6 or 12.
  Segment& Seg() {
    if (auto* g = std::get_if<GraspState>(&s().in_step)) return g->segment;
    return In<PlaceState>().segment;
  }
  const Segment& Seg() const {
    if (const auto* g = std::get_if<GraspState>(&out_.next.in_step)) return g->segment;
    return std::get<PlaceState>(out_.next.in_step).segment;
  }
  StandProgress& Progress() {
    if (auto* g = std::get_if<GraspState>(&s().in_step)) return g->progress;
    return In<PlaceState>().progress;
  }
  bool ArmAt(const ArmVector& q) const {
    return (out_.next.q - q).cwiseAbs().maxCoeff() < config_.arm_tolerance;
  }
  void MoveArm(const ArmVector& q) {
    s().q_target = q;
    Emit(ArmCommand(q));
  }
  // The base's P-controlled straight move to `goal` (CalcBaseApproachTwist).
  void DriveBase(const Pose2d& pose, const Pose2d& goal) {
    Emit(BaseCommand(CalcBaseApproachTwist(pose, goal, config_.base_gain, config_.base_speed,
                                           config_.base_yaw_rate)));
  }
  // Is the base, driven to a stand, stuck (against something the plan did not see, or unable
  // to turn beside it)? It has not moved (5 mm, 0.02 rad) for base_stuck_time.
  bool BaseStuck(const Pose2d& pose) {
    StandProgress& p = Progress();
    if (s().phase_start > p.time || Distance(pose, p.pose) > 0.005 ||
        std::abs(core::WrapAngle(pose.yaw - p.pose.yaw)) > 0.02) {
      p.pose = pose;
      p.time = s().time;
      return false;
    }
    return s().time - p.time > config_.base_stuck_time;
  }
  // Where to drive on the way to the grasp stand: straight there when that way passes the
  // object at stand_pass_clearance or more (90 % of the stand's own distance, if less); else
  // round the object on a circle through where the base is (ArcCarrot, the shorter way, clear
  // of the grasp's obstacle points): a view pose on the far side would drive the chassis or the
  // folded arm through the object and push it away.
  Pose2d WayToGraspStand(const Pose2d& pose, const Pose2d& stand) {
    const Eigen::Vector2d c = s().p_WTarget.head<2>();
    const Eigen::Vector2d a(pose.x, pose.y), b(stand.x, stand.y);
    if (PassDistance(pose, stand, c) >= std::min(config_.stand_pass_clearance, 0.9 * (b - c).norm())) {
      return stand;
    }
    const double here = std::atan2(a.y() - c.y(), a.x() - c.x());
    const double there = std::atan2(b.y() - c.y(), b.x() - c.x());
    const double radius = std::max((a - c).norm(), config_.stand_pass_clearance + 0.1);
    return ArcCarrot(pose, stand, s().grasp.keepout, radius, core::WrapAngle(there - here))
        .value_or(stand);
  }
  // Seconds a straight segment takes at cartesian_speed.
  double LineDuration() const {
    const double d = (Seg().to.translation() - Seg().from.translation()).norm();
    return std::max(0.5, d / config_.cartesian_speed);
  }
  // A straight TCP segment; when the arm alone cannot follow it from where the base stands,
  // the base shifts along with it (SolveSegmentBase), clear of the plan's keepout points.
  template <class Phase>
  void StartLine(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to, Phase phase) {
    Seg().replans = 0;
    PlanLine(from, to);
    EnterPhase(phase);
  }
  // X raised by `height`, or by 60 % / 35 % of it when the whole robot (base shifting along,
  // clear of keepout) cannot follow the full rise from where the base stands.
  Eigen::Isometry3d Rise(const Eigen::Isometry3d& X, double height,
                         const Eigen::Matrix2Xd& keepout) {
    Eigen::Isometry3d up = X;
    up.translation().z() += height;
    for (const double f : {1.0, 0.6, 0.35}) {
      const Eigen::Isometry3d X_up = CalcLinePose(X, up, f);
      if (SolveSegmentBase(config_.arm, s().pose, X, X_up, keepout, config_.segment_limit_margin)) {
        if (f < 1.0) Say("rising " + Fmt(f * height) + " m: the whole robot reaches no higher");
        return X_up;
      }
    }
    return up;
  }
  // SolveSegmentBase with segment_plan_margin, half of it, then the execution margin: the
  // base stops a few mm off and odometry moves on while the segment runs.
  core::Expected<Pose2d> SolveRobustSegmentBase(const Pose2d& pose, const Eigen::Isometry3d& from,
                                                const Eigen::Isometry3d& to,
                                                const Eigen::Matrix2Xd& keepout) const {
    core::Expected<Pose2d> base = core::MakeError(core::ErrorCode::kUnreachable, "not planned");
    for (const double margin : {config_.segment_plan_margin, 0.5 * config_.segment_plan_margin,
                                config_.segment_limit_margin}) {
      base = SolveSegmentBase(config_.arm, pose, from, to, keepout, margin);
      if (base) break;
    }
    return base;
  }
  // Plans with segment_plan_margin (the base stops a few mm off and odometry moves on while
  // the segment runs), falling back to the execution margin.
  bool PlanLine(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to) {
    Segment& seg = Seg();
    seg.from = from;
    seg.to = to;
    seg.base_from = s().pose;
    seg.base_to = s().pose;
    seg.paused = 0;
    seg.last = s().time;
    const Eigen::Matrix2Xd& keepout = StepInfo(s().step).carrying ? s().place.keepout : s().grasp.keepout;
    auto base = SolveRobustSegmentBase(s().pose, from, to, keepout);
    if (!base) return false;
    seg.base_to = *base;
    const double shift = Distance(s().pose, *base);
    if (shift > 1e-9) Say("whole-robot segment: the base moves " + Fmt(shift) + " m along");
    return true;
  }

  core::Expected<TaskTransition> Ask(PerceptionRequest request) {
    Emit(StopBase());
    s().awaiting = true;
    out_.request = request;
    return Done();
  }

  core::Expected<TaskTransition> Start(const CycleMeasured& e) {
    Emit(StopBase());
    if (ArmAt(config_.camera_clear_q) && e.time - s().phase_start > 0.3) EnterStep(TaskStep::kFindObject);
    return Done();
  }

  core::Expected<TaskTransition> Search(const CycleMeasured& e, PerceptionRequest look,
                                        ErrorCode reason) {
    SearchState& search = In<SearchState>();
    search.searched += std::abs(core::WrapAngle(e.state.odometry.yaw - search.last_yaw));
    search.last_yaw = e.state.odometry.yaw;
    if (search.searched > config_.search_angle) {
      return Fail(reason, "not seen in a full turn (" + Fmt(search.searched) + " rad)");
    }
    core::BaseTwist turn;
    turn.wz = config_.search_yaw_rate;
    // Look while standing first, then turn between looks.
    Emit(BaseCommand(e.time - s().step_start < 0.2 ? core::BaseTwist{} : turn));
    if (!s().look_pending && e.time - s().last_look >= config_.look_period) {
      s().last_look = e.time;
      s().look_pending = true;
      out_.request = look;
    }
    return Done();
  }

  core::Expected<TaskTransition> Approach(const CycleMeasured& e, bool surface) {
    if (e.time - s().step_start > config_.navigation_timeout) {
      return Fail(ErrorCode::kNoPathFound, "approach did not arrive within " +
                                              Fmt(config_.navigation_timeout) + " s");
    }
    const Pose2d& pose = e.state.odometry;
    ApproachState& a = In<ApproachState>();
    const Eigen::Vector2d p_target = surface ? s().p_WNearest.head<2>() : s().p_WTarget.head<2>();
    Eigen::Vector2d d = p_target - Eigen::Vector2d(pose.x, pose.y);
    if (d.norm() < 1e-6) d = Eigen::Vector2d(std::cos(pose.yaw), std::sin(pose.yaw));
    Eigen::Vector2d dir = d.normalized();
    if (a.turns > 0) {
      // The goal on the robot's side was blocked: the bearing (target → goal) moves round the
      // target from there, +0.4, −0.4, +0.8, −0.8 rad, …
      const int k = (a.turns + 1) / 2;
      const double bearing = a.side + (a.turns % 2 ? 1.0 : -1.0) * 0.4 * k;
      dir = -Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    }
    const double standoff = surface ? config_.surface_standoff : config_.object_standoff;
    const Eigen::Vector2d p_goal = p_target - standoff * dir;
    const Eigen::Vector2d look = s().p_WTarget.head<2>() - p_goal;
    NavigationGoal goal;
    goal.X_WGoal = {p_goal.x(), p_goal.y(), std::atan2(look.y(), look.x())};
    if (!surface) goal.target = ExclusionDisc{p_target, 0.15};
    a.goal = goal.X_WGoal;
    UpdatePerceptions(config_.navigator, goal, e.time, e.rays, &a.navigation);
    auto step = SolveNavigationStep(config_.navigator, goal, pose, e.time, &a.navigation);
    if (!step) {
      // A goal on (or too near) a perceived obstacle moves round the target, ±0.4 rad at a
      // time from the robot's side, up to the far side.
      if (step.error().Is(core::Condition::kGoalBlocked) && a.turns < config_.approach_turns) {
        if (a.turns == 0) a.side = std::atan2(-d.y(), -d.x());
        ++a.turns;
        const int k = (a.turns + 1) / 2;
        Emit(StopBase());
        Say("approach goal blocked by an obstacle: trying " + Fmt(0.4 * k) + " rad round the " +
            (surface ? "surface" : "object"));
        return Done();
      }
      if (step.error().code == core::ErrorCode::kNoPathFound) {
        return Fail(ErrorCode::kNoPathFound, step.error().message);
      }
      return Fail(ErrorCode::kNoPathFound, "navigation: " + step.error().message);
    }
    if (step->mode == NavigationMode::kArrived || Arrived(pose, goal.X_WGoal, 0.05, 0.05)) {
      Emit(StopBase());
      Say("arrived " + Fmt(d.norm()) + " m from the " + (surface ? "surface" : "object"));
      EnterStep(NextStep(s().step));
      return Done();
    }
    Emit(BaseCommand(step->twist));
    if (!s().look_pending && e.time - s().last_look >= config_.look_period) {  // track it
      s().last_look = e.time;
      s().look_pending = true;
      out_.request = surface ? PerceptionRequest::kLookForSurface : PerceptionRequest::kLookForObject;
    }
    return Done();
  }

  // Would the chassis at `pose` meet the obstacle points `seen` (view_block_points of them
  // within view_clearance; fewer are stray pixels)?
  bool Blocked(const Pose2d& pose, const Eigen::Matrix2Xd& seen) const {
    return CountFootprintPoints(pose, seen, config_.view_clearance) >= config_.view_block_points;
  }

  // Where to drive now on the way round the circle of `radius` about the target to `goal`:
  // circle_step ahead on it in the direction of `dir`'s sign (facing the centre), or `goal` itself once
  // within that. A carrot Blocked by `seen` moves in or out (circle_step_out: in by one and
  // two, then out by one and two); when every one is, `goal` itself if the straight way there
  // passes the object at circle_min_pass or more; else nullopt.
  std::optional<Pose2d> ArcCarrot(const Pose2d& pose, const Pose2d& goal, const Eigen::Matrix2Xd& seen,
                                  double radius, double direction) const {
    const Eigen::Vector2d c = out_.next.p_WTarget.head<2>();
    const double here = std::atan2(pose.y - c.y(), pose.x - c.x());
    const double there = std::atan2(goal.y - c.y(), goal.x - c.x());
    const double dir = direction >= 0 ? 1.0 : -1.0;
    double ahead = std::fmod(dir * (there - here) + 4 * core::kPi, 2 * core::kPi);
    if (ahead > 2 * core::kPi - 0.3) ahead -= 2 * core::kPi;  // a little past it
    if (ahead <= config_.circle_step) return goal;
    const double angle = here + dir * config_.circle_step;
    for (const double k : {0.0, -1.0, -2.0, 1.0, 2.0}) {
      const double r = radius + k * config_.circle_step_out;
      const Pose2d carrot{c.x() + r * std::cos(angle), c.y() + r * std::sin(angle),
                          core::WrapAngle(angle + core::kPi)};
      if (!Blocked(carrot, seen)) return carrot;
    }
    if (PassDistance(pose, goal, c) >= config_.circle_min_pass) return goal;
    return std::nullopt;
  }

  Pose2d ViewPose(const CircleState& circle, int k, int views, double arc) const {
    const double offset = views <= 1 ? 0.0 : circle.direction * arc * k / (views - 1);
    const double angle = circle.heading + offset;
    const Eigen::Vector3d& c = out_.next.p_WTarget;
    return {c.x() + circle.radius * std::cos(angle), c.y() + circle.radius * std::sin(angle),
            core::WrapAngle(angle + core::kPi)};
  }

  core::Expected<TaskTransition> Circle(const CycleMeasured& e, PerceptionRequest add) {
    const bool object = add == PerceptionRequest::kAddObjectView;
    const int views = object ? config_.object_views : config_.surface_views;
    const double arc = object ? config_.object_view_arc : config_.surface_view_arc;
    CircleState& c = In<CircleState>();
    if (object) {
      NavigationGoal keep;
      keep.target = ExclusionDisc{s().p_WTarget.head<2>(), 0.2};
      UpdatePerceptions(config_.navigator, keep, e.time, e.rays, &c.navigation);
    }
    const bool driving = c.phase == CirclePhase::kDrive;
    // Obstacles seen so far (camera views, proximity rays on the way), for the object's circle.
    const Eigen::Matrix2Xd seen =
        object && driving ? CalcRecentPoints(c.navigation.memory, e.time, config_.navigator.memory.map_ttl)
                          : Eigen::Matrix2Xd(2, 0);
    if (object && driving) {
      // A view pose where the chassis would meet them is not driven to: the views go the other
      // way round, or it is skipped.
      while (c.view > 0 && c.view < views && Blocked(ViewPose(c, c.view, views, arc), seen)) {
        if (c.view == 1 && c.direction > 0) {
          c.direction = -1;
          Say("view pose 2 is blocked by an obstacle: circling the other way");
          continue;
        }
        Say("view pose " + std::to_string(c.view + 1) + " is blocked by an obstacle: skipped");
        ++c.view;
      }
      if (c.view >= views) {
        Emit(StopBase());
        EnterStep(NextStep(s().step));
        return Done();
      }
    }
    const Pose2d goal = ViewPose(c, c.view, views, arc);
    const Pose2d& pose = e.state.odometry;
    c.goal = goal;
    if (driving) {
      if (object && c.view >= 1 && e.time - s().phase_start > config_.view_timeout) {
        Emit(StopBase());
        ++c.view;
        Say("view pose " + std::to_string(c.view) + " not reached in " +
            Fmt(config_.view_timeout) + " s: skipped");
        if (c.view >= views) EnterStep(NextStep(s().step));
        else EnterPhase(CirclePhase::kDrive);
        return Done();
      }
      if (Arrived(pose, goal, 0.02, 0.03)) {
        Emit(StopBase());
        EnterPhase(CirclePhase::kLook);
        return Done();
      }
      // Round the circle, not across it: a skipped view pose puts the next one opposite, and
      // the straight way there runs over the object.
      const std::optional<Pose2d> carrot = ArcCarrot(pose, goal, seen, c.radius, c.direction);
      if (!carrot && object && c.view == 1 && c.direction > 0) {
        c.direction = -1;  // from the first view pose: the other way round is open
        Say("no way round to view pose 2 clear of the obstacles seen: circling the other way");
        return Done();
      }
      if (!carrot) {
        Emit(StopBase());
        Say("no way round to view pose " + std::to_string(c.view + 1) +
            " clear of the obstacles seen: circling ends");
        EnterStep(NextStep(s().step));
        return Done();
      }
      DriveBase(pose, *carrot);
      return Done();
    }
    Emit(StopBase());
    if (e.time - s().phase_start > 0.4) {
      s().awaiting = true;
      out_.request = add;
    }
    return Done();
  }

  // Arm set-point for the start *X_pre of a straight segment to X_goal, solved from where the
  // base stopped (a few mm off the planned stand): *X_pre with the plan's margin, then with the
  // segment margin, else 60 % / 35 % of the way from X_goal to it (*X_pre becomes that pose).
  // The error is the one of *X_pre itself.
  core::Expected<ArmVector> SolveApproachSetpoint(const Pose2d& pose, const Eigen::Isometry3d& X_goal,
                                                  Eigen::Isometry3d* X_pre) {
    auto q = SolveArmSetpoint(config_.arm, pose, *X_pre);
    if (!q) q = SolveArmSetpoint(config_.arm, pose, *X_pre, config_.segment_limit_margin);
    for (double f : {0.6, 0.35}) {
      if (q) break;
      const Eigen::Isometry3d X_shorter = CalcLinePose(X_goal, *X_pre, f);
      if (auto shorter = SolveArmSetpoint(config_.arm, pose, X_shorter)) {
        q = shorter;
        *X_pre = X_shorter;
      }
    }
    return q;
  }

  // Drives along the current Cartesian segment with the base at `pose`. An error: the arm
  // cannot follow it from where the base is (the caller decides what that fails).
  core::Expected<TaskTransition> Line(const CycleMeasured& e, bool* done) {
    *done = false;
    Segment& seg = Seg();
    const double dt = std::max(0.0, e.time - seg.last);
    seg.last = e.time;
    const double sline = (e.time - s().phase_start - seg.paused) / LineDuration();
    const Eigen::Isometry3d X_WE = CalcLinePose(seg.from, seg.to, sline);
    const Pose2d& pose = e.state.odometry;
    const Pose2d b0 = seg.base_from;
    const Pose2d b1 = seg.base_to;
    const bool whole = Distance(b0, b1) > 1e-9;
    if (whole) {
      const double f = std::clamp(sline, 0.0, 1.0);
      const Pose2d goal{b0.x + f * (b1.x - b0.x), b0.y + f * (b1.y - b0.y),
                        core::WrapAngle(b0.yaw + f * core::WrapAngle(b1.yaw - b0.yaw))};
      DriveBase(pose, goal);
    } else {
      Emit(StopBase());
    }
    // The arm is solved from where the base is, so the TCP stays on the segment.
    auto q = SolveArmSetpoint(config_.arm, pose, X_WE, config_.segment_limit_margin);
    if (!q) {
      if (whole && seg.paused + dt <= config_.line_hold_timeout) {
        seg.paused += dt;  // the base lags its share of the segment: wait for it
        return Done();
      }
      // Stuck where the plan said the arm would reach: re-plan the rest from here, once.
      const Eigen::Isometry3d X_here = CalcLinePose(seg.from, seg.to, sline - dt / LineDuration());
      if (seg.replans < 1 && sline < 1.0) {
        ++seg.replans;
        const Eigen::Isometry3d to = seg.to;
        if (PlanLine(X_here, to)) {
          s().phase_start = e.time;  // the new segment starts now
          Say("segment re-planned from where the arm stopped");
          return Done();
        }
      }
      return core::MakeError(core::ErrorCode::kUnreachable, "arm IK on the segment: " + q.error().message);
    }
    if (sline < 1.0 || !ArmAt(*q) ||
        (whole && !Arrived(pose, b1, config_.base_tolerance, config_.base_yaw_tolerance))) {
      MoveArm(*q);
      return Done();
    }
    *done = true;
    return Done();
  }

  // Runs the segment of a gripper that holds nothing (after an empty grasp, after the release),
  // then folds the arm out of the camera's view and enters `fold_phase`. A segment the arm
  // cannot finish is said ("<what> stopped (…): folding from here") and folds from where it
  // stopped.
  template <class Phase>
  core::Expected<TaskTransition> LineThenFold(const CycleMeasured& e, const std::string& what,
                                              Phase fold_phase) {
    bool done = false;
    auto r = Line(e, &done);
    if (!r) {
      Say(what + " stopped (" + r.error().message + "): folding from here");
    } else if (!done) {
      return r;
    } else {
      out_ = std::move(*r);
    }
    MoveArm(config_.camera_clear_q);
    EnterPhase(fold_phase);
    return Done();
  }

  // A place the arm cannot make from this side of the surface (step 11's plan, or step 12 before
  // the release): with the object still held, approach the surface again, the approach goal
  // turned round it (+0.8 rad, then −0.8), and view, solve and plan from there — up to
  // max_place_attempts in all. `arm_down`: the arm is on its way down to the release; it backs
  // up to the pre-place set-point first.
  core::Expected<TaskTransition> RetryPlace(const std::string& why, bool arm_down) {
    ++s().place_attempt;
    if (s().place_attempt >= config_.max_place_attempts) {
      return Fail(ErrorCode::kUnreachable,
                  why + " (" + std::to_string(s().place_attempt) + " place attempts)");
    }
    Say(why + ": approaching the surface from another side (place attempt " +
        std::to_string(s().place_attempt + 1) + ")");
    Emit(StopBase());
    if (arm_down) {
      MoveArm(In<PlaceState>().q_preplace);
      EnterPhase(PlacePhase::kWithdraw);
      return Done();
    }
    if (s().step == TaskStep::kPlace && s().q_target != CarryPose(config_)) {
      MoveArm(CarryPose(config_));
      EnterPhase(PlacePhase::kWithdraw);
      return Done();
    }
    ApproachAgain();
    return Done();
  }
  void ApproachAgain() {
    if (s().place_attempt == 1) {  // the turns are counted from the first side
      const Eigen::Vector2d d(s().pose.x - s().p_WNearest.x(), s().pose.y - s().p_WNearest.y());
      s().place_side = std::atan2(d.y(), d.x());
    }
    EnterStep(TaskStep::kApproachReleaseSurface);
    ApproachState& a = In<ApproachState>();
    a.side = s().place_side;
    a.turns = s().place_attempt % 2 ? 3 : 4;  // +0.8 rad, −0.8 rad (Approach)
  }

  core::Expected<TaskTransition> Retry(const std::string& why) {
    ++s().attempt;
    Emit(GripperCommand(config_.gripper_max));
    if (s().attempt >= config_.max_grasp_attempts) {
      return Fail(ErrorCode::kGraspFailed,
                  why + " (" + std::to_string(s().attempt) + " attempts)");
    }
    Say(why + ": retrying (attempt " + std::to_string(s().attempt + 1) + ")");
    Eigen::Isometry3d X_WE = CalcTcpPose(config_.arm, s().pose, s().q);
    Eigen::Isometry3d up = X_WE;
    up.translation().z() += config_.lift_height;
    StartLine(X_WE, up, GraspPhase::kBackOff);
    return Done();
  }

  core::Expected<TaskTransition> Grasp(const CycleMeasured& e) {
    const Pose2d& pose = e.state.odometry;
    const GraspPlan& g = s().grasp;
    const double in_phase = e.time - s().phase_start;
    bool done = false;
    using P = GraspPhase;
    switch (In<GraspState>().phase) {
      case P::kToStand: {
        const bool arrived = Arrived(pose, g.base, config_.base_tolerance, config_.base_yaw_tolerance);
        const bool stuck = !arrived && BaseStuck(pose);
        if (!arrived && !stuck) {
          DriveBase(pose, WayToGraspStand(pose, g.base));
          return Done();
        }
        Emit(StopBase());
        if (stuck) {
          // Blocked short of the stand: grasp from here if the arm reaches the grasp.
          const std::string off = Fmt(Distance(pose, g.base)) + " m, " +
                                  Fmt(std::abs(core::WrapAngle(pose.yaw - g.base.yaw))) + " rad";
          if (!SolveArmSetpoint(config_.arm, pose, g.X_WE, config_.segment_limit_margin)) {
            return Fail(ErrorCode::kUnreachable,
                        "the base is blocked " + off + " off the grasp stand, out of the arm's reach");
          }
          Say("the base is blocked " + off + " off the grasp stand: grasping from there");
        }
        // The pre-grasp of synthesis was checked with the whole robot; with the base standing
        // at the grasp it may be out of the arm's reach: come in along a shorter segment then.
        auto q = SolveApproachSetpoint(pose, g.X_WE, &s().grasp.X_WE_pregrasp);
        if (!q) return Fail(ErrorCode::kUnreachable, "pre-grasp: " + q.error().message);
        MoveArm(*q);
        Emit(GripperCommand(std::clamp(g.opening + 0.012, config_.gripper_min, config_.gripper_max)));
        EnterPhase(P::kToPregrasp);
        return Done();
      }
      case P::kToPregrasp:
        Emit(StopBase());
        if (ArmAt(s().q_target) && in_phase > 0.5) StartLine(g.X_WE_pregrasp, g.X_WE, P::kCloseIn);
        return Done();
      case P::kCloseIn: {
        auto r = Line(e, &done);
        if (!r) return Fail(ErrorCode::kUnreachable, r.error().message);
        if (!done) return r;
        out_ = std::move(*r);
        Emit(GripperCommand(config_.gripper_min));
        EnterPhase(P::kClosing);
        return Done();
      }
      case P::kClosing: {
        Emit(StopBase());
        if (in_phase < config_.gripper_settle) return Done();
        const bool held = e.state.gripper_holding &&
                          e.state.gripper_opening > config_.gripper_min + config_.empty_margin;
        if (!held) {
          return Retry("the gripper closed on nothing (opening " + Fmt(e.state.gripper_opening) +
                       " m)");
        }
        Say("grasp verified: holding at opening " + Fmt(e.state.gripper_opening) + " m");
        StartLine(g.X_WE, Rise(g.X_WE, config_.lift_height, s().grasp.keepout), P::kLift);
        return Done();
      }
      case P::kLift: {
        auto r = Line(e, &done);
        if (!r) return Fail(ErrorCode::kUnreachable, r.error().message);
        if (!done) return r;
        out_ = std::move(*r);
        if (!e.state.gripper_holding) return Retry("the object slipped out while lifting");
        MoveArm(CarryPose(config_));
        EnterPhase(P::kToCarry);
        return Done();
      }
      case P::kToCarry:
        Emit(StopBase());
        if (ArmAt(s().q_target) && in_phase > 0.3) {
          if (!e.state.gripper_holding) return Retry("the object was lost on the way to carrying");
          EnterStep(TaskStep::kFindReleaseSurface);
        }
        return Done();
      case P::kBackOff:
        // Nothing is held: a back-off the arm cannot finish (a joint limit a few mrad off) does
        // not end the retries; the open gripper folds from here, as after a release.
        return LineThenFold(e, "back-off", P::kRefold);
      case P::kRefold:
        Emit(StopBase());
        if (ArmAt(s().q_target)) EnterStep(TaskStep::kApproachObject);  // re-approach, re-view, re-synthesise
        return Done();
    }
    return Busy("invalid grasp phase");
  }

  core::Expected<TaskTransition> Place(const CycleMeasured& e) {
    const Pose2d& pose = e.state.odometry;
    const PlacePlan& p = s().place;
    const double in_phase = e.time - s().phase_start;
    bool done = false;
    using P = PlacePhase;
    PlaceState& ps = In<PlaceState>();
    switch (ps.phase) {
      case P::kToStand: {
        // Blocked short of the stand (BaseStuck): the pre-place is solved from there, as when
        // the base stops a little off.
        if (!Arrived(pose, p.base, config_.base_tolerance, config_.base_yaw_tolerance) &&
            !BaseStuck(pose)) {
          DriveBase(pose, p.base);
          return Done();
        }
        Emit(StopBase());
        // As for the pre-grasp: from where the base stopped the pre-place may be just out of
        // the arm's reach or limits; come down along a shorter segment then — or, when the arm
        // alone misses even that, from a stand shifted so that the whole robot comes down.
        Eigen::Isometry3d X_pre = s().place.X_WE_preplace;
        auto q = SolveApproachSetpoint(pose, p.X_WE, &X_pre);
        if (!q) {
          // From the planned stand, as the plan checked it (X_WE may be just out of reach from
          // where the base stopped, a few mm off), the full way up or 60 % / 35 % of it.
          core::Expected<Pose2d> stand = core::MakeError(core::ErrorCode::kUnreachable, "none");
          for (const double f : {1.0, 0.6, 0.35}) {
            const Eigen::Isometry3d X_f = CalcLinePose(p.X_WE, p.X_WE_preplace, f);
            stand = SolveRobustSegmentBase(p.base, p.X_WE, X_f, p.keepout);
            if (stand) {
              s().place.X_WE_preplace = X_f;
              break;
            }
          }
          if (!stand) {
            return RetryPlace("pre-place: " + q.error().message + " (base " +
                                  Fmt(Distance(pose, p.base)) + " m, " +
                                  Fmt(std::abs(core::WrapAngle(pose.yaw - p.base.yaw))) +
                                  " rad off the planned stand)",
                              false);
          }
          s().place.preplace_base = *stand;
          Say("pre-place from a stand " + Fmt(Distance(pose, *stand)) +
              " m off: the whole robot comes down");
          ps.stand_replans = 0;
          EnterPhase(P::kToPreplaceStand);
          return Done();
        }
        s().place.X_WE_preplace = X_pre;
        MoveArm(*q);
        ps.q_preplace = *q;
        EnterPhase(P::kToPreplace);
        return Done();
      }
      case P::kToPreplaceStand: {
        if (!Arrived(pose, p.preplace_base, config_.base_tolerance, config_.base_yaw_tolerance)) {
          DriveBase(pose, p.preplace_base);
          return Done();
        }
        Emit(StopBase());
        // As at the place base: from where the base stopped (within its tolerance, 1 cm and
        // 0.02 rad) the pre-place may be just out of the limits; a shorter way down then.
        Eigen::Isometry3d X_pre = p.X_WE_preplace;
        auto q = SolveApproachSetpoint(pose, p.X_WE, &X_pre);
        if (q) {
          s().place.X_WE_preplace = X_pre;
          ps.q_preplace = *q;
        }
        if (!q && ps.stand_replans < 2) {
          // Stopped a little off, where the arm just misses: the nearest stand that reaches it.
          ++ps.stand_replans;
          if (auto b = SolveRobustSegmentBase(pose, p.X_WE_preplace, p.X_WE_preplace, p.keepout)) {
            s().place.preplace_base = *b;
            return Done();
          }
        }
        if (!q) return RetryPlace("pre-place stand: " + q.error().message, false);
        MoveArm(*q);
        EnterPhase(P::kToPreplace);
        return Done();
      }
      case P::kToPreplace:
        Emit(StopBase());
        if (ArmAt(s().q_target) && in_phase > 0.5) StartLine(p.X_WE_preplace, p.X_WE, P::kLower);
        return Done();
      case P::kLower: {
        auto r = Line(e, &done);
        if (!r) return RetryPlace(r.error().message, true);
        if (!done) return r;
        out_ = std::move(*r);
        Emit(GripperCommand(config_.gripper_max));
        EnterPhase(P::kOpening);
        return Done();
      }
      case P::kOpening: {
        Emit(StopBase());
        if (in_phase < config_.gripper_settle) return Done();
        // Straight up (the plan checked the full height or 60 % / 35 % of it), or back out
        // horizontally when the plan came in so.
        StartLine(p.X_WE,
                  p.X_WE_retreat ? *p.X_WE_retreat
                                 : Rise(p.X_WE, config_.retreat_height, s().place.keepout),
                  P::kRetreat);
        return Done();
      }
      case P::kRetreat:
        // The object is let go: a retreat the arm cannot finish (a joint limit a few mrad off)
        // does not fail the task; the arm folds from here, and the camera check after backing
        // off tells whether it stayed put.
        return LineThenFold(e, "retreat", P::kFold);
      case P::kFold:
        Emit(StopBase());
        if (!ArmAt(s().q_target)) return Done();
        if (e.state.gripper_holding) {
          return Fail(ErrorCode::kGraspFailed, "the object is still in the gripper after release");
        }
        // Back away until the placed object is beyond the depth camera's near limit, then look.
        ps.backoff_goal = {pose.x - config_.verify_backoff * std::cos(pose.yaw),
                           pose.y - config_.verify_backoff * std::sin(pose.yaw), pose.yaw};
        EnterPhase(P::kBackAway);
        return Done();
      case P::kWithdraw:  // a place attempt given up with the object held low: back up to the
                       // pre-place set-point, fold to carrying, approach again
        Emit(StopBase());
        if (!ArmAt(s().q_target)) return Done();
        if (s().q_target != CarryPose(config_)) {
          MoveArm(CarryPose(config_));
          return Done();
        }
        ApproachAgain();
        return Done();
      case P::kBackAway:
        if (in_phase < config_.verify_backoff_timeout &&
            !Arrived(pose, ps.backoff_goal, 0.03, 0.05)) {
          DriveBase(pose, ps.backoff_goal);
          return Done();
        }
        return Ask(PerceptionRequest::kVerifyPlacement);  // is it where it was put?
    }
    return Busy("invalid place phase");
  }

  const TaskConfig& config_;
  TaskTransition out_;
};

const std::array<Machine::StepRow, kNumTaskSteps> Machine::kSteps = {{
    {&Machine::Start, StartState{}},
    {&Machine::FindObject, SearchState{}},
    {&Machine::ApproachObject, ApproachState{}},
    {&Machine::CircleObject, CircleState{}},
    {&Machine::SynthesiseGrasps, ThinkState{}},
    {&Machine::TrackObject, ThinkState{}},
    {&Machine::Grasp, GraspState{}},
    {&Machine::FindSurface, SearchState{}},
    {&Machine::ApproachSurface, ApproachState{}},
    {&Machine::CircleSurface, CircleState{}},
    {&Machine::SolvePlacing, ThinkState{}},
    {&Machine::PlanPlace, ThinkState{}},
    {&Machine::Place, PlaceState{}},
}};

}  // namespace

core::Expected<TaskTransition> Transition(const TaskState& state, const TaskEvent& event,
                                          const TaskConfig& config) {
  if (state.outcome != TaskOutcome::kRunning) {
    return core::MakeError(core::ErrorCode::kBusy, "the task has ended");
  }
  Machine machine(state, config);
  return std::visit([&machine](const auto& e) { return machine(e); }, event);
}

}  // namespace youbot::engine
