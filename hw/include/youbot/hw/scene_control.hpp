#pragma once
#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/scene.hpp"

namespace youbot::hw {

/// What a backend with a world of its own lets a client change (the /api/v1/sim routes): a
/// simulation has one (RobotBackend::scene_control()), a real robot none. Called on the control
/// loop's thread, except Prepare (any thread: the slow half of a scene load).
class SceneControl {
 public:
  /// A scene validated and built into a world, not yet running.
  class Prepared {
   public:
    virtual ~Prepared() = default;
  };

  virtual ~SceneControl() = default;

  /// The loaded scene with every object at its ground-truth pose now.
  virtual core::Scene CurrentScene() const = 0;
  /// Validates and builds `scene` beside the running world (left untouched).
  /// kInvalidArgument for a scene the world cannot hold.
  virtual core::Expected<std::unique_ptr<Prepared>> Prepare(const core::Scene& scene) const = 0;
  /// Swaps a prepared world in (fast: between two control cycles). kInvalidArgument for one
  /// prepared by another backend.
  virtual core::Expected<void> Install(std::unique_ptr<Prepared> prepared) = 0;
  /// Back to the loaded scene's start: robot, objects, time 0.
  virtual void Reset() = 0;
  /// Teleports free object `id` to X_WO, at rest. kNotFound for an unknown id,
  /// kInvalidArgument for a fixed object or a pose outside the world.
  virtual core::Expected<void> SetObjectPose(const std::string& id, const Eigen::Isometry3d& X_WO) = 0;
};

}  // namespace youbot::hw
