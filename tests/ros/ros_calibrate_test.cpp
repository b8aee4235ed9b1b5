// youbot-ros-calibrate against youbot-ros-sim: the floor method recovers the simulated camera's
// mount (here 0.62 m high, pitched 28° down, not the defaults) from the clouds on the topic.
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "ros_processes.hpp"

namespace youbot::test {
namespace {

TEST(RosCalibrate, FloorMethodRecoversTheSimulatedMount) {
  ASSERT_TRUE(Master().ok());
  const std::string dir = Master().dir();
  Child sim;
  ASSERT_TRUE(StartStandIn(sim, {"--speed", "1", "--camera-mount", "0.62,0.25,0,0.4886922,0"}, "calibrate_sim"));
  Child tool;
  ASSERT_TRUE(tool.Start({std::string(YOUBOT_BINARY_DIR) + "/bin/youbot-ros-calibrate", "--forward", "0.2",
                          "--frames", "5"},
                         dir + "/calibrate.out", dir + "/calibrate.err"));
  const std::optional<int> rc = tool.Wait(60);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << ReadFile(dir + "/calibrate.err");
  const std::string out = ReadFile(dir + "/calibrate.out");
  std::printf("%s", out.c_str());
  const std::size_t at = out.find("--camera-mount ");
  ASSERT_NE(at, std::string::npos) << out;
  double h = 0, f = 0, l = 0, pitch = 0, yaw = 0;
  ASSERT_EQ(std::sscanf(out.c_str() + at, "--camera-mount %lf,%lf,%lf,%lf,%lf", &h, &f, &l, &pitch, &yaw), 5);
  EXPECT_NEAR(h, 0.62, 0.005);
  EXPECT_NEAR(pitch, 0.4886922, 0.005);  // 28°
  EXPECT_DOUBLE_EQ(f, 0.2);              // not observable: what was passed in
  EXPECT_DOUBLE_EQ(l, 0.0);
}

}  // namespace
}  // namespace youbot::test
