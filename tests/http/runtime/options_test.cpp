#include "youbot/server/runtime/options.hpp"

#include <fstream>
#include <iterator>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace youbot::server {
namespace {

core::Expected<Options> Parse(std::vector<const char*> args) {
  args.insert(args.begin(), "youbot-server");
  return ParseOptions(static_cast<int>(args.size()), args.data());
}

TEST(ParseOptions, RosRemappingsCameraMountAndGripperOffsetForTheRosBackend) {
  auto o = Parse({"--backend", "ros", "--token", "operator-token", "cmd_vel:=/base/cmd_vel",
                  "__ns:=/youbot", "--camera-mount", "0.62,0.25,0,0.49,0", "--gripper-offset=0.045"});
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_EQ(o->backend, "ros");
  EXPECT_EQ(o->ros_args, (std::vector<std::string>{"cmd_vel:=/base/cmd_vel", "__ns:=/youbot"}));
  EXPECT_EQ(o->camera_mount, (std::vector<double>{0.62, 0.25, 0, 0.49, 0}));
  EXPECT_DOUBLE_EQ(o->gripper_offset, 0.045);
}

TEST(ParseOptions, RefusesABadCameraMountOrGripperOffset) {
  for (const char* bad : {"0.5,0.2,0,0.6", "0.5,0.2,0,0.6,0,1", "0.5,x,0,0.6,0", ""}) {
    auto o = Parse({"--camera-mount", bad});
    ASSERT_FALSE(o) << bad;
    EXPECT_EQ(o.error().code, core::ErrorCode::kInvalidArgument);
  }
  for (const char* bad : {"-0.01", "0.2", "wide"}) {
    auto o = Parse({"--gripper-offset", bad});
    ASSERT_FALSE(o) << bad;
    EXPECT_EQ(o.error().code, core::ErrorCode::kInvalidArgument);
  }
  // A plain word is still an unexpected argument; only name:=value passes to ROS.
  EXPECT_FALSE(Parse({"cmd_vel"}));
}

}  // namespace
}  // namespace youbot::server

namespace youbot::server {
namespace {

// --help: every option the parser knows is listed with what it does and its default in [ ].
TEST(UsageText, NamesEveryParsedOptionWithADescriptionAndItsDefault) {
  std::ifstream in(std::string(YOUBOT_SOURCE_DIR) + "/server/src/runtime/options.cpp");
  const std::string source((std::istreambuf_iterator<char>(in)), {});
  const std::regex parsed("name == \"(--[a-z-]+)\"");
  const std::string usage = UsageText();
  int n = 0;
  for (auto it = std::sregex_iterator(source.begin(), source.end(), parsed); it != std::sregex_iterator(); ++it, ++n) {
    const std::string flag = (*it)[1];
    const size_t at = usage.find("  " + flag + " ");
    ASSERT_NE(at, std::string::npos) << flag << " is not in --help";
    const std::string line = usage.substr(at, usage.find('\n', at) - at);
    EXPECT_GT(line.size(), flag.size() + 30) << "no description: " << line;
    EXPECT_NE(line.find('['), std::string::npos) << "no default: " << line;
  }
  EXPECT_GE(n, 15);
}

}  // namespace
}  // namespace youbot::server
