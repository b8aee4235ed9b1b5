#pragma once
#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/robot_backend.hpp"

namespace youbot::server {

/// Safety and pacing of the control loop. Teleop expiry: a base command lives its own validity
/// (`ttl` of the command, default `teleop_ttl`, at most `teleop_max_ttl` [s]); then the loop ramps
/// the set-point down at `teleop_max_deceleration` and the base brakes. With teleop speeds bounded
/// by `teleop_max_speed` a default command leaves the base at rest within 0.5 s of it, a 0.5 s
/// one within 0.5 s of its deadline (measured in tests/server/runtime).
struct ControlLoopConfig {
  double period = 0.02;            ///< [s] of robot time per cycle (50 Hz)
  double teleop_ttl = 0.15;        ///< [s] a base velocity command holds this long (robot or wall time, whichever first)
  double teleop_max_ttl = 0.5;     ///< [s] the longest validity a command may ask for (above → kInvalidArgument)
  double teleop_max_speed = 0.3;   ///< [m/s] |(vx, vy)| allowed by teleop (requests above → 422)
  double teleop_max_yaw_rate = 1.0;    ///< [rad/s]
  double teleop_max_acceleration = 1.5;  ///< [m/s²] (and rad/s²) ramp of the set-point towards a faster one (the simulated base's drive limit)
  double teleop_max_deceleration = 3.0;  ///< [m/s²] ramp of the set-point when it slows or lapses (0.1 s from 0.3 m/s)
  double teleop_max_yaw_deceleration = 6.0;  ///< [rad/s²] the same for the yaw rate
  double lease_ttl = 2.0;          ///< [s] of wall time a control lease lasts without renewal
  double state_publish_period = 0.05;  ///< [s] wall time between state publications (20 Hz)
  double watchdog_stall = 0.25;    ///< [s] of wall time a cycle may take before the watchdog reports a stall
  /// > 0: the loop thread asks for SCHED_FIFO at this priority (a paced loop only: a free-running
  /// simulation would hold a core); without the privilege it stays as it is (said on stderr).
  int realtime_priority = 0;
};

/// The last engagement of the e-stop that latched it: from the request reaching the server to
/// the zero set-point applied to the robot.
struct EStopLatency {
  std::uint64_t count = 0;  ///< engagements measured so far
  double wall = 0;          ///< [s] wall time
  double robot = 0;         ///< [s] robot time (from the last state read before the request)
};

/// What the API and the stream show of the robot now.
struct RobotSnapshot {
  core::RobotState state;
  core::BaseTwist base_setpoint;   ///< the base twist the loop commanded last (B in B) [m/s, rad/s]
  double teleop_expires_in = 0;    ///< [s] of robot time the last teleop command still holds (0 = lapsed)
  bool estop = false;
  std::string mode = "starting";   ///< "idle" | "teleop" | "arm" | "task" | "estop" | "fault"
  std::string fault;               ///< last backend error message, "" if none
  std::uint64_t cycle = 0;
  std::uint64_t version = 0;       ///< changes whenever any other field does (a cache's key)
  double cycle_wall_seconds = 0;   ///< duration of the last cycle [s]
  double gripper_min = 0, gripper_max = 0;  ///< opening range [m]
  std::string lease_holder;        ///< client id holding the control lease ("" = none)
  EStopLatency estop_latency;
  std::uint64_t stalls = 0;        ///< cycles the watchdog saw run longer than watchdog_stall
  double last_stall_seconds = 0;   ///< [s] wall time of the longest cycle of the last stall
  std::string stall;               ///< what the loop was doing during a stall now ("" = none)
  /// Wall time between the starts of two cycles, counted by bucket since the loop started:
  /// period_counts[i] cycles took at most kPeriodBuckets[i] (the last one: more than all).
  static constexpr std::array<double, 14> kPeriodBuckets = {
      0.005, 0.01, 0.015, 0.019, 0.0205, 0.021, 0.022, 0.025, 0.03, 0.04, 0.06, 0.1, 0.25, 1.0};
  std::array<std::uint64_t, kPeriodBuckets.size() + 1> period_counts{};
  double period_max = 0;           ///< [s] longest period since the loop started
};

/// The one thread that talks to the hardware: each cycle it drains posted jobs, applies the
/// e-stop and the operators' set-points (with expiry, speed and acceleration bounds), lets one
/// period of robot time pass (backend.Spin), reads the state and publishes it. HTTP handlers
/// never touch the backend: they call these methods or RunOnLoop().
class ControlLoop {
 public:
  using StateObserver = std::function<void(const RobotSnapshot&)>;
  /// Called every cycle on the loop thread after the state was read (the task runner).
  using CycleHook = std::function<void(hw::RobotBackend&, const RobotSnapshot&)>;

