#pragma once
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "youbot/core/error.hpp"
#include "youbot/core/scene.hpp"
#include "youbot/core/types.hpp"
#include "youbot/hw/backend_registry.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/hw/robot_backend.hpp"

namespace youbot::hw {

/// Systematic and random odometry errors of the simulated wheels (seeded).
struct OdometryNoise {
  double scale_sigma = 0.01;      ///< per-run scale error of vx, vy, wz: N(0, σ) (1 % drift)
  double velocity_sigma = 0.005;  ///< white noise on each measured speed per step [m/s, rad/s]
};

/// Everything the simulated youBot can be configured with (docs/simulation.md).
struct SimConfig {
  std::optional<core::Scene> scene;  ///< validated scene (hw::ParseScene); empty: MakeDemoScene()
  double speed = 1.0;              ///< 1 = real time, 0 = as fast as possible, 2 = twice real time
  std::uint64_t seed = 1;          ///< every random number (camera noise, odometry drift)
  double camera_rate = 10.0;       ///< [Hz] frames are rendered on demand, at most this often
  int camera_width = 320;          ///< [px] (640 × 480 also available)
  int camera_height = 240;         ///< [px]
  CameraMount camera_mount;        ///< pose of the camera on the base
  DepthNoiseModel camera_noise;    ///< Xtion noise model (enabled by default)
  bool render_robot = true;        ///< the camera sees the chassis, arm links and fingers (greys)
  double max_step = 2e-3;          ///< integrator maximum step [s] (SemiExplicitEuler2)
  double accuracy = 1e-2;          ///< integrator accuracy (relative)
  double control_period = 2e-3;    ///< fingers, grasp, rest locks, odometry updated this often [s]
  double base_max_speed = 0.8;     ///< [m/s] set-points are clamped to it
  double base_max_yaw_rate = 1.5;  ///< [rad/s]
  double base_max_acceleration = 1.5;      ///< [m/s²] drive force limit = total mass × this
  double base_max_yaw_acceleration = 3.0;  ///< [rad/s²]
  double gripper_speed = 0.02;             ///< opening rate of the coupled fingers [m/s]
  OdometryNoise odometry;
  /// Arm joint angles q_u at start [rad]: folded, turned on joint 1 out of the camera's view (the
  /// rest pose, q1 = 0.02, hides the image's top-left corner; clear for q1 of 0.3 or more).
  core::ArmVector initial_arm_q = (core::ArmVector() << 0.5, 0.02, -0.03, 0.04, 0.12).finished();
};

/// Counters for benchmarks and tests.
struct SimStats {
  std::uint64_t steps = 0;          ///< integrator steps taken
  std::uint64_t camera_frames = 0;  ///< frames rendered
  int locked_objects = 0;           ///< free objects at rest whose mobiliser is locked now
  int contact_points = 0;           ///< contact points in the last force evaluation
};

/// A scene validated and built into a simulation world, not yet running (SimBackend::PrepareScene).
class PreparedScene {
 public:
  PreparedScene();
  ~PreparedScene();
  PreparedScene(PreparedScene&&) noexcept;
  PreparedScene& operator=(PreparedScene&&) noexcept;

 private:
  friend class SimBackend;
  struct Data;
  std::unique_ptr<Data> data_;
};

/// The simulated youBot (seed appendix B, JyouBot) on Simbody 3.7: planar base under
/// velocity set-points with force limits, the 5 arm joints with URDF geometry
/// (engine::MakeYoubotArmModel), the seed's dynamic parameters (appendix D), joint limits,
/// speed and torque limits; coupled kinematic fingers that squeeze what they grasp (held by the
/// pads' compliant contact and stuck soft-finger friction, no constraint); compliant
/// point contact with regularised friction between scene shapes (own narrow phase, since
/// Simbody 3.7 skips brick–brick pairs); ray-cast RGB-D camera and proximity rays; seeded
/// odometry drift. Deterministic for a given seed and sequence of calls. Thread-safe (one mutex).
class SimBackend final : public RobotBackend {
 public:
  /// Builds the world from config.scene (or the demo scene).
  /// @throws std::logic_error if the scene is invalid (validate with ParseScene first).
  explicit SimBackend(const SimConfig& config = {});
  ~SimBackend() override;
  SimBackend(const SimBackend&) = delete;
  SimBackend& operator=(const SimBackend&) = delete;

