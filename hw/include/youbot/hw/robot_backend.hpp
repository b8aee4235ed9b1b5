#pragma once
#include <string>
#include <vector>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/hw/scene_control.hpp"

namespace youbot::hw {

/// The only way to reach a robot, simulated or real (seed appendix B, JyouBot). Its caller is
/// server/runtime/control_loop: its thread for everything, other threads only for the calls
/// marked safe from any thread; engine/ never sees this header.
class RobotBackend {
 public:
  virtual ~RobotBackend() = default;

  /// "sim" or "ros".
  virtual std::string name() const = 0;

  /// Lets dt [s] of robot time pass: the simulation integrates (paced by its speed factor),
  /// a real backend waits for the wall clock. Called once per control cycle.
  virtual core::Expected<void> Spin(double dt) = 0;

  /// Latest measurement, time-stamped [s]. kHardwareFault if stale or faulted.
  virtual core::Expected<core::RobotState> ReadState() = 0;

  /// Non-blocking. Base set-points expire: with no new base command within
  /// base_command_timeout() the backend brakes by itself.
  virtual core::Expected<void> Send(const core::RobotCommand& command) = 0;

  /// Latest RGB-D frame of the base camera, with its intrinsics and pose X_WC. Safe to call from
  /// any thread (the server's camera requests read it beside the control loop), as are
  /// EmergencyStop() and ReadState().
  virtual core::Expected<core::RgbdFrame> ReadCamera() = 0;

  /// Latest proximity rays around the base (expressed in B).
  virtual core::Expected<std::vector<core::ProximityReading>> ReadProximity() = 0;

  /// Stops base and arm at once and holds them until the next Send(). Never fails.
  virtual void EmergencyStop() noexcept = 0;

  /// [s] after which an unrenewed base velocity set-point is replaced by zero.
  virtual double base_command_timeout() const { return 0.5; }

  /// The world's scene, for a backend that has one to change (a simulation); null otherwise.
  virtual SceneControl* scene_control() { return nullptr; }
};

}  // namespace youbot::hw
