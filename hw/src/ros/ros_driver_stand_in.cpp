#include "youbot/hw/ros_driver_stand_in.hpp"

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>

#include <chrono>
#include <cstdio>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "ros_conversions.hpp"

namespace youbot::hw {
namespace {

double SteadySeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

struct RosDriverStandIn::Impl {
  Impl(RobotBackend& r, const RosStandInConfig& c) : robot(r), config(c) {}

  RobotBackend& robot;
  RosStandInConfig config;
  ros::CallbackQueue queue;
  std::unique_ptr<ros::NodeHandle> nh;
  std::unique_ptr<ros::AsyncSpinner> spinner;
  ros::Publisher joint_states, odom, cloud, image, clock, scan;
  ros::Subscriber cmd_vel, arm_position, arm_velocity, gripper;
  std::FILE* cmd_vel_log = nullptr;
  std::FILE* arm_log = nullptr;

  std::mutex mutex;  // guards the pending commands and robot_time
  core::BaseTwist twist;  // the last cmd_vel: kept forever, like the driver
  std::optional<std::array<std::optional<double>, 5>> arm_position_cmd, arm_velocity_cmd;
  std::optional<double> gripper_cmd;
  double robot_time = 0;

  void OnCmdVel(const geometry_msgs::Twist::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    twist = internal::FromTwist(*msg);
    if (cmd_vel_log) {
      std::fprintf(cmd_vel_log, "%.6f %.6f %.6f %.6f %.6f\n", SteadySeconds(), robot_time, twist.vx,
                   twist.vy, twist.wz);
      std::fflush(cmd_vel_log);
    }
  }
  void OnArmPosition(const brics_actuator::JointPositions::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    arm_position_cmd = internal::ReadArmValues(msg->positions, internal::kUnitRadian);
    arm_velocity_cmd.reset();
    if (arm_log) {
      std::fprintf(arm_log, "%.6f %.6f", SteadySeconds(), robot_time);
      for (const auto& v : *arm_position_cmd) std::fprintf(arm_log, " %.6f", v.value_or(NAN));
      std::fprintf(arm_log, "\n");
      std::fflush(arm_log);
    }
  }
  void OnArmVelocity(const brics_actuator::JointVelocities::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    arm_velocity_cmd = internal::ReadArmValues(msg->velocities, internal::kUnitRadianPerSecond);
    arm_position_cmd.reset();
  }
  void OnGripper(const brics_actuator::JointPositions::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex);
    if (auto o = internal::ReadGripperOpening(*msg, config.gripper_offset)) gripper_cmd = o;
  }
};

RosDriverStandIn::RosDriverStandIn(RobotBackend& robot, const RosStandInConfig& config)
    : impl_(std::make_unique<Impl>(robot, config)) {
  if (!ros::isInitialized()) {
    ros::M_string remappings;
    for (const std::string& arg : config.ros_args) {
      const std::size_t pos = arg.find(":=");
      if (pos != std::string::npos && pos > 0) remappings[arg.substr(0, pos)] = arg.substr(pos + 2);
    }
    ros::init(remappings, config.node_name, ros::init_options::NoSigintHandler | ros::init_options::NoRosout);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!ros::master::check()) {
    if (std::chrono::steady_clock::now() > deadline) {
      throw std::runtime_error("no ROS master answers at " + ros::master::getURI());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  Impl& m = *impl_;
  if (!config.cmd_vel_log.empty()) m.cmd_vel_log = std::fopen(config.cmd_vel_log.c_str(), "w");
  if (!config.arm_log.empty()) m.arm_log = std::fopen(config.arm_log.c_str(), "w");
  // Set before anyone else starts: nodes read /use_sim_time when they start (this one already
  // has, so it stamps with the robot's time explicitly).
  if (config.sim_time) ros::param::set("/use_sim_time", true);
  m.nh = std::make_unique<ros::NodeHandle>();
  m.nh->setCallbackQueue(&m.queue);
  const RosTopics& t = config.topics;
  m.joint_states = m.nh->advertise<sensor_msgs::JointState>(t.joint_states, 10);
  m.odom = m.nh->advertise<nav_msgs::Odometry>(t.odom, 10);
  m.cloud = m.nh->advertise<sensor_msgs::PointCloud2>(t.cloud, 1);
  m.image = m.nh->advertise<sensor_msgs::Image>(t.image, 1);
  if (config.sim_time) m.clock = m.nh->advertise<rosgraph_msgs::Clock>("/clock", 10);
  if (config.laser) m.scan = m.nh->advertise<sensor_msgs::LaserScan>(t.scan, 1);
  const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
  m.cmd_vel = m.nh->subscribe(t.cmd_vel, 1000, &Impl::OnCmdVel, &m, hints);
  m.arm_position = m.nh->subscribe(t.arm_position, 1000, &Impl::OnArmPosition, &m, hints);
  m.arm_velocity = m.nh->subscribe(t.arm_velocity, 1000, &Impl::OnArmVelocity, &m, hints);
  m.gripper = m.nh->subscribe(t.gripper_position, 1000, &Impl::OnGripper, &m, hints);
  m.spinner = std::make_unique<ros::AsyncSpinner>(1, &m.queue);
  m.spinner->start();
}

RosDriverStandIn::~RosDriverStandIn() {
  Impl& m = *impl_;
  m.spinner->stop();
  for (ros::Subscriber* s : {&m.cmd_vel, &m.arm_position, &m.arm_velocity, &m.gripper}) s->shutdown();
  for (ros::Publisher* p : {&m.joint_states, &m.odom, &m.cloud, &m.image, &m.clock, &m.scan}) p->shutdown();
  if (m.cmd_vel_log) std::fclose(m.cmd_vel_log);
  if (m.arm_log) std::fclose(m.arm_log);
}

core::Expected<void> RosDriverStandIn::Run(const std::atomic<bool>& stop) {
  Impl& m = *impl_;
  double last_camera = -1e9, last_scan = -1e9;
  std::optional<core::RobotState> state;
  while (!stop && ros::ok()) {
    // 1. The commands received since the last cycle; the base velocity is renewed every cycle
    // (the robot's own set-point expiry stands for the driver's motor controllers, which hold
    // the last velocity forever).
    core::RobotCommand cmd;
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      cmd.has_base = true;
      cmd.base = m.twist;
      const auto fill = [&](const std::array<std::optional<double>, 5>& values, core::ArmMode mode) {
        cmd.arm_mode = mode;
        for (int i = 0; i < 5; ++i) {
          const double keep = mode == core::ArmMode::kPosition && state ? state->q[i] : 0.0;
          cmd.arm[i] = values[i].value_or(keep);
        }
      };
      if (m.arm_position_cmd) fill(*m.arm_position_cmd, core::ArmMode::kPosition);
      if (m.arm_velocity_cmd) fill(*m.arm_velocity_cmd, core::ArmMode::kVelocity);
      m.arm_position_cmd.reset();
      if (m.gripper_cmd) {
        cmd.has_gripper = true;
        cmd.gripper_opening = *m.gripper_cmd;
        m.gripper_cmd.reset();
      }
    }
    if (auto ok = m.robot.Send(cmd); !ok) return ok;
    // Velocity mode: the set-point is renewed like the base's (sent once by the client).
    if (auto ok = m.robot.Spin(m.config.period); !ok) return ok;
    auto read = m.robot.ReadState();
    if (!read) return tl::unexpected(read.error());
    state = *read;
    {
      std::lock_guard<std::mutex> lock(m.mutex);
      m.robot_time = state->time;
    }
    // 2. Publish like the driver: /clock first, so that the stamps are never in the future.
    const ros::Time stamp = internal::ToRosTime(state->time);
    if (m.config.sim_time) {
      rosgraph_msgs::Clock clock;
      clock.clock = stamp;
      m.clock.publish(clock);
    }
    m.odom.publish(internal::MakeOdometry(state->odometry, state->base_velocity, stamp));
    m.joint_states.publish(internal::MakeArmJointState(*state, m.config.gripper_offset, stamp));
    sensor_msgs::JointState wheels;  // the driver's second message on the same topic
    wheels.header.stamp = stamp;
    for (const char* name : {"wheel_joint_fl", "wheel_joint_fr", "wheel_joint_bl", "wheel_joint_br"}) {
      wheels.name.push_back(name);
      wheels.position.push_back(0.0);
      wheels.velocity.push_back(0.0);
    }
    m.joint_states.publish(wheels);
    if (m.config.laser && state->time - last_scan >= m.config.laser_period - 1e-9) {
      last_scan = state->time;
      const LaserSpec& l = m.config.laser_spec;
      m.scan.publish(internal::MakeLaserScan(m.config.laser(*state, l), l.angle_min, l.increment,
                                             l.range_min, l.range_max, stamp));
    }
    if (state->time - last_camera >= m.config.camera_period - 1e-9) {
      last_camera = state->time;
      if (auto frame = m.robot.ReadCamera()) {
        const ros::Time frame_stamp = internal::ToRosTime(frame->time);
        if (m.cloud.getNumSubscribers() > 0) m.cloud.publish(internal::MakeCloud(*frame, frame_stamp));
        if (m.image.getNumSubscribers() > 0) m.image.publish(internal::MakeImage(*frame, frame_stamp));
      }
    }
  }
  return {};
}

}  // namespace youbot::hw
