#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "youbot/core/error.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/hw/robot_backend.hpp"

namespace youbot::hw {

/// What a backend may be configured by (the server's command line; each backend reads its own).
struct BackendOptions {
  std::string scene;               ///< sim: scene file ("" = the demo scene)
  double speed = 0;                ///< sim: robot seconds per wall second (0 = free-running)
  std::uint64_t seed = 1;          ///< sim: noise and drift
  std::vector<std::string> ros_args;  ///< ros: remappings, __master, __ns
  double gripper_offset = 0.02;    ///< ros: the fingers' closed opening [m]
  std::vector<double> camera_mount;  ///< ros: height, forward, lateral, pitch, yaw (or empty)
};

/// A backend made, with what the server must know of its robot.
struct MadeBackend {
  std::unique_ptr<RobotBackend> backend;
  double gripper_offset = 0.02;  ///< closed opening [m] (open: + 0.023)
  CameraMount camera_mount;      ///< X_BC: the task re-expresses frames through odometry with it
  bool simulated = false;        ///< its world waits for the computer unless told not to
  bool paced = true;             ///< its Spin keeps to the wall clock (a real robot, a sim at a speed)
};

/// Backends by name: a new backend is one file and its target, registered in main with one line.
class BackendRegistry {
 public:
  using Factory = std::function<core::Expected<MadeBackend>(const BackendOptions&)>;
  void Add(const std::string& name, Factory factory) { factories_[name] = std::move(factory); }
  /// kNotFound for a name no backend was registered under; else the factory's answer.
  core::Expected<MadeBackend> Make(const std::string& name, const BackendOptions& options) const {
    const auto it = factories_.find(name);
    if (it == factories_.end()) {
      std::string known;
      for (const auto& [n, f] : factories_) known += (known.empty() ? "" : ", ") + n;
      return core::MakeError(core::ErrorCode::kNotFound, "no backend \"" + name + "\" (known: " + known + ")");
    }
    return it->second(options);
  }
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& [n, f] : factories_) out.push_back(n);
    return out;
  }

 private:
  std::map<std::string, Factory> factories_;
};

}  // namespace youbot::hw
