// The control loop's safety behaviour measured on the Simbody simulation (robot time).
#include "youbot/server/runtime/control_loop.hpp"

#include <chrono>
#include <cmath>
#include <future>
#include <stdexcept>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "youbot/hw/sim_backend.hpp"

namespace youbot::server {
namespace {

struct Sample {
  double time;
  double speed;  // |base velocity| [m/s]
  bool estop;
  double setpoint = 0;  // |(vx, vy)| of the set-point the loop commanded [m/s]
};

class ControlLoopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    hw::SimConfig config;
    config.speed = SimSpeed();
    sim_ = std::make_unique<hw::SimBackend>(config);
    loop_ = std::make_unique<ControlLoop>(*sim_, arm_, 0.02, 0.043);
    loop_->set_cycle_hook([this](hw::RobotBackend&, const RobotSnapshot& s) {
      std::lock_guard<std::mutex> lock(mutex_);
      samples_.push_back({s.state.time, std::hypot(s.state.base_velocity.vx, s.state.base_velocity.vy), s.estop,
                          std::hypot(s.base_setpoint.vx, s.base_setpoint.vy)});
    });
    loop_->Start();
  }
  void TearDown() override { loop_->Stop(); }
  virtual double SimSpeed() const { return 0; }  // as fast as possible

  double Now() const { return loop_->Snapshot().state.time; }
  // Until `done` holds (a minute of wall time is a hang guard, not a bound).
  template <class Pred>
  void WaitFor(Pred done, const char* what) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::minutes(1);
    while (!done()) {
      ASSERT_LT(std::chrono::steady_clock::now(), end) << "never: " << what;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  // Until robot time t (a minute of wall time is a hang guard: the loop stopped).
  void WaitUntil(double t) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::minutes(1);
    while (Now() < t) {
      ASSERT_LT(std::chrono::steady_clock::now(), end) << "robot time stopped at " << Now() << " s";
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  std::vector<Sample> SamplesAfter(double t) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<Sample> out;
    for (const Sample& s : samples_) {
      if (s.time >= t) out.push_back(s);
    }
    return out;
  }
  // Drives with teleop for `duration` [s] of robot time, commanding every `every` [s], each
  // command valid `ttl` [s] (0: the default).
  double Drive(const core::BaseTwist& t, double duration, double every = 0.05, double ttl = 0) {
    const double start = Now();
    double last = start;
    while (Now() < start + duration) {
      EXPECT_TRUE(loop_->Teleop(t, "test", ttl).has_value());
      last = Now();
      sends_.push_back(last);
      WaitUntil(last + every);
    }
    return last;
  }
  // The robot time of the last command Drive sent at or before t (-1: none).
  double SentBefore(double t) const {
    double at = -1;
    for (const double s : sends_) {
      if (s <= t) at = s;
    }
    return at;
  }

  const engine::ArmModel arm_ = engine::MakeYoubotArmModel();
  std::unique_ptr<hw::SimBackend> sim_;
  std::unique_ptr<ControlLoop> loop_;
  std::mutex mutex_;
  std::vector<Sample> samples_;
  std::vector<double> sends_;  // robot times of Drive's commands
};

// The loop against commands sent on a wall-clock cadence: robot time at real-time speed, so
// that a test thread descheduled for a few ms on a loaded machine is a few ms late, not 0.2 s.
class RealTimeControlLoopTest : public ControlLoopTest {
 protected:
  double SimSpeed() const override { return 1.0; }
};

TEST_F(ControlLoopTest, BaseIsAtRestWithinHalfASecondOfTheLastTeleopCommand) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  double worst = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const double a = angle(rng);
    const double speed = loop_->config().teleop_max_speed;
    const double last = Drive({speed * std::cos(a), speed * std::sin(a), 0.0}, 0.6);
    WaitUntil(last + 0.8);
    double rest_at = -1;
    for (const Sample& s : SamplesAfter(last)) {
      if (s.speed < 0.005) {
        rest_at = s.time;
        break;
      }
    }
    ASSERT_GT(rest_at, 0) << "trial " << trial << ": never came to rest";
    worst = std::max(worst, rest_at - last);
    WaitUntil(Now() + 0.3);
  }
  RecordProperty("worst_teleop_stop_s", std::to_string(worst));
  std::cout << "teleop expiry: at rest " << worst << " s after the last command (worst of 12)\n";
  EXPECT_LT(worst, 0.5);
}

