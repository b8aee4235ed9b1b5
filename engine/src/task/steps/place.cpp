// Step 12: lower, release, retreat, back away and check; place attempts from another side.
#include "../machine.hpp"

namespace youbot::engine::machine {

// A place the arm cannot make from this side of the surface (step 11's plan, or step 12 before
// the release): with the object still held, approach the surface again, the approach goal
// turned round it (+0.8 rad, then −0.8), and view, solve and plan from there — up to
// max_place_attempts in all. `arm_down`: the arm is on its way down to the release; it backs
// up to the pre-place set-point first.
// When no side lets go of it, the grasp is the wrong one for this surface (a grasp from above
// holds a tall object no higher than about 0.23 m: it cannot let go on a high table): the object
// is set down on the floor near the surface (steps 10–12 with the floor as the surface) and
// grasped again, the surface now known, so that step 4 prefers the grasps that let go on it —
// max_setdowns times; a set-down that fails ends the task.
core::Expected<TaskTransition> Machine::RetryPlace(const std::string& why, bool arm_down) {
  ++s().place_attempt;
  if (s().setting_down) {
    return Fail(ErrorCode::kUnreachable, s().setdown_reason + "; setting it down on the floor failed too: " + why);
  }
  if (s().place_attempt >= config_.max_place_attempts) {
    const std::string reason = why + " (" + std::to_string(s().place_attempt) + " place attempts)";
    if (s().setdowns >= config_.max_setdowns) return Fail(ErrorCode::kUnreachable, reason);
    ++s().setdowns;
    s().setting_down = true;
    s().setdown_reason = reason;
    Say(reason + ": setting the object down on the floor, to grasp it again in a way that lets go "
                 "on the surface");
  } else {
    Say(why + ": approaching the surface from another side (place attempt " +
        std::to_string(s().place_attempt + 1) + ")");
  }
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

void Machine::ApproachAgain() {
  if (s().setting_down) {  // from where it stands: step 10 picks a spot of floor near it
    EnterStep(TaskStep::kPlacing);
    return;
  }
  if (s().place_attempt == 1) {  // the turns are counted from the first side
    const Eigen::Vector2d d(s().pose.x - s().p_WNearest.x(), s().pose.y - s().p_WNearest.y());
    s().place_side = std::atan2(d.y(), d.x());
  }
  EnterStep(TaskStep::kApproachReleaseSurface);
  ApproachState& a = In<ApproachState>();
  a.side = s().place_side;
  a.turns = s().place_attempt % 2 ? 3 : 4;  // +0.8 rad, −0.8 rad (Approach)
}

core::Expected<TaskTransition> Machine::Place(const CycleMeasured& e) {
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
        // Blocked on the way (a chassis corner against the support while it turns in beside
        // it): from another side rather than pushing until the phase times out.
        if (BaseStuck(pose)) {
          const double yaw_off = std::abs(core::WrapAngle(pose.yaw - p.preplace_base.yaw));
          return RetryPlace("pre-place stand: the base is blocked " +
                                Fmt(Distance(pose, p.preplace_base)) + " m and " + Fmt(yaw_off) +
                                " rad short of it",
                            false);
        }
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
      // The fingers hold still in the world while they open: a base still settling after a
      // whole-robot lowering (the arm's joints held) carried them into the released can and
      // knocked it over. The arm is solved from where the base is, as along a segment.
      if (auto q = SolveArmSetpoint(config_.arm, pose, p.X_WE, config_.segment_limit_margin)) MoveArm(*q);
      if (in_phase < config_.gripper_settle) return Done();
      // Straight up (the plan checked the full height or 60 % / 35 % of it), or back out
      // horizontally when the plan came in so.
      StartLine(p.X_WE,
                p.X_WE_retreat ? *p.X_WE_retreat
                               : Rise(p.X_WE, config_.retreat_height, s().place.keepout),
                P::kRetreat);
      return Done();
    }
    case P::kRetreat: {
      // The object is let go: a retreat the arm cannot finish (a joint limit a few mrad off)
      // does not fail the task; the fingers slide out and the arm folds from there, and the
      // camera check after backing off tells whether it stayed put.
      bool done = false;
      auto r = Line(e, &done);
      if (r && !done) return r;
      if (!r) {
        Say("retreat stopped (" + r.error().message + "): sliding out from here");
        MoveArm(s().q);
      } else {
        out_ = std::move(*r);
      }
      if (p.X_WE_retreat) {  // backed out horizontally already
        MoveArm(config_.folded_q);
        EnterPhase(P::kFold);
        return Done();
      }
      // Out along the pads' plane (the gripper's x axis: no finger in the way), the side away
      // from the support, by the base with the arm held.
      Eigen::Vector2d side = p.X_WE.linear().col(0).head<2>();
      const Eigen::Vector2d to_robot(pose.x - p.X_WE.translation().x(), pose.y - p.X_WE.translation().y());
      side = side.norm() > 0.3 ? side.normalized() : to_robot.normalized();
      if (side.dot(to_robot) < 0) side = -side;
      ps.slide_goal = {pose.x + config_.slide_out * side.x(), pose.y + config_.slide_out * side.y(), pose.yaw};
      EnterPhase(P::kSlideOut);
      return Done();
    }
    case P::kSlideOut:
      if (!Arrived(pose, ps.slide_goal, 0.01, 0.03) && in_phase < 4.0) {
        DriveBase(pose, ps.slide_goal);
        return Done();
      }
      Emit(StopBase());
      MoveArm(config_.folded_q);
      EnterPhase(P::kFold);
      return Done();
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
        if (!BackAwayBlocked(e)) {
          DriveBase(pose, ps.backoff_goal);
          return Done();
        }
        Emit(StopBase());
        if (ps.restands < config_.verify_restands) {
          StandRoundThePlacedObject();
          return Done();
        }
        Say("the way back is blocked: looking from here, " +
            Fmt((Eigen::Vector2d(pose.x, pose.y) - p.X_WO.translation().head<2>()).norm()) +
            " m from the placed object");
      }
      return Ask(PerceptionRequest::kVerifyPlacement);  // is it where it was put?
  }
  return Busy("invalid place phase");
}

