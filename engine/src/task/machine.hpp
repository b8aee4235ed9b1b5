#pragma once
// The task machine's insides (not installed): the Machine behind engine::Transition, shared by
// task_machine.cpp (the events, the step table), segment.cpp (straight TCP segments) and one
// file per kind of step in steps/. A new step: its TaskStep and TaskSteps() row
// (task_machine.hpp), its handler declared here and defined in its own file, and its row in
// Machine::kSteps (task_machine.cpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>

#include "youbot/core/frames.hpp"
#include "youbot/engine/task/motion_planner.hpp"
#include "youbot/engine/task/task_machine.hpp"

namespace youbot::engine::machine {

using core::ArmVector;
using core::Pose2d;
using core::RobotCommand;

inline RobotCommand BaseCommand(const core::BaseTwist& twist) {
  RobotCommand c;
  c.has_base = true;
  c.base = twist;
  return c;
}
inline RobotCommand StopBase() { return BaseCommand({}); }
inline RobotCommand ArmCommand(const ArmVector& q) {
  RobotCommand c;
  c.arm_mode = core::ArmMode::kPosition;
  c.arm = q;
  return c;
}
inline RobotCommand GripperCommand(double opening) {
  RobotCommand c;
  c.has_gripper = true;
  c.gripper_opening = opening;
  return c;
}

inline double Distance(const Pose2d& a, const Pose2d& b) { return std::hypot(a.x - b.x, a.y - b.y); }
inline bool Navigates(TaskStep step) { return StepInfo(step).navigates; }
inline std::string Num(TaskStep step) { return std::to_string(StepNumber(step)); }
inline bool Arrived(const Pose2d& a, const Pose2d& goal, double tol, double yaw_tol) {
  return Distance(a, goal) < tol && std::abs(core::WrapAngle(a.yaw - goal.yaw)) < yaw_tol;
}
// How near the straight way from a to b passes the point c [m].
inline double PassDistance(const Pose2d& a, const Pose2d& b, const Eigen::Vector2d& c) {
  const Eigen::Vector2d pa(a.x, a.y), pb(b.x, b.y);
  const double t = std::clamp((c - pa).dot(pb - pa) / std::max(1e-9, (pb - pa).squaredNorm()), 0.0, 1.0);
  return (pa + t * (pb - pa) - c).norm();
}
inline ArmVector CarryPose(const TaskConfig& config) {
  return config.carry_q.isZero() ? FromCandle(config.arm, ArmVector::Zero()) : config.carry_q;
}
// A navigation that starts afresh but keeps the obstacles it remembers.
inline void ResetNavigation(NavigationState* n) {
  PerceptionMemory keep = std::move(n->memory);
  *n = {};
  n->memory = std::move(keep);
}
inline std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << v;
  return s.str();
}

// One transition: a copy of the state, changed by the event's handler, with the commands,
// the request and the messages it makes.
class Machine {
 public:
  Machine(const TaskState& state, const TaskConfig& config) : config_(config) { out_.next = state; }

  // Events (task_machine.cpp; the perception answers in the files of the steps that ask).
  core::Expected<TaskTransition> operator()(const TaskStarted& e);
  core::Expected<TaskTransition> operator()(const CycleMeasured& e);
  core::Expected<TaskTransition> operator()(const TargetSighted& e);
  core::Expected<TaskTransition> operator()(const GraspsSynthesised& e);   // steps/think.cpp
  core::Expected<TaskTransition> operator()(const ObjectTracked& e);       // steps/think.cpp
  core::Expected<TaskTransition> operator()(const PlacingSolved& e);       // steps/think.cpp
  core::Expected<TaskTransition> operator()(const PlaceMotionPlanned& e);  // steps/think.cpp
  core::Expected<TaskTransition> operator()(const PlacementVerified& e);   // steps/place.cpp
  core::Expected<TaskTransition> operator()(const CancelRequested&);
  core::Expected<TaskTransition> operator()(const EStopLatched&);

 private:
  // What each step does on a cycle and the state it starts with, in the chart's order
  // (TaskSteps(); row i is step i).
  using Handler = core::Expected<TaskTransition> (Machine::*)(const CycleMeasured&);
  struct StepRow {
    Handler cycle;
    StepState initial;
  };
  static const std::array<StepRow, kNumTaskSteps> kSteps;