TEST_F(ControlLoopTest, EStopStopsMotionWithinOneCycleAndNeverResumesByItself) {
  std::mt19937 rng(42);
  double worst_latch = 0, worst_rest = 0;
  for (int trial = 0; trial < 8; ++trial) {
    Drive({loop_->config().teleop_max_speed, 0, 0}, 0.5 + 0.1 * (rng() % 5));
    // The request lands between these two robot times (the loop runs on while the call is
    // made): the latch must come within one cycle of `requested_by`, and the stop is timed
    // from the cycle that latched.
    const double before = Now();
    loop_->EngageEStop();
    const double requested_by = Now();
    WaitUntil(requested_by + 0.6);
    double latched_at = -1, rest_at = -1;
    for (const Sample& s : SamplesAfter(before)) {
      if (latched_at < 0 && s.estop) latched_at = s.time;
      if (latched_at >= 0 && rest_at < 0 && s.speed < 0.005) rest_at = s.time;
    }
    ASSERT_GT(latched_at, 0);
    ASSERT_GT(rest_at, 0);
    worst_latch = std::max(worst_latch, latched_at - requested_by);
    worst_rest = std::max(worst_rest, rest_at - latched_at);
    // While latched, teleop is refused; after a release nothing moves until a new command.
    const auto refused = loop_->Teleop({0.1, 0, 0}, "test");
    ASSERT_FALSE(refused.has_value());
    EXPECT_EQ(refused.error().condition, "estop");
    EXPECT_TRUE(loop_->ReleaseEStop());
    const double released_at = Now();
    WaitUntil(released_at + 0.5);
    for (const Sample& s : SamplesAfter(released_at)) EXPECT_LT(s.speed, 0.005);
  }
  std::cout << "e-stop: latched " << worst_latch << " s after the request was in, base at rest "
            << worst_rest << " s after the latch (worst of 8, period " << loop_->config().period
            << " s)\n";
  EXPECT_LE(worst_latch, loop_->config().period + 1e-9);
  EXPECT_LT(worst_rest, 0.5);
}

// Commands valid 0.5 s each, arriving 0.4 s apart (a page on a slow, throttled browser): the
// base never brakes between them, and after the last one it holds the speed until the deadline,
// then brakes smoothly (set-point ramped at the deceleration bound) and is at rest soon after.
TEST_F(RealTimeControlLoopTest, ACommandHoldsForItsOwnValidityThenTheBaseBrakesSmoothly) {
  const double speed = 0.2, ttl = 0.5;
  const double start = Now();
  const double last = Drive({speed, 0, 0}, 2.0, 0.4, ttl);
  WaitUntil(last + ttl + 0.6);
  // From the end of the ramp-up (0.2 m/s at 1.5 m/s² takes 0.13 s; the base follows) to the
  // deadline, wherever the command in force has 30 ms of its validity left. A command the test
  // thread sent late (a loaded machine) lets the one before lapse, and braking then is right:
  // the 0.3 s after such a command (the base speeds up again) do not count either.
  double slowest = 1, rest_at = -1, largest_drop = 0, prev_setpoint = -1;
  int held = 0;
  for (const Sample& s : SamplesAfter(start + 0.5)) {
    const double sent = SentBefore(s.time);
    const double before = sent >= 0 ? SentBefore(sent - 1e-9) : -1;
    const bool after_lapse = before < 0 || sent - before > ttl - 0.03;
    if (s.time < last + ttl - 0.03 && sent >= 0 && s.time < sent + ttl - 0.03 &&
        !(after_lapse && s.time < sent + 0.3)) {
      slowest = std::min(slowest, s.speed);
      ++held;
    }
    if (s.time >= last && prev_setpoint >= 0) largest_drop = std::max(largest_drop, prev_setpoint - s.setpoint);
    prev_setpoint = s.setpoint;
    if (s.time > last + ttl && rest_at < 0 && s.speed < 0.005) rest_at = s.time;
  }
  std::cout << "teleop with 0.5 s validity, commands 0.4 s apart: slowest " << slowest << " m/s before the deadline, "
            << "at rest " << rest_at - last << " s after the last command\n";
  ASSERT_GT(held, 20) << "the commands came too late to hold one another";
  EXPECT_GT(slowest, 0.9 * speed) << "the base braked between commands";
  ASSERT_GT(rest_at, 0) << "never came to rest";
  EXPECT_LT(rest_at - last, ttl + 0.35);
  const ControlLoopConfig& c = loop_->config();
  EXPECT_LE(largest_drop, c.teleop_max_deceleration * c.period + 1e-9) << "braked by a step, not a ramp";
}

