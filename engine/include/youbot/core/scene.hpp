#pragma once
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "youbot/core/types.hpp"

namespace youbot::core {

/// Geometry of a scene as in the contracts' scene JSON (docs: ../shared/docs/contracts.md).
/// Pure data: parsing and validation live in hw/ (hw::ParseScene), rendering in hw/ too.

enum class ShapeKind { kBox, kSphere, kCylinder, kPrism, kCompound };

/// One primitive. X_OS = pose of the shape S in its owner O (the object, or W for a top-level
/// object whose pose is X_WO). Cylinder axis = local z. Prism = triangular prism, `size` =
/// [base width along x, length along y, height along z], apex up, centred on its bounding box.
struct ShapePart {
  ShapeKind kind = ShapeKind::kBox;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  ///< box/prism extents [m]
  double radius = 0;                               ///< sphere/cylinder [m]
  double length = 0;                               ///< cylinder [m]
  Eigen::Isometry3d X_OS = Eigen::Isometry3d::Identity();
};

struct SceneObject {
  std::string id;
  ShapeKind kind = ShapeKind::kBox;       ///< kCompound: `parts` holds the shapes
  std::vector<ShapePart> parts;           ///< one part (X_OS = I) for a primitive
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();  ///< pose of the object in W
  Eigen::Vector3d colour = {0.5, 0.5, 0.5};                 ///< linear RGB 0..1 from "#rrggbb"
  bool fixed = false;
  double mass = 0;  ///< [kg], resolved (default density 500 kg/m³)
  double friction = 0.6;  ///< Coulomb friction coefficient against anything (combined by min)
};

struct SceneLighting {
  double ambient = 0.35;                                       ///< 0..1
  Eigen::Vector3d sun_direction = Eigen::Vector3d(-0.3, -0.2, -1).normalized();  ///< travel dir
  double sun_intensity = 0.75;                                 ///< 0..1
};

struct Scene {
  std::string name = "scene";
  Pose2d robot;                     ///< X_WB of base_footprint at start
  double gripper_offset = 0.02;     ///< finger mounting: opening ∈ [offset, offset + 0.023] m
  std::vector<SceneObject> objects;
  SceneLighting lighting;
  Eigen::Vector3d floor_colour = {0.55, 0.55, 0.52};
};

}  // namespace youbot::core