  // ---- the steps' cycle handlers ----
  core::Expected<TaskTransition> Start(const CycleMeasured& e);  // steps/search.cpp
  core::Expected<TaskTransition> FindObject(const CycleMeasured& e) {
    return Search(e, PerceptionRequest::kLookForObject, ErrorCode::kObjectNotFound);
  }
  core::Expected<TaskTransition> FindSurface(const CycleMeasured& e) {
    return Search(e, PerceptionRequest::kLookForSurface, ErrorCode::kReleaseSurfaceNotFound);
  }
  core::Expected<TaskTransition> Search(const CycleMeasured& e, PerceptionRequest look,
                                        ErrorCode reason);  // steps/search.cpp
  // The memory of sightings and the search's phases (steps/search.cpp).
  void Remember(bool surface, const Eigen::Vector3d& p_WCentroid, const Eigen::Vector3d& p_WNearest,
                int points, double top, bool top_clipped);
  int Recall(bool surface) const;  ///< the most trusted remembered sighting, −1: none
  void EnterSearchPhase(SearchPhase phase);
  std::optional<Pose2d> NextVantage();
  void LookNow(PerceptionRequest look);
  core::Expected<TaskTransition> ApproachObject(const CycleMeasured& e) { return Approach(e, false); }
  core::Expected<TaskTransition> ApproachSurface(const CycleMeasured& e) { return Approach(e, true); }
  core::Expected<TaskTransition> Approach(const CycleMeasured& e, bool surface);  // steps/approach.cpp
  core::Expected<TaskTransition> CircleObject(const CycleMeasured& e) {
    return Circle(e, PerceptionRequest::kAddObjectView);
  }
  core::Expected<TaskTransition> CircleSurface(const CycleMeasured& e) {
    return Circle(e, PerceptionRequest::kAddSurfaceView);
  }
  core::Expected<TaskTransition> Circle(const CycleMeasured& e, PerceptionRequest add);  // steps/circle.cpp
  core::Expected<TaskTransition> EndCircle(const CycleMeasured& e);  // steps/circle.cpp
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
  core::Expected<TaskTransition> Grasp(const CycleMeasured& e);  // steps/grasp.cpp
  core::Expected<TaskTransition> Place(const CycleMeasured& e);  // steps/place.cpp

  // ---- shared by the steps (task_machine.cpp unless said) ----
  TaskState& s() { return out_.next; }
  template <class T>
  T& In() { return std::get<T>(s().in_step); }
  core::Expected<TaskTransition> Done() { return std::move(out_); }
  core::Expected<TaskTransition> Busy(const std::string& why) {
    return core::MakeError(core::ErrorCode::kBusy, why);
  }
  void Emit(const RobotCommand& c) { out_.commands.push_back(c); }
  void Say(const std::string& m) { out_.messages.push_back(m); }
  void Close() { s().step_seconds[static_cast<std::size_t>(s().step)] += s().time - s().step_start; }
  core::Expected<TaskTransition> Fail(ErrorCode reason, const std::string& message);
  void EnterStep(TaskStep step);
  void EnterPhase(CirclePhase phase) { In<CircleState>().phase = phase; s().phase_start = s().time; }
  void EnterPhase(GraspPhase phase) { In<GraspState>().phase = phase; s().phase_start = s().time; }
  void EnterPhase(PlacePhase phase) { In<PlaceState>().phase = phase; s().phase_start = s().time; }
  core::Expected<TaskTransition> Ask(PerceptionRequest request);  // steps/think.cpp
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
  bool BaseStuck(const Pose2d& pose);
  // The circle round the target (steps/circle.cpp; the way to the grasp stand uses it too).
  bool Blocked(const Pose2d& pose, const Eigen::Matrix2Xd& seen) const;
  std::optional<Pose2d> ArcCarrot(const Pose2d& pose, const Pose2d& goal, const Eigen::Matrix2Xd& seen,
                                  double radius, double direction) const;
  Pose2d ViewPose(const CircleState& circle, int k, int views, double arc) const;
  // Grasp and place retries (steps/grasp.cpp, steps/place.cpp).
  Pose2d WayToGraspStand(const Pose2d& pose, const Pose2d& stand);
  std::optional<Pose2d> GraspLookout(const Pose2d& pose, const Pose2d& stand) const;
  void CorrectGrasp(const Eigen::Isometry3d& X_motion);
  core::Expected<TaskTransition> Retry(const std::string& why, ErrorCode last = ErrorCode::kGraspFailed);
  bool Carrying() const;
  core::Expected<TaskTransition> Dropped();
  core::Expected<TaskTransition> RetryPlace(const std::string& why, bool arm_down);
  void ApproachAgain();
  bool BackAwayBlocked(const CycleMeasured& e);  // steps/place.cpp
  void StandRoundThePlacedObject();

  // ---- straight TCP segments of steps 6 and 12 (segment.cpp) ----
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
  double LineDuration() const;
  // A straight TCP segment; when the arm alone cannot follow it from where the base stands,
  // the base shifts along with it (SolveSegmentBase), clear of the plan's keepout points.
  template <class Phase>
  void StartLine(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to, Phase phase) {
    Seg().replans = 0;
    PlanLine(from, to);
    EnterPhase(phase);
  }
  bool PlanLine(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to);
  core::Expected<TaskTransition> Line(const CycleMeasured& e, bool* done);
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
    MoveArm(config_.folded_q);
    EnterPhase(fold_phase);
    return Done();
  }
  Eigen::Isometry3d Rise(const Eigen::Isometry3d& X, double height, const Eigen::Matrix2Xd& keepout);
  core::Expected<Pose2d> SolveRobustSegmentBase(const Pose2d& pose, const Eigen::Isometry3d& from,
                                                const Eigen::Isometry3d& to,
                                                const Eigen::Matrix2Xd& keepout) const;
  core::Expected<ArmVector> SolveApproachSetpoint(const Pose2d& pose, const Eigen::Isometry3d& X_goal,
                                                  Eigen::Isometry3d* X_pre);

  const TaskConfig& config_;
  TaskTransition out_;
};

}  // namespace youbot::engine::machine