// Backing off to look (kBackAway) with nothing watching behind ran the chassis into a wall's
// end beside the table, short of the camera's near limit, and the check saw nothing in four
// looks. Blocked: a proximity ray hits within verify_block_distance of the chassis one step
// further on the way, and nearer it than now (the hits are kept for choosing another stand), or
// the base has come no 1 cm nearer the stand for verify_progress_time (something the rays miss).
bool Machine::BackAwayBlocked(const CycleMeasured& e) {
  PlaceState& ps = In<PlaceState>();
  const Pose2d& pose = e.state.odometry;
  const Eigen::Vector2d here(pose.x, pose.y);
  Eigen::Vector2d way(ps.backoff_goal.x - pose.x, ps.backoff_goal.y - pose.y);
  const double to_go = way.norm();
  if (to_go < 0.03) return false;  // there, turning to face it
  if (ps.best_time <= s().phase_start || to_go < ps.best_to_go - 0.01) {  // a new stand, or nearer
    ps.best_to_go = to_go;
    ps.best_time = e.time;
  } else if (e.time - ps.best_time > config_.verify_progress_time) {
    return true;
  }
  way /= to_go;
  const Pose2d ahead{pose.x + 0.05 * way.x(), pose.y + 0.05 * way.y(), pose.yaw};
  bool blocked = false;
  for (const RayPerception& r : e.rays) {
    if (!r.hit) continue;
    const Eigen::Vector2d h = r.p_WS + r.range * r.u_W;
    if ((h - here).dot(way) <= 0) continue;  // beside or behind the way (the support it leaves)
    if (r.range < 0.6 && ps.blockers.cols() < 32) {  // what stands that way, for the side
      ps.blockers.conservativeResize(2, ps.blockers.cols() + 1);
      ps.blockers.col(ps.blockers.cols() - 1) = h;
    }
    // Nearer one step on, and near: pressed against it already, a way that leaves it is free.
    const double gap = CalcFootprintGap(ahead, h);
    blocked = blocked || (gap < config_.verify_block_distance && gap < CalcFootprintGap(pose, h) - 0.001);
  }
  return blocked;
}

// A stand at the blocked one's distance from the placed object, turned round it by
// verify_restand_turn: first to the side farther from what blocked it, then to the other.
void Machine::StandRoundThePlacedObject() {
  PlaceState& ps = In<PlaceState>();
  const Eigen::Vector2d placed = s().place.X_WO.translation().head<2>();
  const Eigen::Vector2d goal(ps.backoff_goal.x, ps.backoff_goal.y);
  const double r = std::max((goal - placed).norm(), 0.3);
  const auto stand = [&](double bearing) {
    return Pose2d{placed.x() + r * std::cos(bearing), placed.y() + r * std::sin(bearing),
                  core::WrapAngle(bearing + core::kPi)};
  };
  if (ps.restands == 0) {
    ps.restand_bearing = std::atan2(goal.y() - placed.y(), goal.x() - placed.x());
    const auto nearest = [&](const Pose2d& x) {
      double d = std::numeric_limits<double>::infinity();
      for (Eigen::Index i = 0; i < ps.blockers.cols(); ++i) {
        d = std::min(d, (ps.blockers.col(i) - Eigen::Vector2d(x.x, x.y)).norm());
      }
      return d;
    };
    const double t = config_.verify_restand_turn;
    ps.restand_sign = nearest(stand(ps.restand_bearing - t)) > nearest(stand(ps.restand_bearing + t)) ? -1.0 : 1.0;
  }
  const double sign = ps.restands == 0 ? ps.restand_sign : -ps.restand_sign;
  ++ps.restands;
  ps.backoff_goal = stand(ps.restand_bearing + sign * config_.verify_restand_turn);
  Say("the way back is blocked: looking from " + Fmt(sign * config_.verify_restand_turn) +
      " rad round the placed object instead");
  EnterPhase(PlacePhase::kBackAway);
}

