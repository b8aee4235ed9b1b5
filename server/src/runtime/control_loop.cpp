#include "youbot/server/runtime/control_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>

#include <nlohmann/json.hpp>
#include <pthread.h>
#include <sched.h>

namespace youbot::server {

using core::ErrorCode;
using core::MakeError;
using Clock = std::chrono::steady_clock;

ControlLoop::ControlLoop(hw::RobotBackend& backend, const engine::ArmModel& arm, double gripper_min,
                         double gripper_max, ControlLoopConfig config)
    : backend_(backend), arm_(arm), config_(config), gripper_min_(gripper_min), gripper_max_(gripper_max) {
  snapshot_.gripper_min = gripper_min;
  snapshot_.gripper_max = gripper_max;
}

ControlLoop::~ControlLoop() { Stop(); }

void ControlLoop::Start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { Run(); });
  watchdog_ = std::thread([this] { Watch(); });
}

void ControlLoop::Stop() {
  if (!running_.exchange(false)) return;
  thread_.join();
  {
    std::lock_guard<std::mutex> lock(watch_mutex_);
    watch_cv_.notify_all();
  }
  watchdog_.join();
  // Leave the robot at rest: zero base, arm held where it is.
  core::RobotCommand stop;
  stop.has_base = true;
  if (!estop_) {
    const auto state = backend_.ReadState();
    if (state) {
      stop.arm_mode = core::ArmMode::kPosition;
      stop.arm = state->q;
    }
    (void)guarded_.Send(stop);
  }
  std::deque<std::function<void(hw::RobotBackend&)>> late;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    late.swap(jobs_);
  }
  for (auto& job : late) Guarded("job", [&] { job(guarded_); });  // answer late jobs rather than leave them hanging
}

RobotSnapshot ControlLoop::Snapshot() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return snapshot_;
}

void ControlLoop::set_state_observer(StateObserver observer) {
  std::lock_guard<std::mutex> lock(mutex_);
  observer_ = std::move(observer);
}

void ControlLoop::set_cycle_hook(CycleHook hook) {
  std::lock_guard<std::mutex> lock(mutex_);
  hook_ = std::move(hook);
}

bool ControlLoop::Post(std::function<void(hw::RobotBackend&)> job) {
  if (!running_) return false;
  std::lock_guard<std::mutex> lock(mutex_);
  jobs_.push_back(std::move(job));
  return true;
}

core::Expected<void> ControlLoop::TakeLease(const std::string& client) {  // mutex_ held
  if (estop_) return MakeError(ErrorCode::kBusy, "the emergency stop is engaged; release it first", core::Condition::kEStop);
  if (task_active_) {
    return MakeError(ErrorCode::kBusy, "a task is running; cancel it to take direct control", "task_running");
  }
  const auto now = Clock::now();
  if (!lease_holder_.empty() && lease_holder_ != client && now < lease_expiry_) {
    return MakeError(ErrorCode::kBusy,
                     "another client holds the control lease for " +
                         std::to_string(std::chrono::duration<double>(lease_expiry_ - now).count()) + " s more",
                     "lease_held");
  }
  lease_holder_ = client;
  lease_expiry_ = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config_.lease_ttl));
  return {};
}

core::Expected<void> ControlLoop::Teleop(const core::BaseTwist& t, const std::string& client, double ttl) {
  if (!std::isfinite(t.vx) || !std::isfinite(t.vy) || !std::isfinite(t.wz)) {
    return MakeError(ErrorCode::kInvalidArgument, "velocities must be finite");
  }
  if (!std::isfinite(ttl) || ttl > config_.teleop_max_ttl + 1e-12) {
    return MakeError(ErrorCode::kInvalidArgument, "ttl = " + std::to_string(ttl) + " s exceeds the longest validity " +
                                                      std::to_string(config_.teleop_max_ttl) + " s");
  }
  if (ttl <= 0) ttl = config_.teleop_ttl;
  if (std::hypot(t.vx, t.vy) > config_.teleop_max_speed + 1e-12) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "|(vx, vy)| = " + std::to_string(std::hypot(t.vx, t.vy)) + " m/s exceeds the teleop limit " +
                         std::to_string(config_.teleop_max_speed) + " m/s");
  }
  if (std::abs(t.wz) > config_.teleop_max_yaw_rate + 1e-12) {
    return MakeError(ErrorCode::kInvalidArgument, "|wz| exceeds the teleop limit " +
                                                      std::to_string(config_.teleop_max_yaw_rate) + " rad/s");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto ok = TakeLease(client); !ok) return ok;
  teleop_target_ = t;
  teleop_robot_time_ = snapshot_.state.time;
  teleop_wall_ = Clock::now();
  teleop_command_ttl_ = ttl;
  return {};
}

