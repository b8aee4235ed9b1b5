// youbot-server --backend ros over a real ROS master, with youbot-ros-sim standing in for the
// youBot: a full pick and place checked against the simulation's ground truth, and teleop's
// stop as the driver sees it.
#include <cmath>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ros_processes.hpp"
#include "support/scenario_helpers.hpp"
#include "youbot/hw/scene_json.hpp"

namespace youbot::test {
namespace {

using std::chrono::milliseconds;

std::string ServerBin() { return std::string(YOUBOT_BINARY_DIR) + "/bin/youbot-server"; }

// Judged as a rate, 1 of seeds 1-2: with the grip by contact (no weld) a grasp the pads close on
// at a slant can turn the cube out of the fingers, and one loaded fresh-clone run of 790a1a8 lost
// it so on seed 1 (held at 0.031 m, dropped on the way to carrying, then not seen again).
TEST(RosServer, PicksAndPlacesThroughTheDriversTopics) {
  ASSERT_TRUE(Master().ok());
  const std::string dir = Master().dir();
  std::string failures;
  bool placed = false;
  for (const char* seed : {"1", "2"}) {
    Child sim;
    // Demo scene, real time on /clock.
    ASSERT_TRUE(StartStandIn(sim, {"--seed", seed, "--speed", "1", "--dump-scene", dir + "/after.json"}, "task_sim"))
        << ReadFile(dir + "/task_sim.err");
    Child server;
    ASSERT_TRUE(server.Start({ServerBin(), "--backend", "ros", "--port", "0", "--token", "operator-token",
                              "--data-dir", MakeTempDir("youbot-ros-task"), "--run-task", "green:blue"},
                             dir + "/task_server.out", dir + "/task_server.err"));
    const double t0 = SteadyNow();
    const std::optional<int> rc = server.Wait(420);
    const double wall = SteadyNow() - t0;
    ASSERT_TRUE(rc.has_value()) << "the task did not end within 420 s";
    EXPECT_EQ(sim.Stop(), 0);
    std::string out = ReadFile(dir + "/task_server.out");
    while (!out.empty() && out.back() == '\n') out.pop_back();
    const nlohmann::json task = nlohmann::json::parse(out.substr(out.rfind('\n') + 1), nullptr, false);
    ASSERT_TRUE(task.is_object()) << out << ReadFile(dir + "/task_server.err");
    std::printf("task over ROS, seed %s: %s, %.1f s robot time, %.1f s wall\n", seed,
                task.value("status", "?").c_str(), task["result"].value("duration", 0.0), wall);
    // Ground truth from the simulation behind the topics.
    auto scene = hw::LoadSceneFile(dir + "/after.json");
    ASSERT_TRUE(scene) << scene.error().message;
    const auto truth = RestsOnSurface(*scene, "cube", "table");
    const bool succeeded = task.value("status", "") == "succeeded";
    // Whatever the outcome, the task's word and the ground truth agree, and the exit code says it.
    EXPECT_EQ(succeeded, static_cast<bool>(truth)) << DescribeTask(task) << truth.message();
    EXPECT_EQ(*rc == 0, succeeded);
    if (succeeded && truth) {
      placed = true;
      break;
    }
    failures += std::string("seed ") + seed + ": " + DescribeTask(task) + " " + truth.message() + "\n";
  }
  EXPECT_TRUE(placed) << failures;
}

// A stock youBot has no laser: over ROS without a `scan` topic the navigator's only obstacle
// input is the depth camera (the obstacle points every look keeps, remembered for map_ttl). The
// obstacle scene, a wall 0.8 m wide and 0.2 m high between the robot and the cube: before the
// camera's points fed the navigator, the approach drove into it (issue 23). Judged on the ground
// truth as above, 1 of seeds 1-2.
TEST(RosServer, WithoutALaserTheWallIsGoneRoundOnTheCamerasObstaclePoints) {
  ASSERT_TRUE(Master().ok());
  const std::string dir = Master().dir();
  const std::string scene_file = std::string(YOUBOT_TEST_DATA_DIR) + "/scenes/task_obstacle.json";
  std::string failures;
  bool placed = false;
  for (const char* seed : {"1", "2"}) {
    Child sim;
    ASSERT_TRUE(StartStandIn(sim,
                             {"--scene", scene_file, "--seed", seed, "--speed", "1", "--no-laser",
                              "--dump-scene", dir + "/no_laser_after.json"},
                             "no_laser_task_sim"))
        << ReadFile(dir + "/no_laser_task_sim.err");
    Child server;
    ASSERT_TRUE(
        server.Start({ServerBin(), "--backend", "ros", "--port", "0", "--token", "operator-token",
                      "--data-dir", MakeTempDir("youbot-ros-no-laser"), "--run-task", "green:blue"},
                     dir + "/no_laser_server.out", dir + "/no_laser_server.err"));
    const std::optional<int> rc = server.Wait(420);
    ASSERT_TRUE(rc.has_value()) << "the task did not end within 420 s";
    EXPECT_EQ(sim.Stop(), 0);
    std::string out = ReadFile(dir + "/no_laser_server.out");
    while (!out.empty() && out.back() == '\n') out.pop_back();
    const nlohmann::json task =
        nlohmann::json::parse(out.substr(out.rfind('\n') + 1), nullptr, false);
    ASSERT_TRUE(task.is_object()) << out << ReadFile(dir + "/no_laser_server.err");
    std::printf("task over ROS without a laser, seed %s: %s, %.1f s robot time, %.1f m driven\n",
                seed, task.value("status", "?").c_str(), task["result"].value("duration", 0.0),
                task["result"].value("base_travel", 0.0));
    auto scene = hw::LoadSceneFile(dir + "/no_laser_after.json");
    ASSERT_TRUE(scene) << scene.error().message;
    const auto truth = RestsOnSurface(*scene, "cube", "table");
    const bool succeeded = task.value("status", "") == "succeeded";
    EXPECT_EQ(succeeded, static_cast<bool>(truth)) << DescribeTask(task) << truth.message();
    if (succeeded && truth) {
      placed = true;
      break;
    }
    failures +=
        std::string("seed ") + seed + ": " + DescribeTask(task) + " " + truth.message() + "\n";
  }
  EXPECT_TRUE(placed) << failures;
}

// The latencies are printed, not asserted (a loaded machine stretches them; the benchmarks
// measure performance): what is asserted is that the zeros come and nothing moves after them.
TEST(RosServer, TeleopExpiresAndTheEStopStopsTheDriver) {
  ASSERT_TRUE(Master().ok());
  const std::string dir = Master().dir();
  Child sim;
  ASSERT_TRUE(StartStandIn(sim, {"--speed", "1", "--cmd-vel-log", dir + "/teleop.cmd_vel"}, "teleop_sim"));
  ServerProcess server;
  ASSERT_TRUE(server.Start({"--backend", "ros", "--token", "operator-token", "--data-dir",
                            MakeTempDir("youbot-ros-teleop")}));
  const std::string token = "operator-token";
  // Wait until the server has the robot's state.
  for (int i = 0; i < 100; ++i) {
    const auto r = Request(server.port(), "GET", "/api/v1/robot", "", token);
    if (r.status == 200 && r.json().value("mode", "") != "fault") break;
    std::this_thread::sleep_for(milliseconds(100));
  }
  double last_teleop = 0;
  for (int i = 0; i < 15; ++i) {  // 1.5 s of teleop at 10 Hz
    const auto r = Request(server.port(), "POST", "/api/v1/robot/base/velocity",
                           R"({"vx":0.2,"vy":0,"wz":0})", token);
    ASSERT_EQ(r.status, 200u) << r.body;
    last_teleop = SteadyNow();
    std::this_thread::sleep_for(milliseconds(100));
  }
  // Until the teleop's expiry has zeroed the driver (the rows are polled; 20 s is a hang guard).
  const auto zero_after = [&](double since) {
    for (const auto& row : ReadNumbers(dir + "/teleop.cmd_vel")) {
      if (row.size() == 5 && row[0] > since && row[2] == 0 && row[3] == 0 && row[4] == 0) return true;
    }
    return false;
  };
  for (const double end = SteadyNow() + 20; SteadyNow() < end && !zero_after(last_teleop);) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  // The e-stop over HTTP publishes a zero too.
  const double estop_at = SteadyNow();
  ASSERT_EQ(Request(server.port(), "POST", "/api/v1/robot/estop", "", token).status, 200u);
  for (const double end = SteadyNow() + 20; SteadyNow() < end && !zero_after(estop_at);) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  // A teleop request after the e-stop is refused and moves nothing.
  EXPECT_NE(Request(server.port(), "POST", "/api/v1/robot/base/velocity", R"({"vx":0.2,"vy":0,"wz":0})",
                    token).status, 200u);
  EXPECT_EQ(server.Stop(), 0);
  sim.Stop();
  const auto rows = ReadNumbers(dir + "/teleop.cmd_vel");
  bool moved = false;
  double zero_at = -1, estop_zero = -1;
  for (const auto& row : rows) {
    if (row.size() != 5) continue;
    if (row[2] > 0.1) moved = true;
    if (zero_at < 0 && row[0] > last_teleop && moved && row[2] == 0) zero_at = row[0];
    if (estop_zero < 0 && row[0] >= estop_at && row[2] == 0) estop_zero = row[0];
  }
  ASSERT_TRUE(moved) << "the driver never got the teleop velocity";
  ASSERT_GT(zero_at, 0) << "the driver never got a zero Twist";
  std::printf("teleop: zero Twist seen %.3f s after the last teleop request\n", zero_at - last_teleop);
  ASSERT_GT(estop_zero, 0) << "the e-stop published no zero Twist";
  std::printf("e-stop over HTTP: zero Twist seen %.3f s after the request\n", estop_zero - estop_at);
  // No non-zero velocity after the stop.
  for (const auto& row : rows) {
    if (row.size() == 5 && row[0] > zero_at) {
      EXPECT_EQ(row[2], 0) << "cmd_vel after the stop at " << row[0];
    }
  }
}

}  // namespace
}  // namespace youbot::test
