#pragma once
#include <functional>
#include <mutex>
#include <string>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/scene_control.hpp"
#include "youbot/server/api/colour_registry.hpp"
#include "youbot/server/api/router.hpp"
#include "youbot/server/runtime/control_loop.hpp"

namespace youbot::hw {
class SimBackend;
}

namespace youbot::server {

/// What the REST handlers work with; built by main.cpp (the composition root).
struct Services {
  const engine::ArmModel& arm;
  ControlLoop& loop;
  ColourRegistry& colours;
  hw::SceneControl* scene = nullptr;  ///< the backend's world, if it has one to change (the
                                      ///< simulation); null on the real robot: /sim answers 404
  std::string backend_name;
  /// Called before a scene load / reset: cancel tasks and wait until none runs.
  std::function<void(const std::string& reason)> cancel_tasks;
  /// The e-stop was engaged (true) or is about to be released (false): store the latch; on
  /// engage also pause the task queue and cancel its tasks without waiting.
  std::function<core::Expected<void>(bool latched)> on_estop;
  std::mutex scene_mutex;  ///< held while a scene is loaded (one at a time)
  /// Whether the task queue is paused (after an e-stop): "queue" of the robot object.
  std::function<bool()> queue_paused;
};

void RegisterRobotRoutes(Router& router, Services& services);
void RegisterCameraRoutes(Router& router, Services& services);
void RegisterColourRoutes(Router& router, Services& services);
void RegisterSimRoutes(Router& router, Services& services);

/// The robot object of GET /api/v1/robot (also the "state" message of the stream).
nlohmann::json RobotToJson(const RobotSnapshot& snapshot, const engine::ArmModel& arm,
                           const std::string& backend);

}  // namespace youbot::server
