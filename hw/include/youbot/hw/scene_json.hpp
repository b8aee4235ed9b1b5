#pragma once
#include <string>

#include "youbot/core/error.hpp"
#include "youbot/core/scene.hpp"

namespace youbot::hw {

/// Parses and validates a scene in the contracts' "Scene JSON" format (docs/simulation.md lists
/// every rule). Validation is strict so that a typo never silently changes a scene:
/// - unknown keys (top level, robot, object, part, lighting, floor) are refused;
/// - `shape` must be box|sphere|cylinder|prism|compound (a compound's parts: no compound);
/// - sizes, radii, lengths and masses must be finite and > 0; friction finite and ≥ 0;
/// - every number must be finite; vectors have exactly 3 entries;
/// - `colour` must be "#rrggbb" (hex, either case);
/// - lighting values in [0, 1], sun direction non-zero;
/// - gripper_offset in [0, 0.1] m;
/// - ids are unique (a missing id becomes "<shape>_<index>");
/// - no object reaches more than 1 mm below the floor, no two objects overlap by more than 1 mm
///   at their start poses, and no object overlaps the robot's chassis (0.570 × 0.357 m,
///   0.015–0.137 m above the floor) at its start pose.
/// - bounds, so that the simulation can always build and integrate it: at most kMaxObjects
///   objects and kMaxParts parts per compound; sizes, radii and lengths in [kMinSize, kMaxSize];
///   positions within |x|, |y| <= kWorldHalfWidth and z <= kWorldHeight (parts within kMaxSize
///   of their compound); masses in [kMinMass, kMaxMass]; friction in [0, 10].
/// Fixed objects get mass 0; a free object without `mass` gets 500 kg/m³ × volume.
/// @returns the scene, or kInvalidArgument whose message names the offending field, e.g.
///          "objects[2].size[1] = -0.1: must be > 0".
core::Expected<core::Scene> ParseScene(const std::string& json_text);

inline constexpr std::size_t kMaxObjects = 200;
inline constexpr std::size_t kMaxParts = 16;
inline constexpr double kMinSize = 1e-3, kMaxSize = 20;        ///< [m]
inline constexpr double kWorldHalfWidth = 50, kWorldHeight = 10;  ///< [m]
inline constexpr double kMinMass = 1e-4, kMaxMass = 1000;       ///< [kg]

/// Whether free object `object` may be put at X_WO (PUT /api/v1/sim/objects/{id}/pose): finite,
/// within the world's bounds and not below the floor. kInvalidArgument naming the reason.
core::Expected<void> ValidateObjectPose(const core::SceneObject& object, const Eigen::Isometry3d& X_WO);

/// Reads `path` and parses it with ParseScene().
/// @returns kNotFound if the file cannot be read, else as ParseScene().
core::Expected<core::Scene> LoadSceneFile(const std::string& path);

/// The scene as scene JSON; ParseScene(SceneToJson(s)) gives back s (colours quantised to
/// 1/255, numbers printed with full precision).
std::string SceneToJson(const core::Scene& scene);

/// The built-in demo scene (identical to hw/models/scenes/demo.json): a green 3 cm cube on the
/// floor 1 m ahead of the robot, a blue fixed table as release surface to the robot's left, a
/// red ball, a yellow can, an orange wedge and a grey bench.
core::Scene MakeDemoScene();

/// Path of hw/models/scenes/demo.json in the source tree.
std::string DemoScenePath();

}  // namespace youbot::hw
