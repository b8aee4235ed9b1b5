// RosBackend over a real ROS master (Debian's rosmaster) against youbot-ros-sim, the Simbody
// simulation speaking the youBot driver's topics: state, watchdog, e-stop, staleness.
#include "youbot/hw/ros_backend.hpp"

#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "ros_processes.hpp"

namespace youbot::test {
namespace {

using std::chrono::milliseconds;

class RosBackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(Master().ok()) << "rosmaster did not start (" << Master().dir() << ")";
    log_ = Master().dir() + "/" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    ASSERT_TRUE(StartStandIn(sim_, {"--speed", "1", "--cmd-vel-log", log_ + ".cmd_vel",
                                    "--arm-log", log_ + ".arm"},
                             ::testing::UnitTest::GetInstance()->current_test_info()->name()))
        << ReadFile(log_ + ".err");
    backend_ = std::make_unique<hw::RosBackend>();
    ASSERT_TRUE(WaitForState(15)) << "no state from the stand-in";
  }
  void TearDown() override {
    backend_.reset();
    sim_.Stop();
  }

  bool WaitForState(double timeout_s) {
    const double end = SteadyNow() + timeout_s;
    while (SteadyNow() < end) {
      if (backend_->ReadState()) return true;
      std::this_thread::sleep_for(milliseconds(20));
    }
    return false;
  }

  /// Sends `command` until the stand-in has logged a cmd_vel with this vx (its subscription is
  /// connected), then returns.
  void SendUntilSeen(const core::RobotCommand& command) {
    const double end = SteadyNow() + 10;
    while (SteadyNow() < end) {
      ASSERT_TRUE(backend_->Send(command));
      std::this_thread::sleep_for(milliseconds(50));
      for (const auto& row : ReadNumbers(log_ + ".cmd_vel")) {
        if (row.size() == 5 && std::abs(row[2] - command.base.vx) < 1e-9) return;
      }
    }
    FAIL() << "the stand-in never received cmd_vel";
  }

  /// Waits (polling the stand-in's log) for the first cmd_vel it received at or after wall time
  /// `since` that satisfies `pred`; its row [wall, robot time, vx, vy, wz], or empty when none
  /// came (a hang guard, not a latency bound: latencies are printed, not asserted).
  template <class Pred>
  std::vector<double> WaitForCmdVel(double since, Pred pred) {
    const double end = SteadyNow() + 20;
    while (SteadyNow() < end) {
      for (const auto& row : ReadNumbers(log_ + ".cmd_vel")) {
        if (row.size() == 5 && row[0] >= since && pred(row)) return row;
      }
      std::this_thread::sleep_for(milliseconds(20));
    }
    return {};
  }
  /// The rows the stand-in received at or after `since`.
  std::vector<std::vector<double>> CmdVelSince(double since) {
    std::vector<std::vector<double>> out;
    for (const auto& row : ReadNumbers(log_ + ".cmd_vel")) {
      if (row.size() == 5 && row[0] >= since) out.push_back(row);
    }
    return out;
  }
  /// Waits until `seconds` of robot time (the stand-in's clock) have passed.
  void WaitRobotSeconds(double seconds) {
    auto state = backend_->ReadState();
    ASSERT_TRUE(state) << state.error().message;
    const double until = state->time + seconds;
    const double end = SteadyNow() + 30;
    while (SteadyNow() < end) {
      state = backend_->ReadState();
      ASSERT_TRUE(state) << state.error().message;
      if (state->time >= until) return;
      std::this_thread::sleep_for(milliseconds(10));
    }
    FAIL() << "the stand-in's clock stopped";
  }

  Child sim_;
  std::string log_;
  std::unique_ptr<hw::RosBackend> backend_;
};

