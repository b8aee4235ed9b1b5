#pragma once
#include <memory>
#include <string>
#include <vector>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/hw/backend_registry.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/hw/robot_backend.hpp"

namespace youbot::hw {

/// Topic names the ROS backend speaks (docs/ros.md). Relative names resolve in the node's
/// namespace (ROS_NAMESPACE / `__ns:=`), and every one can also be remapped the ROS way
/// (`cmd_vel:=/other/cmd_vel` on the server's command line).
struct RosTopics {
  std::string cmd_vel = "cmd_vel";                    ///< geometry_msgs/Twist, published
  std::string arm_position = "arm_1/arm_controller/position_command";      ///< JointPositions
  std::string arm_velocity = "arm_1/arm_controller/velocity_command";      ///< JointVelocities
  std::string gripper_position = "arm_1/gripper_controller/position_command";  ///< JointPositions
  std::string joint_states = "joint_states";          ///< sensor_msgs/JointState, subscribed
  std::string odom = "odom";                          ///< nav_msgs/Odometry, subscribed
  std::string cloud = "camera/depth_registered/points";  ///< sensor_msgs/PointCloud2 (organised)
  std::string image = "camera/rgb/image_raw";         ///< sensor_msgs/Image (rgb8 / bgr8)
  std::string scan = "scan";                          ///< sensor_msgs/LaserScan (front Hokuyo)
};

/// Where the planar laser scanner sits on the base (the youBot's front Hokuyo URG-04LX:
/// base_laser_front_link of the youBot URDF, 0.30 m ahead of the centre, 0.054 m above the
/// floor), its beams in the base's x-y plane.
struct LaserMount {
  double x = 0.30;   ///< ahead of the base centre [m]
  double y = 0.0;    ///< to the left [m]
  double z = 0.054;  ///< above the floor [m]
  double yaw = 0.0;  ///< beam angle 0 turned to the left of the base x axis [rad]
};

/// Everything the ROS backend is configured with.
struct RosConfig {
  std::string node_name = "youbot_server";
  std::vector<std::string> ros_args;  ///< `name:=value` remappings / special keys for ros::init
  RosTopics topics;
  CameraMount camera_mount;          ///< X_BC of the depth camera on the base (floor calibration)
  LaserMount laser_mount;            ///< the scan's origin on the base
  double ray_spacing = 0.5235987755982988;  ///< [rad] proximity rays taken from the scan (30°)
  double ray_max_range = 1.5;        ///< [m] farther readings count as "nothing" (like the sim's rays)
  double gripper_offset = 0.02;      ///< finger mounting [m]: opening = offset + left + right bar
  double base_command_timeout = 0.5; ///< [s] wall: zero Twist after this without a base command
  double watchdog_period = 0.01;     ///< [s] wall: how often the watchdog thread looks
  double state_timeout = 1.0;        ///< [s] wall: joint_states / odom older → kHardwareFault
  double camera_timeout = 2.0;       ///< [s] wall: no cloud this recent → kHardwareFault
  double connect_timeout = 10.0;     ///< [s] wall: the constructor waits this long for the master
};

/// The real youBot through its ROS 1 driver (youbot_driver_ros_interface) and an openni2
/// depth camera (docs/ros.md): publishes cmd_vel and the brics_actuator arm / gripper commands,
/// subscribes joint_states, odom and the camera's registered cloud and image. Its own callback
/// queue and spinner thread; a watchdog thread publishes a zero Twist when no base command came
/// within base_command_timeout (the driver keeps the last velocity forever). Time is ROS time
/// (sim time when /use_sim_time is set). Thread-safe.
class RosBackend final : public RobotBackend {
 public:
  /// Initialises roscpp (once per process; no SIGINT handler, the server has its own) and
  /// connects to the master of ROS_MASTER_URI. @throws std::runtime_error when no master answers
  /// within connect_timeout.
  explicit RosBackend(const RosConfig& config = {});
  ~RosBackend() override;
  RosBackend(const RosBackend&) = delete;
  RosBackend& operator=(const RosBackend&) = delete;

  std::string name() const override { return "ros"; }

  /// Waits until ROS time has advanced by dt [s] (wall-bounded: at most 2·dt + 0.1 s, so a
  /// stopped /clock never hangs the control loop). kInvalidArgument for dt < 0 or non-finite.
  core::Expected<void> Spin(double dt) override;

  /// From the latest joint_states (arm_joint_1..5 [rad, q_u], gripper_finger_joint_l/r [m]) and
  /// odom (W = the driver's odom frame). gripper_holding is inferred: the fingers stopped more
  /// than holding_margin short of the commanded opening. kHardwareFault when either is missing
  /// or older than state_timeout (wall).
  core::Expected<core::RobotState> ReadState() override;

  /// Base: a Twist (driver clamps); arm: JointPositions [rad] or JointVelocities [rad/s];
  /// gripper: JointPositions, each finger bar (opening − offset)/2 [m]. Clears an e-stop.
  /// kInvalidArgument for non-finite values or torque mode (the driver has no torque topic).
  core::Expected<void> Send(const core::RobotCommand& command) override;

  /// The latest organised cloud as depth (its z) + colour (the image when it matches, else the
  /// cloud's rgb), intrinsics fitted to the cloud's rays, X_WC = odometry pose × mount.
  /// kHardwareFault when no cloud arrived within camera_timeout.
  core::Expected<core::RgbdFrame> ReadCamera() override;

  /// Rays every ray_spacing across the latest laser scan (each the nearest reading within
  /// ±1° of its angle), from laser_mount, in B; readings beyond ray_max_range are "no hit".
  /// Empty while no scan has ever arrived (a youBot without a laser has no proximity sensing);
  /// kHardwareFault when the scan stopped for longer than state_timeout.
  core::Expected<std::vector<core::ProximityReading>> ReadProximity() override;

  /// Publishes a zero Twist at once and holds the arm at its measured angles; the watchdog
  /// keeps the base at zero until the next Send().
  void EmergencyStop() noexcept override;

  double base_command_timeout() const override;

  const RosConfig& config() const;

 private:
  struct Impl;  // roscpp: only in src/ros/ros_backend.cpp
  std::unique_ptr<Impl> impl_;
};

/// One message type of the brics_actuator package as compiled in (for tests and docs).
struct RosMessageInfo {
  std::string datatype;    ///< e.g. "brics_actuator/JointPositions"
  std::string md5sum;      ///< ros::message_traits::MD5Sum of the generated header
  std::string definition;  ///< ros::message_traits::Definition (what goes in connection headers)
};

/// Poison, JointValue, JointPositions, JointVelocities.
std::vector<RosMessageInfo> BricsActuatorMessages();

/// Registers the real robot through ROS as backend "ros" (hw/src/ros/ros_registration.cpp).
void RegisterRosBackend(BackendRegistry& registry);

}  // namespace youbot::hw
