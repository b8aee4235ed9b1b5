// The real youBot through its ROS driver as a backend of the registry (--backend ros).
#include <exception>

#include "youbot/hw/backend_registry.hpp"
#include "youbot/hw/ros_backend.hpp"

namespace youbot::hw {

void RegisterRosBackend(BackendRegistry& registry) {
  registry.Add("ros", [](const BackendOptions& options) -> core::Expected<MadeBackend> {
    RosConfig config;
    config.ros_args = options.ros_args;
    config.gripper_offset = options.gripper_offset;
    if (options.camera_mount.size() == 5) {
      const std::vector<double>& m = options.camera_mount;
      config.camera_mount = CameraMount{m[0], m[1], m[2], m[3], m[4]};
    }
    MadeBackend made;
    try {
      made.backend = std::make_unique<RosBackend>(config);
    } catch (const std::exception& e) {
      return core::MakeError(core::ErrorCode::kHardwareFault, std::string("--backend ros: ") + e.what());
    }
    made.gripper_offset = config.gripper_offset;
    made.camera_mount = config.camera_mount;
    made.simulated = false;
    made.paced = true;
    return made;
  });
}

}  // namespace youbot::hw
