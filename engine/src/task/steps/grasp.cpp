// Step 6: reach, close, check, lift, carry; retries after an empty grasp.
#include "../machine.hpp"

#include <algorithm>

namespace youbot::engine::machine {

// Where to drive on the way to the grasp stand: straight there when that way passes the
// object at stand_pass_clearance or more (90 % of the stand's own distance, if less); else
// round the object on a circle through where the base is (ArcCarrot, the shorter way, clear
// of the grasp's obstacle points): a view pose on the far side would drive the chassis or the
// folded arm through the object and push it away.
Pose2d Machine::WayToGraspStand(const Pose2d& pose, const Pose2d& stand) {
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

// Where step 6 stops to look again on its way to a far stand (the base drives more than
// grasp_lookout_drive there, or turns more than ten times that in rad): on the line from the object
// through the stand, grasp_lookout from the object (at least 0.2 m farther than the stand), facing
// it, so that the object is in the camera's view; none when the stand is near.
std::optional<Pose2d> Machine::GraspLookout(const Pose2d& pose, const Pose2d& stand) const {
  if (config_.grasp_lookout <= 0) return std::nullopt;
  if (Distance(pose, stand) <= config_.grasp_lookout_drive &&
      std::abs(core::WrapAngle(pose.yaw - stand.yaw)) <= 10 * config_.grasp_lookout_drive) {
    return std::nullopt;
  }
  const Eigen::Vector2d c = out_.next.p_WTarget.head<2>();
  Eigen::Vector2d out(stand.x - c.x(), stand.y - c.y());
  if (out.norm() < 1e-6) return std::nullopt;
  const double r = std::max(config_.grasp_lookout, out.norm() + 0.2);
  out.normalize();
  return Pose2d{c.x() + r * out.x(), c.y() + r * out.y(), std::atan2(-out.y(), -out.x())};
}

// A grasp attempt given up with nothing held; the last one fails with `last`.
core::Expected<TaskTransition> Machine::Retry(const std::string& why, ErrorCode last) {
  ++s().attempt;
  Emit(GripperCommand(config_.gripper_max));
  if (s().attempt >= config_.max_grasp_attempts) {
    return Fail(last, why + " (" + std::to_string(s().attempt) + " attempts)");
  }
  Say(why + ": retrying (attempt " + std::to_string(s().attempt + 1) + ")");
  const GraspPlan& g = s().grasp;
  GraspState& gs = In<GraspState>();
  if (g.withdraw > 0 && (gs.phase == GraspPhase::kCloseIn || gs.phase == GraspPhase::kReachIn ||
                         gs.phase == GraspPhase::kClosing || gs.phase == GraspPhase::kLift)) {
    // Still under an overhang: out from under it with the base before the arm folds.
    gs.empty = true;
    gs.withdraw_goal = {s().pose.x + g.withdraw * g.out.x(), s().pose.y + g.withdraw * g.out.y(), s().pose.yaw};
    EnterPhase(GraspPhase::kWithdraw);
    return Done();
  }
  Eigen::Isometry3d X_WE = CalcTcpPose(config_.arm, s().pose, s().q);
  Eigen::Isometry3d up = X_WE;
  up.translation().z() += config_.lift_height;
  StartLine(X_WE, up, GraspPhase::kBackOff);
  return Done();
}

// Held from step 7 until step 12 opens the fingers (or gives a place attempt up with the
// object held low: kWithdraw).
bool Machine::Carrying() const {
  const TaskState& t = out_.next;
  if (!StepInfo(t.step).carrying) return false;
  const auto* p = std::get_if<PlaceState>(&t.in_step);
  if (!p) return true;
  using P = PlacePhase;
  return p->phase == P::kToStand || p->phase == P::kToPreplaceStand || p->phase == P::kToPreplace ||
         p->phase == P::kWithdraw;
}

// Dropped on the way: wherever it fell is unknown (near the robot, or on it), so what was
// remembered of the object is forgotten and step 1 looks for it again, as a grasp attempt.
core::Expected<TaskTransition> Machine::Dropped() {
  const std::string why = "the object slipped out of the gripper while carrying it (" +
                          std::string(TaskStepName(s().step)) + ")";
  s().empty_since = -1;
  ++s().attempt;
  Emit(StopBase());
  Emit(GripperCommand(config_.gripper_max));
  if (s().attempt >= config_.max_grasp_attempts) {
    return Fail(ErrorCode::kGraspFailed, why + " (" + std::to_string(s().attempt) + " attempts)");
  }
  auto& memory = s().memory;
  memory.erase(std::remove_if(memory.begin(), memory.end(),
                              [](const RememberedSighting& m) { return !m.surface; }),
               memory.end());
  s().target_known = false;
  s().setting_down = false;
  s().place_attempt = 0;
  Say(why + ": looking for it again (attempt " + std::to_string(s().attempt + 1) + ")");
  MoveArm(config_.camera_clear_q);
  EnterStep(TaskStep::kFindObject);
  return Done();
}

core::Expected<TaskTransition> Machine::Grasp(const CycleMeasured& e) {
  const Pose2d& pose = e.state.odometry;
  const GraspPlan& g = s().grasp;
  const double in_phase = e.time - s().phase_start;
  bool done = false;
  using P = GraspPhase;
  GraspState& gs = In<GraspState>();
  switch (gs.phase) {
    case P::kToStand: {
      // Under an overhang the base first stands `withdraw` out from under it, the arm as at
      // the grasp: the base carries the gripper in along the approach.
      const Pose2d stand{g.base.x + g.withdraw * g.out.x(), g.base.y + g.withdraw * g.out.y(),
                         g.base.yaw};
      if (!gs.lookout_decided) {
        // Far from here the odometry drifts (1 % of a turn: 2 cm at the object after 2 rad),
        // and a finger meets a standing object's side instead of passing it: look again first.
        gs.lookout_decided = true;
        if (auto lookout = GraspLookout(pose, stand)) {
          gs.lookout = *lookout;
          Progress() = StandProgress{pose, s().time};
          EnterPhase(P::kToLookout);
          return Done();
        }
      }
      const bool arrived = Arrived(pose, stand, config_.base_tolerance, config_.base_yaw_tolerance);
      const bool stuck = !arrived && (gs.lookout_blocked || BaseStuck(pose));
      if (!arrived && !stuck) {
        DriveBase(pose, WayToGraspStand(pose, stand));
        return Done();
      }
      Emit(StopBase());
      if (stuck) {
        // Blocked short of the stand: grasp from here if the arm reaches the grasp.
        const std::string off = Fmt(Distance(pose, g.base)) + " m, " +
                                Fmt(std::abs(core::WrapAngle(pose.yaw - g.base.yaw))) + " rad";
        if (!SolveArmSetpoint(config_.arm, pose, g.X_WE, config_.segment_limit_margin)) {
          // Mostly a chassis corner against the support while the base turns in beside it
          // (0.03 m but 1 rad off, in held-out scenes): back out, turn there, and come in
          // again turned as at the stand; the object is tracked again from there (the
          // lookout's look: the chassis may have nudged what it stands on).
          const Eigen::Vector2d c = s().p_WTarget.head<2>();
          Eigen::Vector2d away(pose.x - c.x(), pose.y - c.y());
          if (gs.unsticks < config_.grasp_unsticks && away.norm() > 1e-6) {
            ++gs.unsticks;
            away.normalize();
            gs.lookout = {pose.x + config_.unstick_backout * away.x(),
                          pose.y + config_.unstick_backout * away.y(), stand.yaw};
            gs.lookout_blocked = false;
            gs.backing_out = true;
            gs.backout_yaw = pose.yaw;
            Progress() = StandProgress{pose, s().time};
            Say("the base is blocked " + off + " off the grasp stand, out of the arm's reach: "
                "backing out " + Fmt(config_.unstick_backout) + " m to turn clear (" +
                std::to_string(gs.unsticks) + " of " + std::to_string(config_.grasp_unsticks) + ")");
            EnterPhase(P::kToLookout);
            return Done();
          }
          return Fail(ErrorCode::kUnreachable,
                      "the base is blocked " + off + " off the grasp stand, out of the arm's reach" +
                          (gs.unsticks > 0 ? " (backed out and came in again " +
                                                 std::to_string(gs.unsticks) + " times)"
                                           : ""));
        }
        Say("the base is blocked " + off + " off the grasp stand: grasping from there");
      }
      if (g.withdraw > 0) {
        // The plan's pre-grasp (back along the approach) carried out from under it, and up to
        // carry_in_rise higher within the headroom: an arm stretched out sags, and the gripper
        // must pass over the edge of what the object stands on.
        Eigen::Isometry3d X_out = g.X_WE_pregrasp;
        X_out.translation().head<2>() += g.withdraw * g.out;
        const double above = g.X_WE_pregrasp.translation().z() - g.X_WE.translation().z();
        X_out.translation().z() += std::clamp(g.headroom - above - 0.01, 0.0, config_.carry_in_rise);
        s().grasp.X_WE_pregrasp = X_out;
        Say("something is above the object: the base carries the gripper " + Fmt(g.withdraw) +
            " m in under it");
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
      if (ArmAt(s().q_target) && in_phase > 0.5) {
        if (g.withdraw > 0) {
          // The base carries the arm in to the plan's stand (not by the pre-grasp's offset
          // from where the base stopped: that would add the stop's error to the grasp's).
          gs.withdraw_goal = g.base;
          Progress() = StandProgress{pose, s().time};
          EnterPhase(P::kBaseIn);
        } else {
          StartLine(g.X_WE_pregrasp, g.X_WE, P::kCloseIn);
        }
      }
      return Done();
    case P::kBaseIn:
      if (Arrived(pose, gs.withdraw_goal, config_.base_tolerance, config_.base_yaw_tolerance) ||
          BaseStuck(pose) || in_phase > config_.carry_move_time) {
        Emit(StopBase());
        // The arm mends what the base missed.
        StartLine(CalcTcpPose(config_.arm, pose, s().q), g.X_WE, P::kCloseIn);
      } else {
        DriveBase(pose, gs.withdraw_goal);
      }
      return Done();
    case P::kCloseIn: {
      auto r = Line(e, &done);
      if (!r && g.withdraw > 0) {
        // Carried in by the base, a few cm off the stand: the grasp at full stretch may be
        // just out of the arm's reach. The TCP up to 1.5 cm nearer the base still has the
        // object between the pads (4.5 cm long); the arm goes there directly, a short move.
        for (const double pull : {0.005, 0.01, 0.015}) {
          Eigen::Isometry3d X_near = g.X_WE;
          X_near.translation().head<2>() += pull * g.out;
          if (auto q = SolveArmSetpoint(config_.arm, pose, X_near, config_.segment_limit_margin)) {
            Say("the grasp is just out of reach from where the base stopped: " + Fmt(pull) +
                " m nearer the base");
            s().grasp.X_WE = X_near;
            MoveArm(*q);
            EnterPhase(P::kReachIn);
            return Done();
          }
        }
      }
      // Nothing held yet: the attempt is given up, not the task (the base stopped a few mm
      // off the stand, and from there a joint leaves its range along the way in: ρ2 9 mm and
      // joint 2 18 mrad past, under held-out benches); the next attempt views and plans again.
      if (!r) return Retry(r.error().message, ErrorCode::kUnreachable);
      if (!done) return r;
      out_ = std::move(*r);
      Emit(GripperCommand(config_.gripper_min));
      EnterPhase(P::kClosing);
      return Done();
    }
    case P::kReachIn:
      Emit(StopBase());
      if (ArmAt(s().q_target) && in_phase > 0.3) {
        Emit(GripperCommand(config_.gripper_min));
        EnterPhase(P::kClosing);
      } else if (in_phase > config_.carry_move_time) {
        return Fail(ErrorCode::kUnreachable, "the arm did not reach the grasp from where the base stopped");
      }
      return Done();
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
      // Under an overhang only off what it stands on: the base backs it out from under first.
      const double rise = std::clamp(g.headroom, 0.0, g.withdraw > 0 ? config_.overhang_lift : config_.lift_height);
      if (rise < config_.lift_height && g.withdraw <= 0) {
        Say("lifting " + Fmt(rise) + " m: something is " + Fmt(g.headroom) + " m above the gripper");
      }
      StartLine(g.X_WE, Rise(g.X_WE, rise, s().grasp.keepout), P::kLift);
      return Done();
    }
    case P::kLift: {
      auto r = Line(e, &done);
      if (!r && g.withdraw > 0) {
        Say("lift stopped (" + r.error().message + "): backing out from here");
        r = Done();
        done = true;
      }
      if (!r) return Fail(ErrorCode::kUnreachable, r.error().message);
      if (!done) return r;
      out_ = std::move(*r);
      if (!e.state.gripper_holding) return Retry("the object slipped out while lifting");
      if (g.withdraw > 0) {
        gs.withdraw_goal = {pose.x + g.withdraw * g.out.x(), pose.y + g.withdraw * g.out.y(), pose.yaw};
        Say("backing out " + Fmt(g.withdraw) + " m from under what is above the object");
        EnterPhase(P::kWithdraw);
        return Done();
      }
      gs.q_lifted = s().q_target;
      MoveArm(CarryPose(config_));
      EnterPhase(P::kToCarry);
      return Done();
    }
    case P::kWithdraw: {
      // The arm held where the lift left it; the base backs out.
      const bool arrived = Arrived(pose, gs.withdraw_goal, config_.base_tolerance, config_.base_yaw_tolerance);
      if (!arrived && !BaseStuck(pose) && in_phase <= config_.carry_move_time) {
        DriveBase(pose, gs.withdraw_goal);
        return Done();
      }
      Emit(StopBase());
      if (gs.empty) {  // a retry: nothing held, fold and approach again
        MoveArm(config_.camera_clear_q);
        EnterPhase(P::kRefold);
        return Done();
      }
      if (!arrived) Say("backing out stopped " + Fmt(Distance(pose, gs.withdraw_goal)) + " m short: carrying from here");
      if (!e.state.gripper_holding) return Retry("the object was lost while backing out");
      gs.q_lifted = s().q_target;
      MoveArm(CarryPose(config_));
      EnterPhase(P::kToCarry);
      return Done();
    }
    case P::kToCarry:
      Emit(StopBase());
      if (ArmAt(s().q_target) && in_phase > 0.3) {
        if (!e.state.gripper_holding) return Retry("the object was lost on the way to carrying");
        EnterStep(TaskStep::kFindReleaseSurface);
      } else if (!gs.withdrew && in_phase > config_.carry_block_time) {
        // Something above holds the arm down (a bench's board): back the base out with the
        // arm where the lift left it, then raise it again.
        gs.withdrew = true;
        const Pose2d& p = e.state.odometry;
        gs.withdraw_goal = {p.x - config_.carry_withdraw * std::cos(p.yaw),
                           p.y - config_.carry_withdraw * std::sin(p.yaw), p.yaw};
        MoveArm(gs.q_lifted);
        Say("the arm is held on its way to carrying: backing out " + Fmt(config_.carry_withdraw) + " m first");
        EnterPhase(P::kCarryWithdraw);
      }
      return Done();
    case P::kCarryWithdraw:
      if (Arrived(e.state.odometry, gs.withdraw_goal, 0.02, 0.05) || in_phase > 8.0) {
        Emit(StopBase());
        MoveArm(CarryPose(config_));
        EnterPhase(P::kToCarry);
      } else {
        DriveBase(e.state.odometry, gs.withdraw_goal);
      }
      return Done();
    case P::kToLookout: {
      const bool arrived = Arrived(pose, gs.lookout, config_.base_tolerance, config_.base_yaw_tolerance);
      const bool stuck = !arrived && BaseStuck(pose);
      if (!arrived && !stuck && in_phase <= 0.5 * config_.motion_timeout) {
        Pose2d goal = gs.lookout;
        // Backing out: straight out as it stands, and turned only once there.
        if (gs.backing_out && Distance(pose, gs.lookout) > config_.base_tolerance) goal.yaw = gs.backout_yaw;
        DriveBase(pose, gs.backing_out ? goal : WayToGraspStand(pose, goal));
        return Done();
      }
      Emit(StopBase());
      gs.backing_out = false;
      if (!arrived) {
        // Blocked on the way, which is the stand's way too: as if blocked short of it. Slow:
        // on to the stand without the look.
        gs.lookout_blocked = stuck;
        EnterPhase(P::kToStand);
        return Done();
      }
      EnterPhase(P::kLookout);
      return Ask(PerceptionRequest::kTrackObject);
    }
    case P::kLookout:  // the answer (ObjectTracked) moves on
      Emit(StopBase());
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

}  // namespace youbot::engine::machine