TEST_F(RosBackendTest, ReadsTheDriversJointStatesAndOdometry) {
  auto state = backend_->ReadState();
  ASSERT_TRUE(state) << state.error().message;
  // The simulation starts folded, turned out of the camera's view: q_u = (0.5, 0.02, -0.03, 0.04,
  // 0.12) (SimConfig).
  const core::ArmVector folded = (core::ArmVector() << 0.5, 0.02, -0.03, 0.04, 0.12).finished();
  EXPECT_LT((state->q - folded).cwiseAbs().maxCoeff(), 0.02) << state->q.transpose();
  EXPECT_GE(state->gripper_opening, 0.02 - 1e-9);
  EXPECT_LE(state->gripper_opening, 0.043 + 1e-9);
  EXPECT_FALSE(state->has_ground_truth);
  EXPECT_NEAR(state->odometry.x, 0.0, 0.01);
  EXPECT_GT(state->time, 0.0);  // sim time from /clock and the stamps
  auto frame = backend_->ReadCamera();
  for (int i = 0; i < 100 && !frame; ++i) {
    std::this_thread::sleep_for(milliseconds(50));
    frame = backend_->ReadCamera();
  }
  ASSERT_TRUE(frame) << frame.error().message;
  EXPECT_EQ(frame->intrinsics.width, 320);
  EXPECT_NEAR(frame->intrinsics.fx, hw::MakeDefaultCameraIntrinsics().fx, 0.05);
  // Time passes with the stand-in's clock.
  const double t0 = state->time;
  ASSERT_TRUE(backend_->Spin(0.2));
  EXPECT_GT(backend_->ReadState()->time, t0 + 0.1);
}

TEST_F(RosBackendTest, WatchdogPublishesZeroTwistWhenCommandsStop) {
  core::RobotCommand move;
  move.has_base = true;
  move.base = {0.1, 0.0, 0.0};
  SendUntilSeen(move);
  const double last_send = SteadyNow();
  ASSERT_TRUE(backend_->Send(move));  // the last command; nothing after it
  const std::vector<double> zero = WaitForCmdVel(
      last_send, [](const std::vector<double>& r) { return r[2] == 0 && r[3] == 0 && r[4] == 0; });
  ASSERT_FALSE(zero.empty()) << "the stand-in never saw a zero Twist";
  const double latency = zero[0] - last_send;
  std::printf("watchdog: zero Twist seen %.3f s after the last base command\n", latency);
  // Not early: it is the watchdog, after base_command_timeout without a command (a loaded
  // machine can only make it later).
  EXPECT_GE(latency, backend_->base_command_timeout() - 0.05);
  // The base comes to rest and stays there (the stand-in keeps the last velocity, so only the
  // zero stopped it), judged over robot time.
  WaitRobotSeconds(0.2);
  const double x0 = backend_->ReadState()->odometry.x;
  WaitRobotSeconds(0.5);
  EXPECT_NEAR(backend_->ReadState()->odometry.x, x0, 0.003);
  EXPECT_GT(x0, 0.02);  // it did move before
}

TEST_F(RosBackendTest, EmergencyStopPublishesZerosAndHoldsTheArm) {
  core::RobotCommand move;
  move.has_base = true;
  move.base = {0.15, 0.0, 0.0};
  move.arm_mode = core::ArmMode::kPosition;
  move.arm << 1.0, 0.5, -1.0, 1.0, 1.5;  // far from the folded pose: the arm is moving
  SendUntilSeen(move);
  WaitRobotSeconds(0.3);
  const core::ArmVector q_stop = backend_->ReadState()->q;
  const double stop_at = SteadyNow();
  backend_->EmergencyStop();
  // The zero is published by EmergencyStop() itself: the first Twist the driver receives after
  // it is zero, and nothing moves the base after it (a Send while stopped is the server's
  // GuardedBackend's to refuse; here nobody sends).
  const std::vector<double> zero = WaitForCmdVel(
      stop_at, [](const std::vector<double>& r) { return r[2] == 0 && r[4] == 0; });
  ASSERT_FALSE(zero.empty()) << "the stand-in never saw a zero Twist";
  std::printf("e-stop: zero Twist seen %.3f s after EmergencyStop()\n", zero[0] - stop_at);
  WaitRobotSeconds(0.4);
  const auto after = CmdVelSince(stop_at);
  ASSERT_FALSE(after.empty());
  for (const auto& row : after) EXPECT_EQ(row[2], 0.0) << "a Twist after the stop moved the base";
  // The arm's last position command is where it was (within one state period of motion), and
  // it was sent after the stop.
  const auto arm = ReadNumbers(log_ + ".arm");
  ASSERT_FALSE(arm.empty());
  const auto& last = arm.back();
  ASSERT_EQ(last.size(), 7u);
  EXPECT_GE(last[0], stop_at);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(last[2 + i], q_stop[i], 0.05) << "joint " << i + 1;
  const core::ArmVector q1 = backend_->ReadState()->q;
  WaitRobotSeconds(0.4);
  EXPECT_LT((backend_->ReadState()->q - q1).cwiseAbs().maxCoeff(), 0.01);  // held
}

