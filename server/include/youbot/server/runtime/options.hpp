#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "youbot/core/error.hpp"

namespace youbot::server {

/// Command line of youbot-server (../shared/docs/contracts.md, "Programs").
struct Options {
  std::string backend = "sim";       ///< "sim" | "ros"
  std::string scene;                 ///< scene JSON file ("" = built-in demo scene)
  std::string host = "127.0.0.1";
  std::uint16_t port = 8080;         ///< 0 = any free port
  double speed = 1.0;                ///< simulation time factor; 0 = as fast as possible
  double think_scale = 1.0;          ///< sim: the robot's thinking takes this × its wall time of
                                     ///< robot time (3 = an on-board computer 3× slower)
  std::uint64_t seed = 1;
  std::string data_dir = "./youbot-data";
  std::string token;                 ///< operator token (or env YOUBOT_TOKEN)
  std::string viewer_token;          ///< read-only token (or env YOUBOT_VIEWER_TOKEN)
  std::string run_task;              ///< "OBJECT:RELEASE" = headless batch mode
  std::vector<std::string> allowed_origins;  ///< --allow-origin (repeatable)
  std::vector<std::string> allowed_hosts;    ///< --allow-host (repeatable): Host names besides IPs and localhost
  std::string web_dir;               ///< --web-dir (default: the source tree's web/)
  // --backend ros only (docs/ros.md).
  std::vector<std::string> ros_args;  ///< `name:=value` arguments: ROS remappings / special keys
  std::vector<double> camera_mount;   ///< --camera-mount H,F,L,P,Y: height, forward, left [m], pitch, yaw [rad]
  double gripper_offset = 0.02;       ///< --gripper-offset M: finger mounting [m] (sim: from the scene)
  bool help = false;
};

/// Parses argv; environment variables fill tokens the command line left empty.
/// @returns kInvalidArgument naming the bad option (the caller exits with status 2).
core::Expected<Options> ParseOptions(int argc, const char* const* argv);

/// Usage text for --help and for bad usage.
std::string UsageText();

}  // namespace youbot::server