core::Expected<TaskTransition> Machine::operator()(const PlacementVerified& e) {
  if (!s().awaiting || s().step != TaskStep::kPlace) return Busy("no placement check was requested");
  s().awaiting = false;
  if (e.seen && s().setting_down) {
    // Set down (a ball may have rolled on: wherever it is seen): grasp it again from where it
    // is now; the surface is remembered, so step 4 prefers grasps that let go on it.
    if (e.fell_over) {
      return Fail(ErrorCode::kGraspFailed, s().setdown_reason + "; set down on the floor to grasp it "
                                           "again, it fell over: " + e.message);
    }
    s().setting_down = false;
    s().place_attempt = 0;
    s().attempt = 0;
    s().target_known = true;
    s().p_WTarget = e.p_WCentroid;
    s().p_WNearest = e.p_WCentroid;
    Say("set down on the floor at (" + Fmt(e.p_WCentroid.x()) + ", " + Fmt(e.p_WCentroid.y()) +
        ") m (" + e.message + "): grasping it again");
    EnterStep(TaskStep::kApproachObject);
    return Done();
  }
  if (e.seen && !e.on_surface) {
    return Fail(ErrorCode::kGraspFailed, "released, but the object is not on the release "
                                             "surface: " + e.message);
  }
  if (e.seen && e.fell_over) {
    return Fail(ErrorCode::kGraspFailed, "released, but the object fell over on the release "
                                             "surface: " + e.message);
  }
  PlaceState& ps = In<PlaceState>();
  if (!e.seen) {
    // Not seen is not success: look again from farther back, then turned either way (it may
    // have rolled or fallen out of view), always facing the placing pose first.
    ++ps.verify_look;
    if (ps.verify_look >= config_.verify_looks) {
      const std::string where = s().setting_down ? "set down on the floor, but the camera did not see "
                                                   "it there again"
                                                 : "released, but the camera saw the object neither on "
                                                   "the release surface nor near it";
      return Fail(ErrorCode::kGraspFailed, where + " in " + std::to_string(ps.verify_look) +
                                               " looks (it may have rolled or fallen out of view)");
    }
    const Eigen::Vector2d placed = s().place.X_WO.translation().head<2>();
    const Eigen::Vector2d here(s().pose.x, s().pose.y);
    Eigen::Vector2d away = here - placed;
    if (away.norm() < 1e-6) away = -Eigen::Vector2d(std::cos(s().pose.yaw), std::sin(s().pose.yaw));
    // Cut off by the view's upper edge (too far back for its height): nearer, not farther.
    const double distance =
        e.cut_off ? std::max(config_.verify_near, away.norm() - config_.verify_backoff)
                  : away.norm() + (ps.verify_look == 1 ? config_.verify_backoff : 0.0);
    away.normalize();
    const double turn = e.cut_off ? 0.0
                        : ps.verify_look == 2 ? config_.verify_turn
                        : ps.verify_look == 3 ? -config_.verify_turn
                                              : 0.0;
    const Eigen::Vector2d stand = placed + distance * away;
    ps.backoff_goal = {stand.x(), stand.y(), core::WrapAngle(std::atan2(-away.y(), -away.x()) + turn)};
    ps.restands = 0;
    Say(std::string(e.cut_off ? e.message + ": looking again from nearer ("
                              : "the placed object is not in view: looking again (") +
        std::to_string(ps.verify_look + 1) + " of " + std::to_string(config_.verify_looks) + ")");
    EnterPhase(PlacePhase::kBackAway);
    return Done();
  }
  Close();
  s().step_start = s().time;  // closed: no double counting
  s().outcome = TaskOutcome::kSucceeded;
  s().message = "object placed";
  Say("object placed, seen on the surface (" + e.message + "); arm folded");
  return Done();
}

}  // namespace youbot::engine::machine