core::Expected<void> ControlLoop::MoveArm(const core::ArmVector& q, const std::string& client) {
  if (!q.allFinite()) return MakeError(ErrorCode::kInvalidArgument, "joints must be finite");
  for (int i = 0; i < core::kNumArmJoints; ++i) {
    if (q[i] < arm_.q_min[i] || q[i] > arm_.q_max[i]) {
      return MakeError(ErrorCode::kJointLimit,
                       "joint " + std::to_string(i + 1) + " = " + std::to_string(q[i]) + " rad is outside [" +
                           std::to_string(arm_.q_min[i]) + ", " + std::to_string(arm_.q_max[i]) + "] rad",
                       "joint_limit");
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto ok = TakeLease(client); !ok) return ok;
  arm_target_ = q;
  arm_sent_ = false;
  return {};
}

core::Expected<void> ControlLoop::SetGripper(double opening, const std::string& client) {
  if (!std::isfinite(opening) || opening < gripper_min_ - 1e-12 || opening > gripper_max_ + 1e-12) {
    return MakeError(ErrorCode::kInvalidArgument, "opening must be within [" + std::to_string(gripper_min_) + ", " +
                                                      std::to_string(gripper_max_) + "] m");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto ok = TakeLease(client); !ok) return ok;
  gripper_target_ = opening;
  gripper_sent_ = false;
  return {};
}

core::Expected<void> ControlLoop::GuardedBackend::Send(const core::RobotCommand& command) {
  std::lock_guard<std::mutex> lock(loop_.send_mutex_);
  if (loop_.estop_) return MakeError(ErrorCode::kBusy, "the emergency stop is engaged", core::Condition::kEStop);
  return loop_.backend_.Send(command);
}

bool ControlLoop::EngageEStop(Clock::time_point received) {
  double robot_before;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    robot_before = snapshot_.state.time;
  }
  bool was;
  double robot_after = robot_before;
  {
    // From here no Send gets through, and the stop is applied now, not at the next cycle.
    std::lock_guard<std::mutex> lock(send_mutex_);
    was = estop_.exchange(true);
    backend_.EmergencyStop();
    if (!was) {
      if (const auto st = backend_.ReadState(); st) robot_after = st->time;
    }
  }
  const auto applied = Clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  teleop_target_ = {};
  teleop_robot_time_ = -1e9;
  arm_target_.reset();
  gripper_target_.reset();
  if (!was) {
    snapshot_.estop_latency.count++;
    snapshot_.estop_latency.wall = std::chrono::duration<double>(applied - received).count();
    snapshot_.estop_latency.robot = std::max(0.0, robot_after - robot_before);
    snapshot_.estop = true;
    TouchSnapshot();
  }
  return was;
}

core::Expected<core::RgbdFrame> ControlLoop::ReadCamera() {
  try {
    return backend_.ReadCamera();
  } catch (const std::exception& e) {
    return MakeError(ErrorCode::kHardwareFault, std::string("camera: ") + e.what());
  }
}

bool ControlLoop::ReleaseEStop() {
  std::lock_guard<std::mutex> send_lock(send_mutex_);
  std::lock_guard<std::mutex> lock(mutex_);
  if (!estop_) return false;
  teleop_target_ = {};
  teleop_robot_time_ = -1e9;
  arm_target_.reset();
  gripper_target_.reset();
  clear_stop_ = true;
  estop_ = false;
  // Shown at once (the next cycle fills in the rest): a client that released the e-stop and
  // reads the robot must not see it still engaged.
  snapshot_.estop = false;
  if (snapshot_.mode == "estop") snapshot_.mode = "idle";
  TouchSnapshot();
  return true;
}

std::string ControlLoop::scheduling() const {
  const int p = fifo_priority_;
  return p > 0 ? "SCHED_FIFO " + std::to_string(p) : "normal";
}

