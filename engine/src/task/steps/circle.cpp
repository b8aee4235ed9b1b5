// Steps 3 and 9: views of the object or the surface from a circle round it.
#include "../machine.hpp"

namespace youbot::engine::machine {

// Would the chassis at `pose` meet the obstacle points `seen` (view_block_points of them
// within view_clearance; fewer are stray pixels)?
bool Machine::Blocked(const Pose2d& pose, const Eigen::Matrix2Xd& seen) const {
  return CountFootprintPoints(pose, seen, config_.view_clearance) >= config_.view_block_points;
}

// Where to drive now on the way round the circle of `radius` about the target to `goal`:
// circle_step ahead on it in the direction of `dir`'s sign (facing the centre), or `goal` itself once
// within that. A carrot Blocked by `seen` moves in or out (circle_step_out: in by one and
// two, then out by one and two); when every one is, `goal` itself if the straight way there
// passes the object at circle_min_pass or more; else nullopt.
std::optional<Pose2d> Machine::ArcCarrot(const Pose2d& pose, const Pose2d& goal, const Eigen::Matrix2Xd& seen,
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

Pose2d Machine::ViewPose(const CircleState& circle, int k, int views, double arc) const {
  const double offset = views <= 1 ? 0.0 : circle.direction * arc * k / (views - 1);
  const double angle = circle.heading + offset;
  const Eigen::Vector3d& c = out_.next.p_WTarget;
  return {c.x() + circle.radius * std::cos(angle), c.y() + circle.radius * std::sin(angle),
          core::WrapAngle(angle + core::kPi)};
}

// The circling ends from where the base drives (a view pose skipped, no way round): it stops
// first, and the next step (thinking, which holds the base still) begins at rest.
core::Expected<TaskTransition> Machine::EndCircle(const CycleMeasured& e) {
  CircleState& c = In<CircleState>();
  c.ending = true;
  Emit(StopBase());
  const auto& v = e.state.base_velocity;
  if (std::hypot(v.vx, v.vy) < 0.01 && std::abs(v.wz) < 0.02) EnterStep(NextStep(s().step));
  return Done();
}

core::Expected<TaskTransition> Machine::Circle(const CycleMeasured& e, PerceptionRequest add) {
  const bool object = add == PerceptionRequest::kAddObjectView;
  const int views = object ? config_.object_views : config_.surface_views;
  const double arc = object ? config_.object_view_arc : config_.surface_view_arc;
  CircleState& c = In<CircleState>();
  if (c.ending) return EndCircle(e);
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
    if (c.view >= views) return EndCircle(e);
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
      if (c.view >= views) return EndCircle(e);
      EnterPhase(CirclePhase::kDrive);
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
      return EndCircle(e);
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

}  // namespace youbot::engine::machine
