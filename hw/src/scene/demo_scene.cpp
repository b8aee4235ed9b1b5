#include "youbot/core/error.hpp"
#include "youbot/hw/scene_json.hpp"

namespace youbot::hw {
namespace {

// Kept identical to hw/models/scenes/demo.json (a test compares them), so that the server has a
// demo scene even when the models folder is not installed.
constexpr const char* kDemoSceneJson = R"json({
  "name": "demo",
  "robot": {"x": 0, "y": 0, "yaw": 0, "gripper_offset": 0.02},
  "objects": [
    {"id": "cube", "shape": "box", "size": [0.03, 0.03, 0.03], "position": [1.0, 0.0, 0.015],
     "rpy": [0, 0, 0.3], "colour": "#22aa44", "mass": 0.05},
    {"id": "table", "shape": "box", "size": [0.5, 0.4, 0.12], "position": [0.4, 1.1, 0.06],
     "colour": "#2244cc", "fixed": true},
    {"id": "ball", "shape": "sphere", "radius": 0.03, "position": [1.4, -0.9, 0.03],
     "colour": "#dd3322"},
    {"id": "can", "shape": "cylinder", "radius": 0.02, "length": 0.08, "position": [1.6, 0.7, 0.04],
     "colour": "#ddcc22"},
    {"id": "wedge", "shape": "prism", "size": [0.06, 0.04, 0.05], "position": [2.0, -0.3, 0.025],
     "colour": "#ee7711"},
    {"id": "bench", "shape": "compound", "fixed": true, "position": [-1.2, -1.0, 0],
     "colour": "#888888", "parts": [
      {"shape": "box", "size": [0.5, 0.3, 0.02], "position": [0, 0, 0.25]},
      {"shape": "box", "size": [0.02, 0.3, 0.24], "position": [-0.24, 0, 0.12]},
      {"shape": "box", "size": [0.02, 0.3, 0.24], "position": [0.24, 0, 0.12]}]}
  ],
  "lighting": {"ambient": 0.35, "sun": {"direction": [-0.3, -0.2, -1.0], "intensity": 0.75}},
  "floor": {"colour": "#8c8c85"}
}
)json";

}  // namespace

core::Scene MakeDemoScene() {
  core::Expected<core::Scene> scene = ParseScene(kDemoSceneJson);
  YOUBOT_THROW_UNLESS(scene.has_value());
  return *scene;
}

std::string DemoScenePath() { return std::string(YOUBOT_MODELS_DIR) + "/scenes/demo.json"; }

}  // namespace youbot::hw