void ControlLoop::Run() {
  if (config_.realtime_priority > 0) {
    // A robot's control loop must not wait behind the planner, the HTTP threads or another
    // process on a loaded computer.
    sched_param param{};
    param.sched_priority = config_.realtime_priority;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    if (err == 0) {
      fifo_priority_ = config_.realtime_priority;
    } else {
      std::cerr << nlohmann::json{{"level", "warn"},
                                  {"msg", "control loop: SCHED_FIFO refused, normal scheduling"},
                                  {"error", std::strerror(err)}}
                       .dump()
                << std::endl;
    }
  }
  last_publish_ = Clock::now() - std::chrono::seconds(1);
  while (running_) Cycle();
}

template <typename F>
void ControlLoop::Guarded(const char* what, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    std::cerr << nlohmann::json{{"level", "error"}, {"msg", "control loop caught an exception"}, {"in", what},
                                {"what", e.what()}}
                     .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)
              << std::endl;
    std::lock_guard<std::mutex> lock(mutex_);
    caught_ = std::string(what) + ": " + e.what();
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    caught_ = std::string(what) + ": unknown exception";
  }
}

void ControlLoop::Watch() {
  std::uint64_t reported_for = 0;  // start time of the cycle already reported
  std::unique_lock<std::mutex> lock(watch_mutex_);
  while (running_) {
    watch_cv_.wait_for(lock, std::chrono::milliseconds(10));
    const std::int64_t started = cycle_started_ns_;
    if (started == 0) continue;
    const double age = std::chrono::duration<double>(Clock::now().time_since_epoch()).count() - started * 1e-9;
    if (age < config_.watchdog_stall || static_cast<std::uint64_t>(started) == reported_for) continue;
    reported_for = static_cast<std::uint64_t>(started);
    const std::string phase = phase_.load();
    StateObserver observer;
    RobotSnapshot snap;
    {
      std::lock_guard<std::mutex> state_lock(mutex_);
      if (cycle_started_ns_ != started) continue;  // it ended meanwhile
      snapshot_.stalls++;
      snapshot_.stall = phase;
      snapshot_.mode = "fault";
      snapshot_.fault = "the control loop has not completed a cycle for " + std::to_string(age) + " s (in " + phase + ")";
      TouchSnapshot();
      snap = snapshot_;
      observer = observer_;
    }
    std::cerr << nlohmann::json{{"level", "error"}, {"msg", "control loop stalled"}, {"in", phase}, {"seconds", age}}
                     .dump()
              << std::endl;
    if (observer) observer(snap);  // the stream shows the fault while the loop is stuck
  }
}