  std::string name() const override { return "sim"; }

  /// Integrates dt [s] of simulated time, then (speed > 0) sleeps until the wall clock has
  /// caught up with speed × elapsed wall time. kInvalidArgument for dt < 0 or non-finite;
  /// kHardwareFault if the integrator fails (the backend is then faulted until reset).
  core::Expected<void> Spin(double dt) override;

  core::Expected<core::RobotState> ReadState() override;

  /// Base twist clamped to the speed limits (expires after base_command_timeout()); arm
  /// position targets clamped into the joint limits and reached at ≤ 90°/s, velocity
  /// set-points clamped to ±90°/s, torques to the torque limits; gripper opening clamped to
  /// [gripper_offset, gripper_offset + 0.023] m. Clears an emergency stop.
  /// kInvalidArgument for non-finite values.
  core::Expected<void> Send(const core::RobotCommand& command) override;

  /// Renders a new frame when the last one is older than 1 / camera_rate of sim time.
  core::Expected<core::RgbdFrame> ReadCamera() override;

  /// Six rays 0.05 m above the floor from the chassis edge, every 60° starting straight ahead
  /// (counter-clockwise), range 1.5 m; they see scene objects (not the floor).
  core::Expected<std::vector<core::ProximityReading>> ReadProximity() override;

  void EmergencyStop() noexcept override;

  /// CurrentScene, PrepareScene + InstallScene, Reset and SetObjectPose below, as the optional
  /// interface the server's /api/v1/sim routes use.
  SceneControl* scene_control() override { return scene_control_.get(); }

  // ---- simulation-only calls (GET/PUT /api/v1/sim/scene, POST /api/v1/sim/reset, tests) ----

  /// The loaded scene with every object at its ground-truth pose now.
  core::Scene CurrentScene() const;

  /// Replaces the world with `scene` and resets robot, time, odometry and noise.
  /// @returns kInvalidArgument (the scene is re-validated) and leaves the old world untouched.
  core::Expected<void> LoadScene(const core::Scene& scene);
  /// LoadScene in two halves: validating and building the new world (slow, any thread, the
  /// running simulation untouched), then swapping it in (fast; e.g. between two control cycles).
  core::Expected<PreparedScene> PrepareScene(const core::Scene& scene) const;
  void InstallScene(PreparedScene&& prepared);

  /// Back to the loaded scene's start: robot, objects, time 0, odometry, noise streams.
  void Reset();

  /// Teleports free object `id` to X_WO, at rest. kNotFound for an unknown id,
  /// kInvalidArgument for a fixed object or a pose ValidateObjectPose refuses (non-finite,
  /// outside the world, below the floor).
  core::Expected<void> SetObjectPose(const std::string& id, const Eigen::Isometry3d& X_WO);

  /// Ground-truth pose of object `id` in W. kNotFound for an unknown id.
  core::Expected<Eigen::Isometry3d> ReadObjectPose(const std::string& id) const;

  /// Ground-truth TCP pose X_WE (grasp centre between the pads) from the simulated bodies.
  Eigen::Isometry3d ReadTcpPose() const;

  /// Simulated time [s].
  double time() const;
  const SimConfig& config() const;
  void set_speed(double speed);
  SimStats stats() const;

 private:
  std::unique_ptr<SceneControl> scene_control_;
  struct Impl;  // SimTK::MultibodySystem, State, integrator: only in src/sim/sim_backend.cpp
  std::unique_ptr<Impl> impl_;
};

/// Joint torques τ = g(q) [N·m] that hold the simulated arm still at q (q_u [rad], base fixed,
/// gripper closed, nothing held), from the Simbody model of SimBackend (seed table D.1 masses,
/// inertias and centres of mass on the URDF geometry). For testing gravity compensation.
core::ArmVector CalcSimGravityTorques(const core::ArmVector& q);

/// Registers the simulation as backend "sim" (hw/src/sim/sim_registration.cpp).
void RegisterSimBackend(BackendRegistry& registry);

}  // namespace youbot::hw
