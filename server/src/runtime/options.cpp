#include "youbot/server/runtime/options.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>

namespace youbot::server {
namespace {

using core::ErrorCode;
using core::MakeError;

bool ParseDouble(const std::string& s, double* out) {
  try {
    size_t used = 0;
    *out = std::stod(s, &used);
    return used == s.size() && std::isfinite(*out);
  } catch (const std::exception&) {
    return false;
  }
}

bool ParseUnsigned(const std::string& s, std::uint64_t max, std::uint64_t* out) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 20) return false;
  try {
    const unsigned long long v = std::stoull(s);
    if (v > max) return false;
    *out = v;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

std::string UsageText() {
  return "usage: youbot-server [OPTION]... [name:=value]...\n"
         "Serves the dashboard and the REST/WebSocket API (api/openapi.yaml) of a KUKA youBot,\n"
         "simulated (Simbody) or real (its ROS driver). Prints one line, listening on URL/?token=TOKEN.\n"
         "\n"
         "  --backend sim|ros        hardware: the simulation, or the youBot's ROS 1 driver      [sim]\n"
         "  --scene FILE             scene JSON for the simulation (docs: contracts, Scene JSON)  [built-in demo]\n"
         "  --host ADDR              address to listen on; 0.0.0.0 for every interface            [127.0.0.1]\n"
         "  --port N                 TCP port; 0 picks a free one                                 [8080]\n"
         "  --speed F                simulation time factor: 1 real time, 0 as fast as possible   [1]\n"
         "  --think-scale F          sim: the robot's thinking costs F x its CPU time of robot time [1]\n"
         "  --seed N                 seed of every random number of the simulation                [1]\n"
         "  --data-dir DIR           colours, task history, e-stop latch and generated token      [./youbot-data]\n"
         "  --token T                operator token (or env YOUBOT_TOKEN)      [generated, in DIR/token]\n"
         "  --viewer-token T         read-only token (or env YOUBOT_VIEWER_TOKEN)                 [none]\n"
         "  --allow-origin ORIGIN    another web origin allowed to call the API (repeatable)     [none]\n"
         "  --allow-host NAME        a host name browsers may use besides IPs and localhost (repeatable) [none]\n"
         "  --web-dir DIR            the dashboard's files                          [the source tree's web/]\n"
         "  --run-task OBJECT:RELEASE  run one pick-and-place task, print the task as JSON, exit (0 ok, 3 failed) [off]\n"
         "  -h, --help               this text\n"
         "\n"
         "With --backend ros only (docs/ros.md):\n"
         "  --camera-mount H,F,L,PITCH,YAW  camera height, forward, left [m], pitch, yaw [rad]  [the youBot's]\n"
         "  --gripper-offset M       finger mounting: the opening ranges over [M, M + 0.023] m    [0.02]\n"
         "  name:=value              ROS remappings, e.g. camera/rgb/image_raw:=/xtion/rgb/image_raw\n";
}

core::Expected<Options> ParseOptions(int argc, const char* const* argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      o.help = true;
      continue;
    }
    if (arg.rfind("--", 0) != 0 && arg.find(":=") != std::string::npos) {  // ROS remapping
      o.ros_args.push_back(arg);
      continue;
    }
    if (arg.rfind("--", 0) != 0) return MakeError(ErrorCode::kInvalidArgument, "unexpected argument '" + arg + "'");
    std::string name = arg, value;
    const size_t eq = arg.find('=');
    if (eq != std::string::npos) {
      name = arg.substr(0, eq);
      value = arg.substr(eq + 1);
    } else {
      if (i + 1 >= argc) return MakeError(ErrorCode::kInvalidArgument, arg + " needs a value");
      value = argv[++i];
    }
    if (name == "--backend") {
      if (value != "sim" && value != "ros") return MakeError(ErrorCode::kInvalidArgument, "--backend must be sim or ros");
      o.backend = value;
    } else if (name == "--scene") {
      o.scene = value;
    } else if (name == "--host") {
      o.host = value;
    } else if (name == "--port") {
      std::uint64_t p = 0;
      if (!ParseUnsigned(value, 65535, &p)) return MakeError(ErrorCode::kInvalidArgument, "--port must be 0..65535");
      o.port = static_cast<std::uint16_t>(p);
    } else if (name == "--speed") {
      if (!ParseDouble(value, &o.speed) || o.speed < 0 || o.speed > 1000) {
        return MakeError(ErrorCode::kInvalidArgument, "--speed must be a number in [0, 1000] (0 = as fast as possible)");
      }
    } else if (name == "--think-scale") {
      if (!ParseDouble(value, &o.think_scale) || o.think_scale < 0.1 || o.think_scale > 100) {
        return MakeError(ErrorCode::kInvalidArgument,
                         "--think-scale must be a number in [0.1, 100] (1 = this computer's speed)");
      }
    } else if (name == "--seed") {
      if (!ParseUnsigned(value, std::numeric_limits<std::uint64_t>::max(), &o.seed)) {
        return MakeError(ErrorCode::kInvalidArgument, "--seed must be a non-negative integer");
      }
    } else if (name == "--data-dir") {
      if (value.empty()) return MakeError(ErrorCode::kInvalidArgument, "--data-dir must not be empty");
      o.data_dir = value;
    } else if (name == "--token") {
      o.token = value;
    } else if (name == "--viewer-token") {
      o.viewer_token = value;
    } else if (name == "--run-task") {
      const size_t colon = value.find(':');
      if (colon == std::string::npos || colon == 0 || colon + 1 == value.size()) {
        return MakeError(ErrorCode::kInvalidArgument, "--run-task must be OBJECT:RELEASE, e.g. green:blue");
      }
      o.run_task = value;
    } else if (name == "--allow-origin") {
      o.allowed_origins.push_back(value);
    } else if (name == "--allow-host") {
      o.allowed_hosts.push_back(value);
    } else if (name == "--web-dir") {
      o.web_dir = value;
    } else if (name == "--camera-mount") {
      o.camera_mount.clear();
      std::size_t start = 0;
      for (;;) {
        const std::size_t comma = value.find(',', start);
        double d = 0;
        if (!ParseDouble(value.substr(start, comma - start), &d)) break;
        o.camera_mount.push_back(d);
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      if (o.camera_mount.size() != 5) {
        return MakeError(ErrorCode::kInvalidArgument,
                         "--camera-mount must be HEIGHT,FORWARD,LEFT,PITCH,YAW (m, m, m, rad, rad)");
      }
    } else if (name == "--gripper-offset") {
      if (!ParseDouble(value, &o.gripper_offset) || o.gripper_offset < 0 || o.gripper_offset > 0.1) {
        return MakeError(ErrorCode::kInvalidArgument, "--gripper-offset must be in [0, 0.1] m");
      }
    } else {
      return MakeError(ErrorCode::kInvalidArgument, "unknown option " + name);
    }
  }
  if (o.token.empty()) {
    if (const char* env = std::getenv("YOUBOT_TOKEN")) o.token = env;
  }
  if (o.viewer_token.empty()) {
    if (const char* env = std::getenv("YOUBOT_VIEWER_TOKEN")) o.viewer_token = env;
  }
  for (const std::string* t : {&o.token, &o.viewer_token}) {
    if (!t->empty() && t->size() < 8) {
      return MakeError(ErrorCode::kInvalidArgument, "tokens must be at least 8 characters");
    }
  }
  if (!o.token.empty() && o.token == o.viewer_token) {
    return MakeError(ErrorCode::kInvalidArgument, "the viewer token must differ from the operator token");
  }
  return o;
}

}  // namespace youbot::server
