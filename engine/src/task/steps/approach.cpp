// Steps 2 and 8: drive to the object or the release surface (potential fields, seed 5).
#include "../machine.hpp"

namespace youbot::engine::machine {

core::Expected<TaskTransition> Machine::Approach(const CycleMeasured& e, bool surface) {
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

}  // namespace youbot::engine::machine
