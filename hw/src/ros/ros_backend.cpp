#include "youbot/hw/ros_backend.hpp"

#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "ros_conversions.hpp"

namespace youbot::hw {
namespace {

using Clock = std::chrono::steady_clock;
using core::ErrorCode;
using core::MakeError;

double Age(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

constexpr double kHoldingMargin = 0.002;   // [m] fingers this far short of the command: holding
constexpr double kFingerStillBand = 3e-4;  // [m] opening changes below this count as stopped
constexpr double kFingerStillTime = 0.25;  // [s] of robot time without change: stopped

/// ros::init once per process, with the configured remappings and special keys.
void InitRosOnce(const RosConfig& config) {
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  if (ros::isInitialized()) return;
  ros::M_string remappings;
  for (const std::string& arg : config.ros_args) {
    const std::size_t pos = arg.find(":=");
    if (pos == std::string::npos || pos == 0) continue;
    remappings[arg.substr(0, pos)] = arg.substr(pos + 2);
  }
  ros::init(remappings, config.node_name,
            ros::init_options::NoSigintHandler | ros::init_options::NoRosout);
}

}  // namespace

struct RosBackend::Impl {
  RosConfig config;
  ros::CallbackQueue queue;
  std::unique_ptr<ros::NodeHandle> nh;
  std::unique_ptr<ros::AsyncSpinner> spinner;
  ros::Publisher cmd_vel, arm_position, arm_velocity, gripper;
  ros::Subscriber joint_states, odom, cloud, image, scan;

  mutable std::mutex mutex;  // guards everything below
  // Measurements.
  std::optional<core::ArmVector> q, v, tau;
  ros::Time joint_stamp;
  Clock::time_point joint_wall;
  std::optional<double> opening;
  Clock::time_point gripper_wall;
  double opening_ref = -1;  // for "fingers stopped"
  double opening_ref_time = 0;
  double joint_time = 0;
  std::optional<core::Pose2d> pose;
  core::BaseTwist twist;
  Clock::time_point odom_wall;
  sensor_msgs::PointCloud2ConstPtr last_cloud;
  Clock::time_point cloud_wall;
  sensor_msgs::ImageConstPtr last_image;
  sensor_msgs::LaserScanConstPtr last_scan;
  Clock::time_point scan_wall;
  std::optional<core::RgbdFrame> frame;  // converted last_cloud
  ros::Time frame_stamp;
  // Commands.
  std::optional<double> gripper_command;
  bool base_moving = false;  // the last Twist published was not zero
  Clock::time_point base_wall;
  bool arm_velocity_moving = false;
  Clock::time_point arm_velocity_wall;
  bool estop = false;
  std::uint64_t watchdog_stops = 0;

  std::atomic<bool> running{true};
  std::condition_variable wake;
  std::thread watchdog;

  explicit Impl(const RosConfig& c) : config(c) {}

  void OnJointState(const sensor_msgs::JointState::ConstPtr& msg) {
    const internal::JointStateReading r = internal::ReadJointState(*msg, config.gripper_offset);
    std::lock_guard<std::mutex> lock(mutex);
    const ros::Time stamp = msg->header.stamp.isZero() ? ros::Time::now() : msg->header.stamp;
    if (r.q) {
      q = r.q;
      v = r.v;
      tau = r.tau;
      joint_stamp = stamp;
      joint_time = internal::ToSeconds(stamp);
      joint_wall = Clock::now();
    }
    if (r.gripper_opening) {
      const double t = internal::ToSeconds(stamp);
      if (opening_ref < 0 || std::abs(*r.gripper_opening - opening_ref) > kFingerStillBand) {
        opening_ref = *r.gripper_opening;
        opening_ref_time = t;
      }
      opening = r.gripper_opening;
      gripper_wall = Clock::now();
    }
  }

  void OnOdometry(const nav_msgs::Odometry::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    pose = internal::ReadOdometryPose(*msg);
    twist = internal::ReadOdometryTwist(*msg);
    odom_wall = Clock::now();
  }