  ControlLoop(hw::RobotBackend& backend, const engine::ArmModel& arm, double gripper_min,
              double gripper_max, ControlLoopConfig config = {});
  ~ControlLoop();

  void Start();
  /// Brings the robot to rest (zero base, arm held) and joins the thread.
  void Stop();

  RobotSnapshot Snapshot() const;
  /// The version of the snapshot now (RobotSnapshot::version), without copying it: a reader
  /// that keeps something made from a snapshot knows from this whether it is still current.
  std::uint64_t SnapshotVersion() const { return snapshot_version_.load(std::memory_order_acquire); }
  /// What the loop thread got: "SCHED_FIFO N", or "normal" (asked for none, or refused).
  std::string scheduling() const;
  void set_state_observer(StateObserver observer);
  void set_cycle_hook(CycleHook hook);

  /// Teleop twist of B in B, obeyed for `ttl` [s] (robot or wall time, whichever ends first;
  /// ≤ 0 = the config's teleop_ttl), then ramped down to rest. kBusy (condition "estop" /
  /// "lease_held" / "task_running") when refused; kInvalidArgument outside the teleop bounds or
  /// for a ttl above teleop_max_ttl (never silently clamped).
  core::Expected<void> Teleop(const core::BaseTwist& twist, const std::string& client, double ttl = 0);
  /// Arm joint position target q_u [rad] (within limits, else kJointLimit).
  core::Expected<void> MoveArm(const core::ArmVector& q, const std::string& client);
  /// Gripper opening [m] within [gripper_min, gripper_max], else kInvalidArgument.
  core::Expected<void> SetGripper(double opening, const std::string& client);

  /// Latches the e-stop and applies it on the calling thread at once (the backend's
  /// EmergencyStop is thread-safe); from then on every Send of the loop, its jobs and its hook is
  /// refused until ReleaseEStop. Tasks see it through Snapshot(). Idempotent, any role.
  /// `received`: when the request reached the server (for the latency figure).
  /// Returns true when it was already engaged.
  bool EngageEStop(std::chrono::steady_clock::time_point received = std::chrono::steady_clock::now());
  /// Releases the latch without resuming motion (set-points are cleared to "stay").
  /// Returns false when it was not engaged.
  bool ReleaseEStop();
  bool estop() const { return estop_.load(); }

  /// While true, operator commands get kBusy "task_running" (the task runner owns the robot).
  void set_task_active(bool active) { task_active_ = active; }
  /// While set, a cycle lets no robot time pass (Spin(0)): the task runner holds a free-running
  /// simulation back to what its thinking has cost so far (faithful time). Never on a robot.
  void set_hold_world(bool hold) { hold_world_ = hold; }

  /// Runs `job` on the loop thread between two cycles and returns its result; kHardwareFault
  /// when the loop is not running or did not get to it within `timeout`.
  template <typename T>
  core::Expected<T> RunOnLoop(std::function<core::Expected<T>(hw::RobotBackend&)> job,
                              std::chrono::milliseconds timeout = std::chrono::milliseconds(10000));

  const ControlLoopConfig& config() const { return config_; }

  /// The latest camera frame, read on the calling thread (the backends guard their camera with
  /// their own lock), so a camera request never waits for a long cycle of the loop.
  core::Expected<core::RgbdFrame> ReadCamera();

 private:
  void Run();
  void Cycle();
  void Watch();
  template <typename F>
  void Guarded(const char* what, F&& f);  // runs f; an exception becomes a logged fault

