// Steps 4, 5, 10 and 11: the robot stands while an answer is computed (grasp synthesis,
// tracking, placing, the place plan); their answers.
#include "../machine.hpp"

namespace youbot::engine::machine {

core::Expected<TaskTransition> Machine::Ask(PerceptionRequest request) {
  Emit(StopBase());
  s().awaiting = true;
  out_.request = request;
  return Done();
}

core::Expected<TaskTransition> Machine::operator()(const GraspsSynthesised& e) {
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
      ", opening " + Fmt(e.plan.opening) + " m" + (e.message.empty() ? "" : "; " + e.message));
  EnterStep(TaskStep::kPlanGrasp);
  return Done();
}

// The grasp moved with the object as registration found it, and its stand with it.
void Machine::CorrectGrasp(const Eigen::Isometry3d& X_motion) {
  GraspPlan& g = s().grasp;
  g.X_WE = X_motion * g.X_WE;
  g.X_WE_pregrasp = X_motion * g.X_WE_pregrasp;
  IkOptions options;
  options.limit_margin = 0.02;
  if (auto c = SolveWholeBodyIk(config_.arm, g.X_WE, g.redundancy, options)) g.base = c->base;
  s().p_WTarget = X_motion * s().p_WTarget;
}

core::Expected<TaskTransition> Machine::operator()(const ObjectTracked& e) {
  const auto* gs = std::get_if<GraspState>(&s().in_step);
  const bool lookout = s().step == TaskStep::kGrasp && gs != nullptr && gs->phase == GraspPhase::kLookout;
  if (!s().awaiting || (s().step != TaskStep::kPlanGrasp && !lookout)) return Busy("no tracking was requested");
  s().awaiting = false;
  if (lookout) {
    // Step 6's look from the lookout: the odometry drifted on the way; the rest is short.
    if (e.ok) {
      // Everything of the plan moves with the object, the stand too (it was chosen, and maybe
      // moved for the pre-grasp or an overhang, relative to it): the planar motion applied.
      GraspPlan& g = s().grasp;
      const Eigen::Vector3d p = g.X_WE.translation();
      g.X_WE = e.X_motion * g.X_WE;
      g.X_WE_pregrasp = e.X_motion * g.X_WE_pregrasp;
      const Eigen::Vector3d b = e.X_motion * Eigen::Vector3d(g.base.x, g.base.y, 0);
      const Eigen::Vector3d heading = e.X_motion.linear() * Eigen::Vector3d(std::cos(g.base.yaw), std::sin(g.base.yaw), 0);
      g.base = {b.x(), b.y(), std::atan2(heading.y(), heading.x())};
      g.out = (e.X_motion.linear() * Eigen::Vector3d(g.out.x(), g.out.y(), 0)).head<2>();
      s().p_WTarget = e.X_motion * s().p_WTarget;
      Say("object tracked again from the lookout: the grasp moves " + Fmt((g.X_WE.translation() - p).norm()) + " m");
    } else {
      Say("object not tracked from the lookout: grasp kept");
    }
    EnterPhase(GraspPhase::kToStand);
    return Done();
  }
  if (e.ok) {
    const Eigen::Vector3d p = s().grasp.X_WE.translation();
    CorrectGrasp(e.X_motion);
    s().tracking_correction = (s().grasp.X_WE.translation() - p).norm();  // at the grasp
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

core::Expected<TaskTransition> Machine::operator()(const PlacingSolved& e) {
  if (!s().awaiting || s().step != TaskStep::kPlacing) return Busy("no placing was requested");
  s().awaiting = false;
  if (!e.ok && s().setting_down) {
    return Fail(ErrorCode::kUnreachable, s().setdown_reason + "; no spot of floor to set it down on: " + e.message);
  }
  if (!e.ok) return Fail(e.reason, e.message);
  s().place.X_WE = e.X_WE;
  s().place.X_WO = e.X_WO;
  Say(std::string(s().setting_down ? "setting down on the floor at (" : "placing pose at (") +
      Fmt(e.X_WO.translation().x()) + ", " +
      Fmt(e.X_WO.translation().y()) + ", " + Fmt(e.X_WO.translation().z()) + ") m");
  EnterStep(TaskStep::kPlanPlace);
  return Done();
}

core::Expected<TaskTransition> Machine::operator()(const PlaceMotionPlanned& e) {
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

}  // namespace youbot::engine::machine