TEST_F(ControlLoopTest, RefusesAValidityAboveTheBoundAndAnyCommandWhileLatched) {
  const auto longer = loop_->Teleop({0.1, 0, 0}, "test", loop_->config().teleop_max_ttl + 0.1);
  ASSERT_FALSE(longer.has_value());
  EXPECT_EQ(longer.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_FALSE(loop_->Teleop({0.1, 0, 0}, "test", std::nan("")).has_value());
  loop_->EngageEStop();
  const auto latched = loop_->Teleop({0.1, 0, 0}, "test", 0.5);
  ASSERT_FALSE(latched.has_value());
  EXPECT_EQ(latched.error().condition, "estop");
  const double t = Now();
  WaitUntil(t + 0.6);
  for (const Sample& s : SamplesAfter(t)) EXPECT_LT(s.speed, 0.005);
}

TEST_F(ControlLoopTest, OneControllerAtATime) {
  ASSERT_TRUE(loop_->Teleop({0.1, 0, 0}, "alice").has_value());
  const auto bob = loop_->Teleop({0.1, 0, 0}, "bob");
  ASSERT_FALSE(bob.has_value());
  EXPECT_EQ(bob.error().code, core::ErrorCode::kBusy);
  EXPECT_EQ(bob.error().condition, "lease_held");
  EXPECT_TRUE(loop_->Teleop({0.1, 0, 0}, "alice").has_value());
}

TEST_F(ControlLoopTest, RefusesTeleopBeyondItsBoundsInsteadOfClamping) {
  const auto fast = loop_->Teleop({1.0, 0, 0}, "test");
  ASSERT_FALSE(fast.has_value());
  EXPECT_EQ(fast.error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_FALSE(loop_->Teleop({std::nan(""), 0, 0}, "test").has_value());
  core::ArmVector outside = arm_.q_min;
  outside[2] -= 0.1;
  EXPECT_EQ(loop_->MoveArm(outside, "test").error().code, core::ErrorCode::kJointLimit);
}

// What a task or a posted job sends after an e-stop is refused: the stop is applied on the
// engaging thread, and every later Send goes through the same lock (today's code let the cycle
// hook's and the jobs' commands through, and applied the stop only at the next cycle).
TEST_F(ControlLoopTest, NothingTheLoopRunsMovesTheRobotAfterAnEStop) {
  loop_->EngageEStop();
  const auto sent = loop_->RunOnLoop<bool>([](hw::RobotBackend& backend) -> core::Expected<bool> {
    core::RobotCommand drive;
    drive.has_base = true;
    drive.base = {0.3, 0, 0};
    if (auto ok = backend.Send(drive); !ok) return tl::unexpected(ok.error());
    return true;
  });
  ASSERT_FALSE(sent.has_value());
  EXPECT_EQ(sent.error().condition, "estop");
  const double t = Now();
  WaitUntil(t + 0.5);
  for (const Sample& s : SamplesAfter(t)) EXPECT_LT(s.speed, 0.005);
  EXPECT_EQ(loop_->Snapshot().estop_latency.count, 1u);
}

// A job that throws answers its caller with an error and the loop goes on.
TEST_F(ControlLoopTest, AJobThatThrowsIsAnErrorNotAnAbort) {
  const auto r = loop_->RunOnLoop<bool>([](hw::RobotBackend&) -> core::Expected<bool> {
    throw std::runtime_error("Inertia matrix contains a NaN");
  });
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::ErrorCode::kInternal);
  const double t = Now();
  WaitUntil(t + 0.1);  // robot time still advances
}

// A cycle that takes too long is reported while it lasts, not only afterwards.
TEST_F(ControlLoopTest, TheWatchdogReportsAStalledCycle) {
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  auto stuck = std::async(std::launch::async, [&] {
    return loop_->RunOnLoop<bool>([released](hw::RobotBackend&) -> core::Expected<bool> {
      released.wait();
      return true;
    }, std::chrono::minutes(5));
  });
  WaitFor([&] { return !loop_->Snapshot().stall.empty(); }, "a stall reported");
  const RobotSnapshot during = loop_->Snapshot();
  EXPECT_EQ(during.mode, "fault");
  EXPECT_EQ(during.stall, "job");
  EXPECT_EQ(during.stalls, 1u);
  release.set_value();
  EXPECT_TRUE(stuck.get().has_value());
  WaitFor([&] { return loop_->Snapshot().stall.empty(); }, "the stall over");
  EXPECT_GE(loop_->Snapshot().last_stall_seconds, loop_->config().watchdog_stall);
}

}  // namespace
}  // namespace youbot::server