  /// What jobs and the hook see of the backend: Send is refused while the e-stop is latched,
  /// under the same lock that latches it, so nothing moves the robot after an e-stop.
  class GuardedBackend final : public hw::RobotBackend {
   public:
    explicit GuardedBackend(ControlLoop& loop) : loop_(loop) {}
    std::string name() const override { return loop_.backend_.name(); }
    core::Expected<void> Spin(double dt) override { return loop_.backend_.Spin(dt); }
    core::Expected<core::RobotState> ReadState() override { return loop_.backend_.ReadState(); }
    core::Expected<void> Send(const core::RobotCommand& command) override;
    core::Expected<core::RgbdFrame> ReadCamera() override { return loop_.backend_.ReadCamera(); }
    core::Expected<std::vector<core::ProximityReading>> ReadProximity() override {
      return loop_.backend_.ReadProximity();
    }
    void EmergencyStop() noexcept override { loop_.backend_.EmergencyStop(); }
    double base_command_timeout() const override { return loop_.backend_.base_command_timeout(); }

   private:
    ControlLoop& loop_;
  };
  bool Post(std::function<void(hw::RobotBackend&)> job);
  core::Expected<void> TakeLease(const std::string& client);

  hw::RobotBackend& backend_;
  GuardedBackend guarded_{*this};
  const engine::ArmModel& arm_;
  ControlLoopConfig config_;
  double gripper_min_, gripper_max_;

  std::thread thread_;
  std::thread watchdog_;
  std::atomic<bool> running_{false};
  std::mutex send_mutex_;  // held while latching the e-stop and around every Send
  std::mutex watch_mutex_;
  std::condition_variable watch_cv_;
  std::atomic<std::int64_t> cycle_started_ns_{0};  // steady clock of the running cycle's start, 0 = between
  std::atomic<const char*> phase_{"idle"};         // what the cycle is doing (for the watchdog)
  std::atomic<bool> estop_{false};
  std::atomic<bool> task_active_{false};
  std::atomic<bool> hold_world_{false};

  mutable std::mutex mutex_;  // guards everything below
  std::deque<std::function<void(hw::RobotBackend&)>> jobs_;
  RobotSnapshot snapshot_;
  std::atomic<std::uint64_t> snapshot_version_{0};
  void TouchSnapshot() { snapshot_.version = snapshot_version_.fetch_add(1, std::memory_order_acq_rel) + 1; }  // under mutex_
  StateObserver observer_;
  CycleHook hook_;
  // Operator set-points.
  core::BaseTwist teleop_target_;
  double teleop_robot_time_ = -1e9;  // robot time of the last teleop command [s]
  double teleop_command_ttl_ = 0.15;  // [s] validity of the last teleop command
  std::chrono::steady_clock::time_point teleop_wall_;
  std::optional<core::ArmVector> arm_target_;
  std::optional<double> gripper_target_;
  bool arm_sent_ = true, gripper_sent_ = true;
  bool clear_stop_ = false;  // after a release: one "stay" command re-enables the drives
  std::string lease_holder_;
  std::chrono::steady_clock::time_point lease_expiry_;
  // Loop-thread state.
  core::BaseTwist base_sent_;
  bool estop_applied_ = false;
  std::string caught_;  // guarded by mutex_: the last exception caught in this cycle
  std::chrono::steady_clock::time_point last_publish_;
  std::chrono::steady_clock::time_point last_cycle_start_{};  // loop thread
  std::atomic<int> fifo_priority_{0};  // granted SCHED_FIFO priority, 0 = normal
};

template <typename T>
core::Expected<T> ControlLoop::RunOnLoop(std::function<core::Expected<T>(hw::RobotBackend&)> job,
                                         std::chrono::milliseconds timeout) {
  auto promise = std::make_shared<std::promise<core::Expected<T>>>();
  std::future<core::Expected<T>> result = promise->get_future();
  if (!Post([job = std::move(job), promise](hw::RobotBackend& backend) {
        try {
          promise->set_value(job(backend));
        } catch (const std::exception& e) {  // a job never takes the loop down: it answers an error
          promise->set_value(core::MakeError(core::ErrorCode::kInternal, std::string("the job failed: ") + e.what()));
        } catch (...) {
          promise->set_value(core::MakeError(core::ErrorCode::kInternal, "the job failed"));
        }
      })) {
    return core::MakeError(core::ErrorCode::kHardwareFault, "the control loop is not running");
  }
  if (result.wait_for(timeout) != std::future_status::ready) {
    return core::MakeError(core::ErrorCode::kHardwareFault, "the control loop did not answer in time");
  }
  return result.get();
}

}  // namespace youbot::server
