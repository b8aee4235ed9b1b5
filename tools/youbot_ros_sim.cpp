// youbot-ros-sim: the Simbody simulation of the youBot on ROS, speaking the topics and message
// types of the youBot's ROS driver and of openni2_camera (docs/ros.md). A stand-in for the real
// robot: `youbot-server --backend ros` drives it exactly as it would drive the youBot.
//
//   youbot-ros-sim [--scene FILE] [--seed N] [--speed F] [--camera-mount H,F,L,PITCH,YAW]
//                  [--no-laser] [--no-sim-time] [--dump-scene FILE] [--cmd-vel-log FILE]
//                  [--arm-log FILE] [name:=value ...]
//
// It prints "ready" once its topics are advertised. SIGINT/SIGTERM stop it; --dump-scene then
// writes the ground truth (the scene with every object's pose now) as scene JSON.
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "youbot/core/frames.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/hw/ros_driver_stand_in.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace {

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop = true; }

int Usage(const std::string& why) {
  std::cerr << "youbot-ros-sim: " << why << "\n"
            << "usage: youbot-ros-sim [--scene FILE] [--seed N] [--speed F] [--camera-mount H,F,L,P,Y]\n"
               "                      [--no-laser] [--no-sim-time]\n"
               "                      [--dump-scene FILE] [--cmd-vel-log FILE] [--arm-log FILE]\n"
               "                      [name:=value ...]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace youbot;
  hw::SimConfig sim;
  hw::RosStandInConfig ros;
  std::string dump;
  bool laser = true;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (arg.find(":=") != std::string::npos && arg.rfind("--", 0) != 0) {
      ros.ros_args.push_back(arg);
    } else if (arg == "--scene" && value(&v)) {
      auto scene = hw::LoadSceneFile(v);
      if (!scene) return Usage("--scene " + v + ": " + scene.error().message);
      sim.scene = *scene;
    } else if (arg == "--seed" && value(&v)) {
      sim.seed = std::strtoull(v.c_str(), nullptr, 10);
    } else if (arg == "--speed" && value(&v)) {
      sim.speed = std::strtod(v.c_str(), nullptr);
      if (!(sim.speed >= 0)) return Usage("--speed must be >= 0");
    } else if (arg == "--camera-mount" && value(&v)) {
      double m[5];
      if (std::sscanf(v.c_str(), "%lf,%lf,%lf,%lf,%lf", &m[0], &m[1], &m[2], &m[3], &m[4]) != 5) {
        return Usage("--camera-mount must be HEIGHT,FORWARD,LEFT,PITCH,YAW");
      }
      sim.camera_mount = hw::CameraMount{m[0], m[1], m[2], m[3], m[4]};
    } else if (arg == "--no-laser") {
      laser = false;
    } else if (arg == "--no-sim-time") {
      ros.sim_time = false;
    } else if (arg == "--dump-scene" && value(&v)) {
      dump = v;
    } else if (arg == "--cmd-vel-log" && value(&v)) {
      ros.cmd_vel_log = v;
    } else if (arg == "--arm-log" && value(&v)) {
      ros.arm_log = v;
    } else {
      return Usage("unexpected argument '" + arg + "'");
    }
  }
  if (!ros.sim_time && sim.speed == 0) return Usage("--no-sim-time needs a real-time --speed (> 0)");
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  hw::SimBackend robot(sim);
  ros.gripper_offset = robot.CurrentScene().gripper_offset;
  // The front laser: beams cast over the simulated scene from the true base pose (objects only,
  // like the simulation's own proximity rays).
  if (laser) ros.laser = [&robot](const core::RobotState& state, const hw::LaserSpec& spec) {
    const hw::RaycastCamera caster(robot.CurrentScene());
    const Eigen::Isometry3d X_WB = core::ToIsometry(state.ground_truth);
    const Eigen::Vector3d p_W = X_WB * Eigen::Vector3d(spec.mount.x, spec.mount.y, spec.mount.z);
    std::vector<float> ranges;
    for (int i = 0; i < spec.beams; ++i) {
      const double a = spec.mount.yaw + spec.angle_min + i * spec.increment;
      const Eigen::Vector3d u_W = X_WB.linear() * Eigen::Vector3d(std::cos(a), std::sin(a), 0);
      const auto hit = caster.CastRay(p_W, u_W, spec.range_max, {}, false);
      ranges.push_back(hit ? static_cast<float>(hit->distance) : std::numeric_limits<float>::infinity());
    }
    return ranges;
  };
  int status = 0;
  try {
    hw::RosDriverStandIn stand_in(robot, ros);
    std::cout << "ready" << std::endl;
    if (auto ok = stand_in.Run(g_stop); !ok) {
      std::cerr << "youbot-ros-sim: " << ok.error().message << "\n";
      status = 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "youbot-ros-sim: " << e.what() << "\n";
    status = 1;
  }
  if (!dump.empty()) {
    std::ofstream out(dump);
    out << hw::SceneToJson(robot.CurrentScene()) << "\n";
    if (!out) {
      std::cerr << "youbot-ros-sim: cannot write " << dump << "\n";
      status = 1;
    }
  }
  return status;
}
