#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "youbot/hw/robot_backend.hpp"
#include "youbot/hw/ros_backend.hpp"

namespace youbot::hw {

/// The stand-in's laser scanner (a coarser youBot front Hokuyo URG-04LX: ±120°, 1° steps).
struct LaserSpec {
  LaserMount mount;
  double angle_min = -2.0943951023931953;  ///< [rad] (−120°)
  double increment = 0.017453292519943295; ///< [rad] (1°; the URG has 0.36°)
  int beams = 241;
  double range_min = 0.02;  ///< [m]
  double range_max = 5.6;   ///< [m]
};

/// Ranges [m] of the scan's beams for the robot at `state` (+inf: nothing within range_max).
using LaserCaster = std::function<std::vector<float>(const core::RobotState& state, const LaserSpec& spec)>;

/// Configuration of the stand-in for the youBot's ROS driver and camera.
struct RosStandInConfig {
  std::string node_name = "youbot_driver";
  std::vector<std::string> ros_args;  ///< `name:=value` remappings for ros::init
  RosTopics topics;                   ///< the same names RosBackend uses by default
  double gripper_offset = 0.02;       ///< finger mounting of the robot behind it [m]
  double period = 0.02;               ///< [s] of robot time per cycle: joint_states and odom (50 Hz, like the driver)
  double camera_period = 0.1;         ///< [s] of robot time between clouds (10 Hz)
  bool sim_time = true;               ///< publish /clock from the robot's time and set /use_sim_time
  std::string cmd_vel_log;            ///< if set, one line per cmd_vel received: steady wall [s], robot [s], vx vy wz
  std::string arm_log;                ///< if set, one line per arm position command: steady wall [s], robot [s], q1..q5
  LaserCaster laser;                  ///< if set, a LaserScan on topics.scan every laser_period
  LaserSpec laser_spec;
  double laser_period = 0.1;          ///< [s] of robot time (10 Hz, the URG-04LX's rate)
};

/// Puts any RobotBackend (the Simbody simulation in tests) on ROS the way the youBot's driver
/// (youbot_driver_ros_interface) and openni2_camera do: publishes joint_states (the arm's and,
/// as a separate message, the wheels'), odom, a registered organised XYZRGB cloud and an rgb8
/// image (and /clock), and subscribes cmd_vel and the brics_actuator arm and gripper commands.
/// Like the driver it keeps the last base velocity until a new one arrives.
class RosDriverStandIn {
 public:
  /// Initialises roscpp (once per process) and waits up to 10 s for the master.
  /// @throws std::runtime_error when no master answers.
  RosDriverStandIn(RobotBackend& robot, const RosStandInConfig& config);
  ~RosDriverStandIn();
  RosDriverStandIn(const RosDriverStandIn&) = delete;
  RosDriverStandIn& operator=(const RosDriverStandIn&) = delete;

  /// Cycles (apply commands, robot.Spin(period), publish) until `stop` becomes true.
  /// @returns the first robot error, or success when stopped.
  core::Expected<void> Run(const std::atomic<bool>& stop);

 private:
  struct Impl;  // roscpp: only in src/ros/ros_driver_stand_in.cpp
  std::unique_ptr<Impl> impl_;
};

}  // namespace youbot::hw
