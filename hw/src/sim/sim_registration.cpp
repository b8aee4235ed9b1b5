// The simulation as a backend of the registry (--backend sim).
#include <exception>

#include "youbot/hw/backend_registry.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot::hw {

void RegisterSimBackend(BackendRegistry& registry) {
  registry.Add("sim", [](const BackendOptions& options) -> core::Expected<MadeBackend> {
    SimConfig config;
    if (!options.scene.empty()) {
      auto scene = LoadSceneFile(options.scene);
      if (!scene) {
        return core::MakeError(scene.error().code, "--scene " + options.scene + ": " + scene.error().message);
      }
      config.scene = *scene;
    }
    config.speed = options.speed;
    config.seed = options.seed;
    MadeBackend made;
    try {
      auto sim = std::make_unique<SimBackend>(config);
      made.gripper_offset = sim->CurrentScene().gripper_offset;
      made.backend = std::move(sim);
    } catch (const std::exception& e) {
      return core::MakeError(core::ErrorCode::kInvalidArgument, std::string("simulation: ") + e.what());
    }
    made.simulated = true;
    made.paced = options.speed > 0;
    return made;
  });
}

}  // namespace youbot::hw
