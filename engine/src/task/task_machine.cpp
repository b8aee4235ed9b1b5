#include "youbot/engine/task/task_machine.hpp"

#include "machine.hpp"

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
    case GraspPhase::kBaseIn: return "base_in";
    case GraspPhase::kCloseIn: return "close_in";
    case GraspPhase::kReachIn: return "reach_in";
    case GraspPhase::kClosing: return "closing";
    case GraspPhase::kLift: return "lift";
    case GraspPhase::kWithdraw: return "withdraw";
    case GraspPhase::kToCarry: return "to_carry";
    case GraspPhase::kCarryWithdraw: return "carry_withdraw";
    case GraspPhase::kBackOff: return "back_off";
    case GraspPhase::kRefold: return "refold";
    case GraspPhase::kToLookout: return "to_lookout";
    case GraspPhase::kLookout: return "lookout";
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
    case PlacePhase::kSlideOut: return "slide_out";
    case PlacePhase::kFold: return "fold";
    case PlacePhase::kBackAway: return "back_away";
    case PlacePhase::kWithdraw: return "withdraw";
  }
  return "unknown";
}

std::string_view PhaseName(SearchPhase phase) {
  switch (phase) {
    case SearchPhase::kRecall: return "recall";
    case SearchPhase::kTurn: return "turn";
    case SearchPhase::kExplore: return "explore";
  }
  return "unknown";
}

std::string_view PhaseName(const TaskState& state) {
  if (const auto* f = std::get_if<SearchState>(&state.in_step)) return PhaseName(f->phase);
  if (const auto* c = std::get_if<CircleState>(&state.in_step)) return PhaseName(c->phase);
  if (const auto* g = std::get_if<GraspState>(&state.in_step)) return PhaseName(g->phase);
  if (const auto* p = std::get_if<PlaceState>(&state.in_step)) return PhaseName(p->phase);
  return "";
}

std::optional<core::Pose2d> BaseGoal(const TaskState& state) {
  if (const auto* f = std::get_if<SearchState>(&state.in_step)) return f->goal;
  if (const auto* a = std::get_if<ApproachState>(&state.in_step)) return a->goal;
  if (const auto* c = std::get_if<CircleState>(&state.in_step)) return c->goal;
  return std::nullopt;
}

const NavigationState* StepNavigation(const TaskState& state) {
  if (const auto* f = std::get_if<SearchState>(&state.in_step)) return &f->navigation;
  if (const auto* a = std::get_if<ApproachState>(&state.in_step)) return &a->navigation;
  if (const auto* c = std::get_if<CircleState>(&state.in_step)) return &c->navigation;
  return nullptr;
}