void ControlLoop::Cycle() {
  const auto start = Clock::now();
  cycle_started_ns_ = std::chrono::duration_cast<std::chrono::nanoseconds>(start.time_since_epoch()).count();
  std::deque<std::function<void(hw::RobotBackend&)>> jobs;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs.swap(jobs_);
  }
  phase_ = "job";
  for (auto& job : jobs) Guarded("job", [&] { job(guarded_); });

  // 1. E-stop first: it beats every set-point and every job (a job may have rebuilt the world).
  phase_ = "commands";
  if (estop_) {
    if (!estop_applied_ || !jobs.empty()) {
      backend_.EmergencyStop();
      estop_applied_ = true;
      base_sent_ = {};
    }
  } else {
    estop_applied_ = false;
    core::RobotCommand cmd;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const double now_robot = snapshot_.state.time;
      const double wall_age = std::chrono::duration<double>(start - teleop_wall_).count();
      const double ttl = teleop_command_ttl_;
      const bool fresh = now_robot - teleop_robot_time_ < ttl && wall_age < ttl;
      const core::BaseTwist target = fresh ? teleop_target_ : core::BaseTwist{};
      // Towards a faster set-point with the acceleration bound, towards a slower one (a lapsed
      // command: zero) with the deceleration bound: the base brakes smoothly, never by a step.
      const double up = config_.teleop_max_acceleration * config_.period;
      auto ramp = [&](double sent, double want, double down) {
        if (std::abs(want) < std::abs(sent) && want * sent >= 0) {
          return sent + std::clamp(want - sent, -down, down);
        }
        if (want * sent < 0) {  // reversing: slow down to zero first
          return sent + std::clamp(-sent, -down, down);
        }
        return sent + std::clamp(want - sent, -up, up);
      };
      const double down = config_.teleop_max_deceleration * config_.period;
      const double down_yaw = config_.teleop_max_yaw_deceleration * config_.period;
      core::BaseTwist next{ramp(base_sent_.vx, target.vx, down), ramp(base_sent_.vy, target.vy, down),
                           ramp(base_sent_.wz, target.wz, down_yaw)};
      if (!task_active_ || clear_stop_) {
        const bool changed = next.vx != base_sent_.vx || next.vy != base_sent_.vy || next.wz != base_sent_.wz;
        if (changed || fresh || clear_stop_) {
          cmd.has_base = true;
          cmd.base = next;
          base_sent_ = next;
        }
      }
      if (clear_stop_) {  // re-enable the drives holding still
        cmd.arm_mode = core::ArmMode::kPosition;
        cmd.arm = snapshot_.state.q;
        clear_stop_ = false;
      }
      if (arm_target_ && !arm_sent_) {
        cmd.arm_mode = core::ArmMode::kPosition;
        cmd.arm = *arm_target_;
        arm_sent_ = true;
      }
      if (gripper_target_ && !gripper_sent_) {
        cmd.has_gripper = true;
        cmd.gripper_opening = *gripper_target_;
        gripper_sent_ = true;
      }
    }
    if (cmd.has_base || cmd.has_gripper || cmd.arm_mode != core::ArmMode::kNone) {
      if (auto ok = guarded_.Send(cmd); !ok && !ok.error().Is(core::Condition::kEStop)) {
        std::lock_guard<std::mutex> lock(mutex_);
        snapshot_.fault = ok.error().message;
        TouchSnapshot();
      }
    }
  }

  // 2. Let one period pass, then measure.
  phase_ = "spin";
  std::string fault;
  core::Expected<core::RobotState> state = core::MakeError(ErrorCode::kHardwareFault, "no state read");
  Guarded("spin", [&] {
    if (auto ok = backend_.Spin(hold_world_ ? 0.0 : config_.period); !ok) fault = ok.error().message;
    state = backend_.ReadState();
    if (!state) fault = state.error().message;
  });

  StateObserver observer;
  CycleHook hook;
  RobotSnapshot snap;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (state) snapshot_.state = *state;
    if (fault.empty() && !caught_.empty()) fault = "the control loop caught an exception in " + caught_;
    caught_.clear();
    snapshot_.fault = fault;
    snapshot_.estop = estop_;
    snapshot_.cycle++;
    snapshot_.cycle_wall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (last_cycle_start_ != Clock::time_point{}) {
      const double period = std::chrono::duration<double>(start - last_cycle_start_).count();
      const auto& b = RobotSnapshot::kPeriodBuckets;
      snapshot_.period_counts[static_cast<std::size_t>(
          std::lower_bound(b.begin(), b.end(), period) - b.begin())]++;
      snapshot_.period_max = std::max(snapshot_.period_max, period);
    }
    last_cycle_start_ = start;
    const bool teleop_live = snapshot_.state.time - teleop_robot_time_ < teleop_command_ttl_;
    snapshot_.teleop_expires_in = std::max(0.0, teleop_robot_time_ + teleop_command_ttl_ - snapshot_.state.time);
    snapshot_.base_setpoint = base_sent_;
    const bool lease_live = !lease_holder_.empty() && Clock::now() < lease_expiry_;
    snapshot_.lease_holder = lease_live ? lease_holder_ : "";
    snapshot_.mode = !fault.empty() || (state && state->fault) ? "fault"
                     : estop_                                  ? "estop"
                     : task_active_                            ? "task"
                     : teleop_live                             ? "teleop"
                     : lease_live                              ? "direct"
                                                               : "idle";
    TouchSnapshot();
    snap = snapshot_;
    hook = hook_;
    if (Clock::now() - last_publish_ >= std::chrono::duration<double>(config_.state_publish_period)) {
      observer = observer_;
      last_publish_ = Clock::now();
    }
  }
  phase_ = "task";
  if (hook) Guarded("task", [&] { hook(guarded_, snap); });
  phase_ = "publish";
  if (observer) Guarded("publish", [&] { observer(snap); });
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!snapshot_.stall.empty()) {  // the watchdog reported this cycle: keep how long it took
      snapshot_.last_stall_seconds = std::chrono::duration<double>(Clock::now() - start).count();
      snapshot_.stall.clear();
      TouchSnapshot();
    }
    cycle_started_ns_ = 0;  // under the lock: the watchdog cannot report a cycle that just ended
  }
  phase_ = "idle";
}

}  // namespace youbot::server
