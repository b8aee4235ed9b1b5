// Steps 0 (start), 1 and 7 (find the object, find the release surface: turn on the spot).
#include "../machine.hpp"

namespace youbot::engine::machine {

core::Expected<TaskTransition> Machine::Start(const CycleMeasured& e) {
  Emit(StopBase());
  if (ArmAt(config_.camera_clear_q) && e.time - s().phase_start > 0.3) EnterStep(TaskStep::kFindObject);
  return Done();
}

core::Expected<TaskTransition> Machine::Search(const CycleMeasured& e, PerceptionRequest look,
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

}  // namespace youbot::engine::machine
