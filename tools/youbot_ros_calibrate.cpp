// youbot-ros-calibrate: the depth camera's mount from the floor (seed appendix C, with roll),
// on the robot's ROS topics. Park the youBot with a stretch of bare floor in front of the
// camera, then run it next to the driver and the camera node:
//
//   youbot-ros-calibrate [--forward M] [--left M] [--yaw RAD] [--frames N] [name:=value ...]
//
// It averages the floor fit (engine::SolveFloorCalibration) over N clouds and prints the
// observed height, pitch and roll, and the --camera-mount argument for youbot-server. The
// position on the base (forward, left) and the yaw cannot be seen from the floor: measure them
// and pass them in (defaults: the simulated mount, 0.20 m ahead on the centre line, yaw 0).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

#include "youbot/engine/calibration/floor_calibration.hpp"
#include "youbot/hw/ros_backend.hpp"

int main(int argc, char** argv) {
  using namespace youbot;
  hw::RosConfig config;
  config.node_name = "youbot_calibrate";
  hw::CameraMount mount;
  int frames = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg.find(":=") != std::string::npos && arg.rfind("--", 0) != 0) {
      config.ros_args.push_back(arg);
    } else if (arg == "--forward" && has_value) {
      mount.forward = std::strtod(argv[++i], nullptr);
    } else if (arg == "--left" && has_value) {
      mount.lateral = std::strtod(argv[++i], nullptr);
    } else if (arg == "--yaw" && has_value) {
      mount.yaw = std::strtod(argv[++i], nullptr);
    } else if (arg == "--frames" && has_value) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else {
      std::cerr << "usage: youbot-ros-calibrate [--forward M] [--left M] [--yaw RAD] [--frames N] "
                   "[name:=value ...]\n";
      return 2;
    }
  }
  try {
    hw::RosBackend camera(config);
    double height = 0, pitch = 0, roll = 0, rms = 0;
    int used = 0;
    double last_time = -1;
    for (int attempt = 0; attempt < 50 * frames && used < frames; ++attempt) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      auto frame = camera.ReadCamera();
      if (!frame || frame->time == last_time) continue;
      last_time = frame->time;
      const core::CameraIntrinsics& k = frame->intrinsics;
      Eigen::Matrix3Xd p_C(3, frame->depth.size());
      Eigen::Index n = 0;
      for (int v = 0; v < k.height; ++v) {
        for (int u = 0; u < k.width; ++u) {
          const double z = frame->depth[static_cast<std::size_t>(v) * k.width + u];
          if (z <= 0) continue;
          p_C.col(n++) = Eigen::Vector3d((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z);
        }
      }
      p_C.conservativeResize(3, n);
      auto fit = engine::SolveFloorCalibration(engine::FloorCalibrationParams{}, p_C);
      if (!fit) {
        std::cerr << "youbot-ros-calibrate: frame at " << frame->time << " s: " << fit.error().message << "\n";
        continue;
      }
      height += fit->height;
      pitch += fit->pitch;
      roll += fit->roll;
      rms += fit->rms;
      ++used;
    }
    if (used == 0) {
      std::cerr << "youbot-ros-calibrate: no floor found in any cloud (topic "
                << config.topics.cloud << ")\n";
      return 3;
    }
    height /= used, pitch /= used, roll /= used, rms /= used;
    std::printf("floor fit over %d clouds: height %.4f m, pitch %.4f rad (%.2f deg), roll %.4f rad "
                "(%.2f deg), rms %.4f m\n",
                used, height, pitch, pitch * 180 / M_PI, roll, roll * 180 / M_PI, rms);
    if (std::abs(roll) > 0.0175) {
      std::printf("warning: roll above 1 deg; the server's mount has no roll: level the camera\n");
    }
    std::printf("--camera-mount %.4f,%.4f,%.4f,%.4f,%.4f\n", height, mount.forward, mount.lateral, pitch,
                mount.yaw);
  } catch (const std::exception& e) {
    std::cerr << "youbot-ros-calibrate: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
