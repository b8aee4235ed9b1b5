// Straight TCP segments (steps 6 and 12): planned with the whole robot, driven cycle by cycle.
#include "machine.hpp"

namespace youbot::engine::machine {

// Seconds a straight segment takes at cartesian_speed.
double Machine::LineDuration() const {
  const double d = (Seg().to.translation() - Seg().from.translation()).norm();
  return std::max(0.5, d / config_.cartesian_speed);
}

// X raised by `height`, or by 60 % / 35 % of it when the whole robot (base shifting along,
// clear of keepout) cannot follow the full rise from where the base stands.
Eigen::Isometry3d Machine::Rise(const Eigen::Isometry3d& X, double height,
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
core::Expected<Pose2d> Machine::SolveRobustSegmentBase(const Pose2d& pose, const Eigen::Isometry3d& from,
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
bool Machine::PlanLine(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to) {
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

// Arm set-point for the start *X_pre of a straight segment to X_goal, solved from where the
// base stopped (a few mm off the planned stand): *X_pre with the plan's margin, then with the
// segment margin, else 60 % / 35 % of the way from X_goal to it (*X_pre becomes that pose).
// The error is the one of *X_pre itself.
core::Expected<ArmVector> Machine::SolveApproachSetpoint(const Pose2d& pose, const Eigen::Isometry3d& X_goal,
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
core::Expected<TaskTransition> Machine::Line(const CycleMeasured& e, bool* done) {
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
  // At full stretch a base stopped a few mm short leaves the pose just out of reach (ρ2 a
  // fraction of a mm outside its range): the TCP a few mm nearer the base is within the
  // fingers' slack (the pads are 2 cm wide).
  for (const double pull : {0.002, 0.004, 0.006}) {
    if (q) break;
    Eigen::Vector2d back(pose.x - X_WE.translation().x(), pose.y - X_WE.translation().y());
    if (back.norm() < 1e-6) break;
    Eigen::Isometry3d X_near = X_WE;
    X_near.translation().head<2>() += pull * back.normalized();
    q = SolveArmSetpoint(config_.arm, pose, X_near, config_.segment_limit_margin);
  }
  if (!q) {
    // Still out: a joint a little past its range (joint 4 by 3 mrad, joint 2 by 7 mrad at full
    // stretch under a board, the base stopped a few mm off its stand) is held at its limit when
    // the TCP then stays within segment_limit_slack of the segment (the pads are 2 cm wide).
    if (auto beyond = SolveArmSetpoint(config_.arm, pose, X_WE, -0.05)) {
      const double m = config_.segment_limit_margin;
      const ArmVector held = beyond->cwiseMax(config_.arm.q_min + ArmVector::Constant(m))
                                 .cwiseMin(config_.arm.q_max - ArmVector::Constant(m));
      const double off = (CalcTcpPose(config_.arm, pose, held).translation() - X_WE.translation()).norm();
      if (off <= config_.segment_limit_slack) {
        if (!seg.held_at_limit) {
          Say("a joint is held at its limit along the segment (" + q.error().message + "): the TCP " +
              Fmt(off) + " m off it");
        }
        seg.held_at_limit = true;
        q = held;
      }
    }
  }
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

}  // namespace youbot::engine::machine