  void OnCloud(const sensor_msgs::PointCloud2::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    last_cloud = msg;
    cloud_wall = Clock::now();
  }

  void OnImage(const sensor_msgs::Image::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    last_image = msg;
  }

  void OnScan(const sensor_msgs::LaserScan::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    last_scan = msg;
    scan_wall = Clock::now();
  }

  void PublishZeroBase() {  // mutex held
    cmd_vel.publish(internal::MakeTwist(core::BaseTwist{}));
    base_moving = false;
  }

  /// The base watchdog (and the arm's velocity mode, which the driver also keeps forever).
  void RunWatchdog() {
    const auto period = std::chrono::duration<double>(config.watchdog_period);
    std::unique_lock<std::mutex> lock(mutex);
    while (running) {
      wake.wait_for(lock, period);
      if (!running) break;
      if (base_moving && Age(base_wall) > config.base_command_timeout) {
        PublishZeroBase();
        ++watchdog_stops;
      }
      if (arm_velocity_moving && Age(arm_velocity_wall) > config.base_command_timeout) {
        arm_velocity.publish(internal::MakeArmVelocities(core::ArmVector::Zero(), ros::Time::now()));
        arm_velocity_moving = false;
        ++watchdog_stops;
      }
    }
  }
};

RosBackend::RosBackend(const RosConfig& config) : impl_(std::make_unique<Impl>(config)) {
  InitRosOnce(config);
  const auto deadline = Clock::now() + std::chrono::duration<double>(config.connect_timeout);
  while (!ros::master::check()) {
    if (Clock::now() > deadline) {
      throw std::runtime_error("no ROS master answers at " + ros::master::getURI() + " (ROS_MASTER_URI)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  Impl& m = *impl_;
  m.nh = std::make_unique<ros::NodeHandle>();
  m.nh->setCallbackQueue(&m.queue);
  const RosTopics& t = config.topics;
  m.cmd_vel = m.nh->advertise<geometry_msgs::Twist>(t.cmd_vel, 10);
  m.arm_position = m.nh->advertise<brics_actuator::JointPositions>(t.arm_position, 10);
  m.arm_velocity = m.nh->advertise<brics_actuator::JointVelocities>(t.arm_velocity, 10);
  m.gripper = m.nh->advertise<brics_actuator::JointPositions>(t.gripper_position, 10);
  const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
  m.joint_states = m.nh->subscribe(t.joint_states, 20, &Impl::OnJointState, &m, hints);
  m.odom = m.nh->subscribe(t.odom, 20, &Impl::OnOdometry, &m, hints);
  m.cloud = m.nh->subscribe(t.cloud, 1, &Impl::OnCloud, &m, hints);
  m.image = m.nh->subscribe(t.image, 1, &Impl::OnImage, &m, hints);
  m.scan = m.nh->subscribe(t.scan, 1, &Impl::OnScan, &m, hints);
  m.spinner = std::make_unique<ros::AsyncSpinner>(1, &m.queue);
  m.spinner->start();
  m.watchdog = std::thread([&m] { m.RunWatchdog(); });
}

RosBackend::~RosBackend() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.running = false;
    m.PublishZeroBase();  // whatever happened before: the driver must not keep a velocity
  }
  m.wake.notify_all();
  m.watchdog.join();
  // Give the publisher's connections a moment to flush the last zero.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  m.spinner->stop();
  m.joint_states.shutdown();
  m.odom.shutdown();
  m.cloud.shutdown();
  m.image.shutdown();
  m.scan.shutdown();
  m.cmd_vel.shutdown();
  m.arm_position.shutdown();
  m.arm_velocity.shutdown();
  m.gripper.shutdown();
}

core::Expected<void> RosBackend::Spin(double dt) {
  if (!std::isfinite(dt) || dt < 0) {
    return MakeError(ErrorCode::kInvalidArgument, "dt = " + std::to_string(dt) + " s: must be finite and >= 0");
  }
  const ros::Time start = ros::Time::now();
  const auto wall_deadline = Clock::now() + std::chrono::duration<double>(2 * dt + 0.1);
  while (Clock::now() < wall_deadline && ros::ok()) {
    const double left = dt - (ros::Time::now() - start).toSec();
    if (!start.isZero() && left <= 0) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(std::clamp(left, 0.0005, 0.005)));
  }
  return {};
}

core::Expected<core::RobotState> RosBackend::ReadState() {
  Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  if (!m.q) {
    return MakeError(ErrorCode::kHardwareFault, "no arm joint_states yet on " + m.joint_states.getTopic());
  }
  if (!m.pose) return MakeError(ErrorCode::kHardwareFault, "no odometry yet on " + m.odom.getTopic());
  const double joint_age = Age(m.joint_wall), odom_age = Age(m.odom_wall);
  if (joint_age > m.config.state_timeout) {
    return MakeError(ErrorCode::kHardwareFault,
                     "joint_states stale: last one " + std::to_string(joint_age) + " s ago");
  }
  if (odom_age > m.config.state_timeout) {
    return MakeError(ErrorCode::kHardwareFault, "odom stale: last one " + std::to_string(odom_age) + " s ago");
  }
  core::RobotState out;
  out.time = m.joint_time;
  out.odometry = *m.pose;
  out.has_ground_truth = false;
  out.base_velocity = m.twist;
  out.q = *m.q;
  out.v = *m.v;
  out.tau = *m.tau;
  out.gripper_opening = m.opening.value_or(m.config.gripper_offset);
  const bool still = m.opening && m.joint_time - m.opening_ref_time >= kFingerStillTime;
  out.gripper_holding = still && m.gripper_command && *m.opening > *m.gripper_command + kHoldingMargin;
  return out;
}

core::Expected<void> RosBackend::Send(const core::RobotCommand& command) {
  const bool base_ok = std::isfinite(command.base.vx) && std::isfinite(command.base.vy) &&
                       std::isfinite(command.base.wz);
  if (command.has_base && !base_ok) return MakeError(ErrorCode::kInvalidArgument, "base: non-finite twist");
  if (command.arm_mode != core::ArmMode::kNone && !command.arm.allFinite()) {
    return MakeError(ErrorCode::kInvalidArgument, "arm: non-finite set-point");
  }
  if (command.arm_mode == core::ArmMode::kTorque) {
    return MakeError(ErrorCode::kInvalidArgument,
                     "arm: torque mode is not available through the youBot ROS driver");
  }
  if (command.has_gripper && !std::isfinite(command.gripper_opening)) {
    return MakeError(ErrorCode::kInvalidArgument, "gripper_opening: non-finite");
  }
  Impl& m = *impl_;
  const ros::Time now = ros::Time::now();
  std::lock_guard<std::mutex> lock(m.mutex);
  m.estop = false;
  if (command.has_base) {
    m.cmd_vel.publish(internal::MakeTwist(command.base));
    m.base_moving = command.base.vx != 0 || command.base.vy != 0 || command.base.wz != 0;
    m.base_wall = Clock::now();
  }
  switch (command.arm_mode) {
    case core::ArmMode::kNone:
    case core::ArmMode::kTorque:
      break;
    case core::ArmMode::kPosition:
      m.arm_position.publish(internal::MakeArmPositions(command.arm, now));
      m.arm_velocity_moving = false;
      break;
    case core::ArmMode::kVelocity:
      m.arm_velocity.publish(internal::MakeArmVelocities(command.arm, now));
      m.arm_velocity_moving = !command.arm.isZero();
      m.arm_velocity_wall = Clock::now();
      break;
  }
  if (command.has_gripper) {
    const double lo = m.config.gripper_offset, hi = lo + 2 * internal::kFingerTravel;
    m.gripper_command = std::clamp(command.gripper_opening, lo, hi);
    m.gripper.publish(internal::MakeGripperPositions(*m.gripper_command, m.config.gripper_offset, now));
  }
  return {};
}

core::Expected<core::RgbdFrame> RosBackend::ReadCamera() {
  Impl& m = *impl_;
  sensor_msgs::PointCloud2ConstPtr cloud;
  sensor_msgs::ImageConstPtr image;
  std::optional<core::Pose2d> pose;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    if (!m.last_cloud) return MakeError(ErrorCode::kHardwareFault, "no point cloud yet on " + m.cloud.getTopic());
    const double age = Age(m.cloud_wall);
    if (age > m.config.camera_timeout) {
      return MakeError(ErrorCode::kHardwareFault, "point cloud stale: last one " + std::to_string(age) + " s ago");
    }
    if (m.frame && m.frame_stamp == m.last_cloud->header.stamp) return *m.frame;
    cloud = m.last_cloud;
    image = m.last_image;
    pose = m.pose;
  }
  // Colour from the image only when it belongs to the same exposure (within 50 ms).
  const bool image_matches = image && std::abs((image->header.stamp - cloud->header.stamp).toSec()) < 0.05;
  const core::CameraIntrinsics fallback = MakeDefaultCameraIntrinsics();
  auto frame = internal::ReadRgbdFrame(*cloud, image_matches ? image.get() : nullptr, fallback);
  if (!frame) return MakeError(ErrorCode::kHardwareFault, "point cloud: " + frame.error().message);
  frame->X_WC = CalcCameraPose(pose.value_or(core::Pose2d{}), m.config.camera_mount);
  std::lock_guard<std::mutex> lock(m.mutex);
  m.frame = *frame;
  m.frame_stamp = cloud->header.stamp;
  return *frame;
}

core::Expected<std::vector<core::ProximityReading>> RosBackend::ReadProximity() {
  Impl& m = *impl_;
  sensor_msgs::LaserScanConstPtr scan;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    if (!m.last_scan) return std::vector<core::ProximityReading>{};  // no laser on this robot
    const double age = Age(m.scan_wall);
    if (age > m.config.state_timeout) {
      return MakeError(ErrorCode::kHardwareFault, "laser scan stale: last one " + std::to_string(age) + " s ago");
    }
    scan = m.last_scan;
  }
  const LaserMount& l = m.config.laser_mount;
  return internal::ReadProximityFromScan(*scan, l.x, l.y, l.z, l.yaw, m.config.ray_spacing,
                                         m.config.ray_max_range);
}