TEST_F(RosBackendTest, ArmVelocityCommandsMoveTheArmAndTheWatchdogStopsThem) {
  core::RobotCommand spin;
  spin.arm_mode = core::ArmMode::kVelocity;
  spin.arm << 0.2, 0, 0, 0, 0;  // joint 1 at 0.2 rad/s
  const double q0 = backend_->ReadState()->q[0];
  for (int i = 0; i < 15; ++i) {  // 0.3 s of commands, then none
    ASSERT_TRUE(backend_->Send(spin));
    std::this_thread::sleep_for(milliseconds(20));
  }
  // The watchdog zeroes the velocity after base_command_timeout of wall time; the robot's
  // clock runs at the wall's pace (speed 1) or slower, so by twice that in robot time plus the
  // joint's deceleration it has long fired.
  WaitRobotSeconds(2 * backend_->base_command_timeout() + 0.5);
  const double q1 = backend_->ReadState()->q[0];
  WaitRobotSeconds(0.5);
  const double q2 = backend_->ReadState()->q[0];
  EXPECT_GT(q1 - q0, 0.04) << "the arm did not move";
  // The driver would keep the speed forever (0.1 rad in these 0.5 s); the watchdog zeroed it.
  EXPECT_NEAR(q2, q1, 0.005);
}

TEST_F(RosBackendTest, StaleStateIsAHardwareFaultAndTorqueModeIsRefused) {
  core::RobotCommand torque;
  torque.arm_mode = core::ArmMode::kTorque;
  auto refused = backend_->Send(torque);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, core::ErrorCode::kInvalidArgument);

  sim_.Stop();  // the robot goes away
  std::this_thread::sleep_for(milliseconds(static_cast<int>(1000 * (backend_->config().state_timeout + 0.3))));
  auto state = backend_->ReadState();
  ASSERT_FALSE(state);
  EXPECT_EQ(state.error().code, core::ErrorCode::kHardwareFault);
  // Spin returns although /clock stopped (it would wait for robot time that never comes).
  ASSERT_TRUE(backend_->Spin(0.02));
}

TEST(RosBackendLaser, ProximityComesFromTheFrontLaserScan) {
  ASSERT_TRUE(Master().ok());
  {
    Child sim;  // a wall 0.55 m ahead of the laser (front face at x = 0.85 m)
    ASSERT_TRUE(StartStandIn(sim, {"--speed", "1", "--scene", std::string(YOUBOT_TEST_DATA_DIR) +
                                   "/scenes/task_obstacle.json"}, "laser_sim"));
    hw::RosBackend backend;
    std::vector<core::ProximityReading> rays;
    for (int i = 0; i < 200 && rays.empty(); ++i) {
      std::this_thread::sleep_for(milliseconds(20));
      auto r = backend.ReadProximity();
      ASSERT_TRUE(r) << r.error().message;
      rays = *r;
    }
    ASSERT_EQ(rays.size(), 9u);
    const core::ProximityReading& ahead = rays[4];
    EXPECT_NEAR(ahead.u_B.x(), 1.0, 1e-9);
    EXPECT_TRUE(ahead.hit);
    EXPECT_NEAR(ahead.range, 0.55, 0.005);
    EXPECT_TRUE(ahead.p_BS.isApprox(Eigen::Vector3d(0.30, 0, 0.054)));
    EXPECT_FALSE(rays[0].hit);  // −120°: nothing within 1.5 m
  }
  {
    Child sim;  // a youBot without a laser: no proximity sensing, honestly empty
    ASSERT_TRUE(StartStandIn(sim, {"--speed", "1", "--no-laser"}, "no_laser_sim"));
    hw::RosBackend backend;
    std::this_thread::sleep_for(milliseconds(1000));
    auto r = backend.ReadProximity();
    ASSERT_TRUE(r);
    EXPECT_TRUE(r->empty());
  }
}

}  // namespace
}  // namespace youbot::test
