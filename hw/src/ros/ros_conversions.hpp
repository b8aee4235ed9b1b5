#pragma once
// The youBot ROS driver's conventions (youbot_driver_ros_interface) and the conversions between
// its messages and ours, shared by RosBackend and the stand-in bridge. roscpp only in hw/src/ros.
#include <array>
#include <optional>
#include <string>

#include <brics_actuator/JointPositions.h>
#include <brics_actuator/JointVelocities.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/PointCloud2.h>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"

namespace youbot::hw::internal {

/// Joint names of the driver's default configuration (youbot-manipulator.cfg).
inline const std::array<std::string, 5> kArmJointNames = {"arm_joint_1", "arm_joint_2", "arm_joint_3",
                                                          "arm_joint_4", "arm_joint_5"};
inline const std::string kGripperLeft = "gripper_finger_joint_l";
inline const std::string kGripperRight = "gripper_finger_joint_r";

/// Unit strings the driver compares against: boost::units::to_string(si::radian),
/// (si::radian_per_second), (si::meter). A command in any other unit is ignored by the driver.
inline const std::string kUnitRadian = "rad";
inline const std::string kUnitRadianPerSecond = "s^-1 rad";
inline const std::string kUnitMetre = "m";

/// Travel of one gripper bar [m] (youbot-reference.md: 0–0.0115 m each).
inline constexpr double kFingerTravel = 0.0115;

/// The optical frame the openni2 driver stamps registered clouds with.
inline const std::string kCameraFrame = "camera_rgb_optical_frame";

/// Seconds ↔ ros::Time (negative or non-finite seconds give time 0).
ros::Time ToRosTime(double seconds);
double ToSeconds(const ros::Time& t);

/// Arm position command in the driver's names and units (q_u is the driver's convention).
brics_actuator::JointPositions MakeArmPositions(const core::ArmVector& q, const ros::Time& stamp);
/// Arm velocity command [rad/s].
brics_actuator::JointVelocities MakeArmVelocities(const core::ArmVector& v, const ros::Time& stamp);
/// Gripper command: both bars at (opening − offset)/2, clamped to [0, kFingerTravel].
brics_actuator::JointPositions MakeGripperPositions(double opening, double offset,
                                                     const ros::Time& stamp);
geometry_msgs::Twist MakeTwist(const core::BaseTwist& twist);
core::BaseTwist FromTwist(const geometry_msgs::Twist& msg);

/// What a JointPositions / JointVelocities command asks of the arm: the values of the named
/// arm joints in the expected unit (a joint not named keeps nullopt, as in the driver).
std::array<std::optional<double>, 5> ReadArmValues(const std::vector<brics_actuator::JointValue>& values,
                                                   const std::string& unit);
/// Opening [m] from a gripper command (offset + both bars; a missing bar counts as the other).
std::optional<double> ReadGripperOpening(const brics_actuator::JointPositions& msg, double offset);

/// What one joint_states message says (the driver publishes the arm and the wheels as separate
/// messages on the same topic, so each part is optional).
struct JointStateReading {
  std::optional<core::ArmVector> q, v, tau;  ///< all five arm joints present, else nullopt
  std::optional<double> gripper_opening;       ///< offset + left + right bar [m]
};
JointStateReading ReadJointState(const sensor_msgs::JointState& msg, double offset);

/// joint_states of the arm as the driver publishes them (5 joints + 2 fingers, position and
/// velocity; effort as a bonus).
sensor_msgs::JointState MakeArmJointState(const core::RobotState& state, double offset,
                                          const ros::Time& stamp);

/// Odometry (frame odom, child base_footprint) ↔ pose and twist in B.
nav_msgs::Odometry MakeOdometry(const core::Pose2d& pose, const core::BaseTwist& twist,
                                const ros::Time& stamp);
core::Pose2d ReadOdometryPose(const nav_msgs::Odometry& msg);
core::BaseTwist ReadOdometryTwist(const nav_msgs::Odometry& msg);

/// An organised XYZRGB cloud (float32 x, y, z, packed rgb; NaN where there is no depth) in
/// the optical frame, as openni2 / depth_image_proc publish it, and the matching rgb8 image.
sensor_msgs::PointCloud2 MakeCloud(const core::RgbdFrame& frame, const ros::Time& stamp);
sensor_msgs::Image MakeImage(const core::RgbdFrame& frame, const ros::Time& stamp);

/// An RGB-D frame from an organised cloud in the optical frame (depth = z) and, when it has the
/// cloud's size and an rgb8/bgr8 encoding, the image for colour (else the cloud's rgb field,
/// else grey). Intrinsics are the least-squares fit of u = fx·x/z + cx, v = fy·y/z + cy over
/// the cloud's valid points (exact for a pinhole cloud); `fallback` when fewer than 10 points.
/// X_WC is left identity. kInvalidArgument for an unorganised cloud or missing x/y/z fields.
core::Expected<core::RgbdFrame> ReadRgbdFrame(const sensor_msgs::PointCloud2& cloud,
                                              const sensor_msgs::Image* image,
                                              const core::CameraIntrinsics& fallback);

/// The frame the youBot's front laser is stamped with.
inline const std::string kLaserFrame = "base_laser_front_link";

/// A LaserScan of `ranges` (+inf = nothing) from angle_min in steps of increment [rad].
sensor_msgs::LaserScan MakeLaserScan(const std::vector<float>& ranges, double angle_min, double increment,
                                     double range_min, double range_max, const ros::Time& stamp);

/// Proximity rays from a scan: one every `spacing` from angle 0 both ways within the scan's
/// range, each the nearest valid reading within ±1° of its angle; origin `mount`, directions
/// turned by mount.yaw, in B. Readings beyond `max_range` (or invalid) are "no hit".
std::vector<core::ProximityReading> ReadProximityFromScan(const sensor_msgs::LaserScan& scan,
                                                          double mount_x, double mount_y,
                                                          double mount_z, double mount_yaw,
                                                          double spacing, double max_range);

}  // namespace youbot::hw::internal
