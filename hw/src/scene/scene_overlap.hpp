#pragma once
// Private to hw/src/scene: conservative start-pose overlap tests used by ParseScene().

#include "youbot/core/scene.hpp"
#include "youbot/core/types.hpp"

namespace youbot::hw::internal {

/// Penetration [m] beyond which two start poses count as overlapping (resting contact is fine).
inline constexpr double kOverlapTolerance = 1e-3;

/// Lowest z [m] in W of any part of the object (exact for every primitive).
double CalcLowestPoint(const core::SceneObject& object);

/// True when some part of `a` penetrates some part of `b` by more than kOverlapTolerance.
/// Exact for sphere–sphere and sphere–box; other pairs use oriented bounding boxes (a cylinder
/// or a prism is its bounding box), which can refuse two objects that only nearly touch.
bool ObjectsOverlap(const core::SceneObject& a, const core::SceneObject& b);

/// The robot's chassis (0.570 × 0.357 m, 0.015–0.137 m above the floor) as a fixed box object.
core::SceneObject MakeChassisObject(const core::Pose2d& X_WB);

}  // namespace youbot::hw::internal