namespace machine {

core::Expected<TaskTransition> Machine::operator()(const TaskStarted& e) {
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

core::Expected<TaskTransition> Machine::operator()(const CycleMeasured& e) {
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
  // Folded at the rest pose (after a place, a grasp given up): then turned on joint 1 out of the
  // camera's view, a swivel above the chassis. Phases waiting on the arm wait for this too.
  if (s().q_target == config_.folded_q && ArmAt(config_.folded_q)) {
    MoveArm(config_.camera_clear_q);
  }
  // Carried from step 7 until the fingers open in step 12: an empty gripper for drop_confirm
  // is an object dropped on the way (placing air and then looking for it on the surface
  // told the user it "may have rolled" when it had fallen off long before).
  if (Carrying() && !e.state.gripper_holding) {
    if (s().empty_since < 0) s().empty_since = e.time;
    if (e.time - s().empty_since >= config_.drop_confirm) return Dropped();
  } else {
    s().empty_since = -1;
  }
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

core::Expected<TaskTransition> Machine::operator()(const TargetSighted& e) {
  if (!s().awaiting && !s().look_pending) return Busy("no camera look was requested");
  const bool look = s().look_pending;
  s().awaiting = s().look_pending = false;
  const TaskStep step = s().step;
  // What was seen goes into the memory: the colour looked for and the task's other one.
  const bool surface_look = StepInfo(step).carrying;  // steps 7–12 look for the surface
  if (e.found) Remember(surface_look, e.p_WCentroid, e.p_WNearest, e.points, e.top, e.top_clipped);
  if (e.other) {
    Remember(!surface_look, e.other->p_WCentroid, e.other->p_WNearest, e.other->points, e.other->top,
             e.other->top_clipped);
  }
  if (look && !Navigates(step)) return Done();  // answered after the step had moved on
  if (e.found) {
    s().target_known = true;
    s().p_WTarget = e.p_WCentroid;
    s().p_WNearest = e.p_WNearest;
  }
  const bool search = step == TaskStep::kFindObject || step == TaskStep::kFindReleaseSurface;
  const bool circle = step == TaskStep::kCircleObject || step == TaskStep::kCircleReleaseSurface;
  // The camera's obstacle points feed the navigator of a driving step (with or without rays).
  if (look && config_.camera_obstacles && e.obstacles.cols() > 0) {
    if (auto* f = std::get_if<SearchState>(&s().in_step)) {
      UpdatePerceptions(config_.navigator, NavigationGoal{}, s().time, e.obstacles, &f->navigation);
    } else if (auto* a = std::get_if<ApproachState>(&s().in_step)) {
      NavigationGoal keep;
      if (!surface_look) keep.target = ExclusionDisc{s().p_WTarget.head<2>(), 0.15};
      UpdatePerceptions(config_.navigator, keep, s().time, e.obstacles, &a->navigation);
    }
  }
  if (search && !e.found) {
    SearchState& f = In<SearchState>();
    if (f.phase == SearchPhase::kRecall && f.recalled >= 0 &&
        static_cast<std::size_t>(f.recalled) < s().memory.size()) {
      // A look from near, facing where it was remembered, that does not see it.
      const Eigen::Vector2d d =
          s().memory[static_cast<std::size_t>(f.recalled)].p_WCentroid.head<2>() -
          Eigen::Vector2d(s().pose.x, s().pose.y);
      if (d.norm() <= config_.recall_range + 0.05 &&
          std::abs(core::WrapAngle(std::atan2(d.y(), d.x()) - s().pose.yaw)) <= 0.15) {
        ++f.facing_looks;
      }
    }
  }
  if (search && e.found) {
    if (const auto* f = std::get_if<SearchState>(&s().in_step); f && f->phase == SearchPhase::kRecall) {
      ++s().search.recalled_found;
    }
    Emit(StopBase());
    Say(std::string(step == TaskStep::kFindObject ? "object" : "release surface") + " found at (" +
        Fmt(e.p_WCentroid.x()) + ", " + Fmt(e.p_WCentroid.y()) + ", " + Fmt(e.p_WCentroid.z()) +
        ") m, " + std::to_string(e.points) + " points");
    EnterStep(NextStep(step));
  } else if (circle) {
    CircleState& c = In<CircleState>();
    // The other points of an object view are remembered for choosing the next view poses.
    if (step == TaskStep::kCircleObject && e.obstacles.cols() > 0) {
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

core::Expected<TaskTransition> Machine::operator()(const CancelRequested&) {
  s().outcome = TaskOutcome::kCancelled;
  s().failure = ErrorCode::kCancelled;
  s().message = "cancelled in step " + Num(s().step);
  Close();
  Emit(StopBase());
  Emit(ArmCommand(s().q));  // hold where it is
  Say(s().message);
  return Done();
}

core::Expected<TaskTransition> Machine::operator()(const EStopLatched&) {
  s().outcome = TaskOutcome::kFailed;
  s().failure = ErrorCode::kEStop;
  s().message = "emergency stop in step " + Num(s().step);
  Close();
  Say(s().message);
  return Done();  // no commands: the e-stop holds the robot
}

core::Expected<TaskTransition> Machine::Fail(ErrorCode reason, const std::string& message) {
  s().outcome = TaskOutcome::kFailed;
  s().failure = reason;
  s().message = message;
  Close();
  Emit(StopBase());
  Emit(ArmCommand(s().q));
  Say(std::string(to_string(reason)) + ": " + message);
  return Done();
}

void Machine::EnterStep(TaskStep step) {
  Close();
  s().step = step;
  s().step_start = s().phase_start = s().time;
  s().awaiting = false;
  s().in_step = kSteps[static_cast<std::size_t>(step)].initial;
  Say("step " + Num(step) + " " + std::string(TaskStepName(step)));
  if (auto* search = std::get_if<SearchState>(&s().in_step)) {
    search->last_yaw = s().pose.yaw;
    search->origin = {s().pose.x, s().pose.y};
    s().search.max_vantages = config_.explore ? config_.explore_vantages : 0;
    s().search.max_distance = config_.explore_distance;
    s().search.max_seconds = config_.explore_seconds;
    s().search.max_radius = config_.explore_radius_max;
    // What the memory holds is looked at first (the surface seen while finding the object).
    search->recalled = Recall(StepInfo(step).carrying);
    if (search->recalled >= 0) {
      search->phase = SearchPhase::kRecall;
      ++s().search.recalls;
      const Eigen::Vector3d& p = s().memory[static_cast<std::size_t>(search->recalled)].p_WCentroid;
      Say(std::string("remembered ") + (StepInfo(step).carrying ? "surface" : "object") + " at (" +
          Fmt(p.x()) + ", " + Fmt(p.y()) + ") m: looking there first");
    }
  }
  if (auto* c = std::get_if<CircleState>(&s().in_step)) {
    const Eigen::Vector2d d(s().pose.x - s().p_WTarget.x(), s().pose.y - s().p_WTarget.y());
    c->radius = d.norm();
    c->heading = std::atan2(d.y(), d.x());
  }
}

// Is the base, driven to a stand, stuck (against something the plan did not see, or unable
// to turn beside it)? It has not moved (5 mm, 0.02 rad) for base_stuck_time.
bool Machine::BaseStuck(const Pose2d& pose) {
  StandProgress& p = Progress();
  if (s().phase_start > p.time || Distance(pose, p.pose) > 0.005 ||
      std::abs(core::WrapAngle(pose.yaw - p.pose.yaw)) > 0.02) {
    p.pose = pose;
    p.time = s().time;
    return false;
  }
  return s().time - p.time > config_.base_stuck_time;
}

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


}  // namespace machine

core::Expected<TaskTransition> Transition(const TaskState& state, const TaskEvent& event,
                                          const TaskConfig& config) {
  if (state.outcome != TaskOutcome::kRunning) {
    return core::MakeError(core::ErrorCode::kBusy, "the task has ended");
  }
  machine::Machine m(state, config);
  return std::visit([&m](const auto& e) { return m(e); }, event);
}

}  // namespace youbot::engine