void RosBackend::EmergencyStop() noexcept {
  try {
    Impl& m = *impl_;
    std::lock_guard<std::mutex> lock(m.mutex);
    m.estop = true;
    m.PublishZeroBase();
    if (m.arm_velocity_moving) {
      m.arm_velocity.publish(internal::MakeArmVelocities(core::ArmVector::Zero(), ros::Time::now()));
      m.arm_velocity_moving = false;
    }
    if (m.q) m.arm_position.publish(internal::MakeArmPositions(*m.q, ros::Time::now()));
  } catch (...) {
    // Never fails: the watchdog still zeroes the base after base_command_timeout.
  }
}

double RosBackend::base_command_timeout() const { return impl_->config.base_command_timeout; }

const RosConfig& RosBackend::config() const { return impl_->config; }

std::vector<RosMessageInfo> BricsActuatorMessages() {
  using namespace ros::message_traits;
  std::vector<RosMessageInfo> out;
  auto add = [&out](auto tag) {
    using M = decltype(tag);
    out.push_back({DataType<M>::value(), MD5Sum<M>::value(), Definition<M>::value()});
  };
  add(brics_actuator::Poison());
  add(brics_actuator::JointValue());
  add(brics_actuator::JointPositions());
  add(brics_actuator::JointVelocities());
  return out;
}

}  // namespace youbot::hw
