#include "ros_conversions.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

namespace youbot::hw::internal {
namespace {

/// Offset of a float32 field in a PointCloud2, or -1.
int FieldOffset(const sensor_msgs::PointCloud2& cloud, const std::string& name) {
  for (const sensor_msgs::PointField& f : cloud.fields) {
    if (f.name == name && f.count >= 1 &&
        (f.datatype == sensor_msgs::PointField::FLOAT32 || name == "rgb" || name == "rgba")) {
      return static_cast<int>(f.offset);
    }
  }
  return -1;
}

float ReadFloat(const std::uint8_t* p) {
  float f;
  std::memcpy(&f, p, sizeof(f));
  return f;
}

/// Least-squares a, b of y = a·x + b.
bool FitLine(double sx, double sy, double sxx, double sxy, double n, double* a, double* b) {
  const double det = n * sxx - sx * sx;
  if (n < 10 || std::abs(det) < 1e-12) return false;
  *a = (n * sxy - sx * sy) / det;
  *b = (sy - *a * sx) / n;
  return std::isfinite(*a) && std::isfinite(*b) && *a > 0;
}

}  // namespace

ros::Time ToRosTime(double seconds) {
  if (!std::isfinite(seconds) || seconds <= 0) return ros::Time(0, 0);
  return ros::Time(seconds);
}

double ToSeconds(const ros::Time& t) { return t.toSec(); }

brics_actuator::JointPositions MakeArmPositions(const core::ArmVector& q, const ros::Time& stamp) {
  brics_actuator::JointPositions msg;
  for (int i = 0; i < 5; ++i) {
    brics_actuator::JointValue v;
    v.timeStamp = stamp;
    v.joint_uri = kArmJointNames[i];
    v.unit = kUnitRadian;
    v.value = q[i];
    msg.positions.push_back(v);
  }
  return msg;
}

brics_actuator::JointVelocities MakeArmVelocities(const core::ArmVector& qd, const ros::Time& stamp) {
  brics_actuator::JointVelocities msg;
  for (int i = 0; i < 5; ++i) {
    brics_actuator::JointValue v;
    v.timeStamp = stamp;
    v.joint_uri = kArmJointNames[i];
    v.unit = kUnitRadianPerSecond;
    v.value = qd[i];
    msg.velocities.push_back(v);
  }
  return msg;
}

brics_actuator::JointPositions MakeGripperPositions(double opening, double offset,
                                                     const ros::Time& stamp) {
  const double bar = std::clamp(0.5 * (opening - offset), 0.0, kFingerTravel);
  brics_actuator::JointPositions msg;
  for (const std::string* name : {&kGripperLeft, &kGripperRight}) {
    brics_actuator::JointValue v;
    v.timeStamp = stamp;
    v.joint_uri = *name;
    v.unit = kUnitMetre;
    v.value = bar;
    msg.positions.push_back(v);
  }
  return msg;
}

geometry_msgs::Twist MakeTwist(const core::BaseTwist& twist) {
  geometry_msgs::Twist msg;
  msg.linear.x = twist.vx;
  msg.linear.y = twist.vy;
  msg.angular.z = twist.wz;
  return msg;
}

core::BaseTwist FromTwist(const geometry_msgs::Twist& msg) {
  return core::BaseTwist{msg.linear.x, msg.linear.y, msg.angular.z};
}

std::array<std::optional<double>, 5> ReadArmValues(const std::vector<brics_actuator::JointValue>& values,
                                                   const std::string& unit) {
  std::array<std::optional<double>, 5> out;
  for (const brics_actuator::JointValue& v : values) {
    if (v.unit != unit || !std::isfinite(v.value)) continue;  // the driver warns and skips
    for (int i = 0; i < 5; ++i) {
      if (v.joint_uri == kArmJointNames[i]) out[i] = v.value;
    }
  }
  return out;
}

std::optional<double> ReadGripperOpening(const brics_actuator::JointPositions& msg, double offset) {
  std::optional<double> left, right;
  for (const brics_actuator::JointValue& v : msg.positions) {
    if (v.unit != kUnitMetre || !std::isfinite(v.value)) continue;
    if (v.joint_uri == kGripperLeft) left = v.value;
    if (v.joint_uri == kGripperRight) right = v.value;
  }
  if (!left && !right) return std::nullopt;
  const double l = left ? *left : *right;
  const double r = right ? *right : *left;
  return offset + std::clamp(l, 0.0, kFingerTravel) + std::clamp(r, 0.0, kFingerTravel);
}

JointStateReading ReadJointState(const sensor_msgs::JointState& msg, double offset) {
  std::map<std::string, std::size_t> index;
  for (std::size_t i = 0; i < msg.name.size(); ++i) index[msg.name[i]] = i;
  JointStateReading out;
  core::ArmVector q, v, tau;
  bool all = true, have_v = true, have_tau = true;
  for (int j = 0; j < 5; ++j) {
    const auto it = index.find(kArmJointNames[j]);
    if (it == index.end() || it->second >= msg.position.size()) {
      all = false;
      break;
    }
    q[j] = msg.position[it->second];
    have_v = have_v && it->second < msg.velocity.size();
    have_tau = have_tau && it->second < msg.effort.size();
    v[j] = have_v ? msg.velocity[it->second] : 0.0;
    tau[j] = have_tau ? msg.effort[it->second] : 0.0;
  }
  if (all && q.allFinite()) {
    out.q = q;
    out.v = have_v && v.allFinite() ? v : core::ArmVector::Zero();
    out.tau = have_tau && tau.allFinite() ? tau : core::ArmVector::Zero();
  }
  const auto l = index.find(kGripperLeft);
  const auto r = index.find(kGripperRight);
  if (l != index.end() && r != index.end() && l->second < msg.position.size() &&
      r->second < msg.position.size()) {
    const double sum = msg.position[l->second] + msg.position[r->second];
    if (std::isfinite(sum)) out.gripper_opening = offset + sum;
  }
  return out;
}

sensor_msgs::JointState MakeArmJointState(const core::RobotState& state, double offset,
                                          const ros::Time& stamp) {
  sensor_msgs::JointState msg;
  msg.header.stamp = stamp;
  for (int i = 0; i < 5; ++i) {
    msg.name.push_back(kArmJointNames[i]);
    msg.position.push_back(state.q[i]);
    msg.velocity.push_back(state.v[i]);
    msg.effort.push_back(state.tau[i]);
  }
  const double bar = std::max(0.0, 0.5 * (state.gripper_opening - offset));
  for (const std::string* name : {&kGripperLeft, &kGripperRight}) {
    msg.name.push_back(*name);
    msg.position.push_back(bar);
    msg.velocity.push_back(0.0);
    msg.effort.push_back(0.0);
  }
  return msg;
}

nav_msgs::Odometry MakeOdometry(const core::Pose2d& pose, const core::BaseTwist& twist,
                                const ros::Time& stamp) {
  nav_msgs::Odometry msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = "odom";
  msg.child_frame_id = "base_footprint";
  msg.pose.pose.position.x = pose.x;
  msg.pose.pose.position.y = pose.y;
  msg.pose.pose.orientation.z = std::sin(0.5 * pose.yaw);
  msg.pose.pose.orientation.w = std::cos(0.5 * pose.yaw);
  msg.twist.twist = MakeTwist(twist);
  return msg;
}

core::Pose2d ReadOdometryPose(const nav_msgs::Odometry& msg) {
  const auto& o = msg.pose.pose.orientation;
  const double yaw = std::atan2(2.0 * (o.w * o.z + o.x * o.y), 1.0 - 2.0 * (o.y * o.y + o.z * o.z));
  return core::Pose2d{msg.pose.pose.position.x, msg.pose.pose.position.y, yaw};
}

core::BaseTwist ReadOdometryTwist(const nav_msgs::Odometry& msg) { return FromTwist(msg.twist.twist); }

sensor_msgs::PointCloud2 MakeCloud(const core::RgbdFrame& frame, const ros::Time& stamp) {
  const core::CameraIntrinsics& k = frame.intrinsics;
  sensor_msgs::PointCloud2 cloud;
  cloud.header.stamp = stamp;
  cloud.header.frame_id = kCameraFrame;
  cloud.height = static_cast<std::uint32_t>(k.height);
  cloud.width = static_cast<std::uint32_t>(k.width);
  const char* names[] = {"x", "y", "z", "rgb"};
  for (int i = 0; i < 4; ++i) {
    sensor_msgs::PointField f;
    f.name = names[i];
    f.offset = static_cast<std::uint32_t>(4 * i);
    f.datatype = sensor_msgs::PointField::FLOAT32;
    f.count = 1;
    cloud.fields.push_back(f);
  }
  cloud.is_bigendian = false;
  cloud.point_step = 16;
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.is_dense = false;
  cloud.data.resize(static_cast<std::size_t>(cloud.row_step) * cloud.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * k.width + u;
      const float z = frame.depth[i];
      float p[4] = {nan, nan, nan, 0};
      if (z > 0 && std::isfinite(z)) {
        p[0] = static_cast<float>((u - k.cx) * z / k.fx);
        p[1] = static_cast<float>((v - k.cy) * z / k.fy);
        p[2] = z;
      }
      const std::uint32_t rgb = (std::uint32_t(frame.rgb[3 * i]) << 16) |
                                (std::uint32_t(frame.rgb[3 * i + 1]) << 8) | frame.rgb[3 * i + 2];
      std::memcpy(&p[3], &rgb, sizeof(rgb));
      std::memcpy(&cloud.data[i * 16], p, sizeof(p));
    }
  }
  return cloud;
}

sensor_msgs::Image MakeImage(const core::RgbdFrame& frame, const ros::Time& stamp) {
  sensor_msgs::Image image;
  image.header.stamp = stamp;
  image.header.frame_id = kCameraFrame;
  image.height = static_cast<std::uint32_t>(frame.intrinsics.height);
  image.width = static_cast<std::uint32_t>(frame.intrinsics.width);
  image.encoding = "rgb8";
  image.is_bigendian = 0;
  image.step = 3 * image.width;
  image.data = frame.rgb;
  return image;
}

core::Expected<core::RgbdFrame> ReadRgbdFrame(const sensor_msgs::PointCloud2& cloud,
                                              const sensor_msgs::Image* image,
                                              const core::CameraIntrinsics& fallback) {
  const int ox = FieldOffset(cloud, "x"), oy = FieldOffset(cloud, "y"), oz = FieldOffset(cloud, "z");
  int orgb = FieldOffset(cloud, "rgb");
  if (orgb < 0) orgb = FieldOffset(cloud, "rgba");
  if (ox < 0 || oy < 0 || oz < 0) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "point cloud without float32 x, y, z fields");
  }
  const int w = static_cast<int>(cloud.width), h = static_cast<int>(cloud.height);
  if (h < 2 || w < 2 || cloud.is_bigendian ||
      cloud.data.size() < static_cast<std::size_t>(cloud.row_step) * cloud.height ||
      cloud.point_step < 12 || cloud.row_step < cloud.point_step * cloud.width) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "point cloud is not organised (" + std::to_string(w) + " × " +
                               std::to_string(h) + ") or its data is short");
  }
  core::RgbdFrame frame;
  frame.time = ToSeconds(cloud.header.stamp);
  frame.depth.assign(static_cast<std::size_t>(w) * h, 0.0f);
  frame.rgb.assign(static_cast<std::size_t>(w) * h * 3, 128);
  const bool use_image = image != nullptr && static_cast<int>(image->width) == w &&
                         static_cast<int>(image->height) == h &&
                         (image->encoding == "rgb8" || image->encoding == "bgr8") &&
                         image->data.size() >= static_cast<std::size_t>(image->step) * image->height &&
                         image->step >= 3 * image->width;
  double su = 0, sx = 0, sxx = 0, sux = 0, sv = 0, sy = 0, syy = 0, svy = 0, n = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const std::uint8_t* p = &cloud.data[static_cast<std::size_t>(v) * cloud.row_step +
                                          static_cast<std::size_t>(u) * cloud.point_step];
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      const float x = ReadFloat(p + ox), y = ReadFloat(p + oy), z = ReadFloat(p + oz);
      if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && z > 0) {
        frame.depth[i] = z;
        const double a = x / z, b = y / z;
        su += u, sx += a, sxx += a * a, sux += u * a;
        sv += v, sy += b, syy += b * b, svy += v * b;
        n += 1;
      }
      if (use_image) {
        const std::uint8_t* c = &image->data[static_cast<std::size_t>(v) * image->step + 3 * u];
        const bool bgr = image->encoding == "bgr8";
        frame.rgb[3 * i] = bgr ? c[2] : c[0];
        frame.rgb[3 * i + 1] = c[1];
        frame.rgb[3 * i + 2] = bgr ? c[0] : c[2];
      } else if (orgb >= 0) {
        std::uint32_t rgb;
        std::memcpy(&rgb, p + orgb, sizeof(rgb));
        frame.rgb[3 * i] = static_cast<std::uint8_t>((rgb >> 16) & 0xff);
        frame.rgb[3 * i + 1] = static_cast<std::uint8_t>((rgb >> 8) & 0xff);
        frame.rgb[3 * i + 2] = static_cast<std::uint8_t>(rgb & 0xff);
      }
    }
  }
  frame.intrinsics = fallback;
  frame.intrinsics.width = w;
  frame.intrinsics.height = h;
  double fx, cx, fy, cy;
  if (FitLine(sx, su, sxx, sux, n, &fx, &cx) && FitLine(sy, sv, syy, svy, n, &fy, &cy)) {
    frame.intrinsics.fx = fx;
    frame.intrinsics.cx = cx;
    frame.intrinsics.fy = fy;
    frame.intrinsics.cy = cy;
  } else if (fallback.width != w || fallback.height != h) {
    // Scale the fallback to this resolution.
    const double s = static_cast<double>(w) / std::max(1, fallback.width);
    frame.intrinsics.fx = fallback.fx * s;
    frame.intrinsics.fy = fallback.fy * s;
    frame.intrinsics.cx = (w - 1) / 2.0;
    frame.intrinsics.cy = (h - 1) / 2.0;
  }
  return frame;
}

sensor_msgs::LaserScan MakeLaserScan(const std::vector<float>& ranges, double angle_min, double increment,
                                     double range_min, double range_max, const ros::Time& stamp) {
  sensor_msgs::LaserScan scan;
  scan.header.stamp = stamp;
  scan.header.frame_id = kLaserFrame;
  scan.angle_min = static_cast<float>(angle_min);
  scan.angle_increment = static_cast<float>(increment);
  scan.angle_max = static_cast<float>(angle_min + increment * (static_cast<double>(ranges.size()) - 1));
  scan.range_min = static_cast<float>(range_min);
  scan.range_max = static_cast<float>(range_max);
  scan.ranges = ranges;
  return scan;
}

std::vector<core::ProximityReading> ReadProximityFromScan(const sensor_msgs::LaserScan& scan,
                                                          double mount_x, double mount_y,
                                                          double mount_z, double mount_yaw,
                                                          double spacing, double max_range) {
  std::vector<core::ProximityReading> out;
  const double inc = scan.angle_increment;
  if (scan.ranges.empty() || !(std::abs(inc) > 1e-9) || !(spacing > 0)) return out;
  const double first = scan.angle_min;
  const double last = first + inc * (static_cast<double>(scan.ranges.size()) - 1);
  const double lo = std::min(first, last), hi = std::max(first, last);
  const double window = 0.0175;  // ±1°
  std::vector<double> angles;
  const double eps = 1e-4;  // the scan's angles are float32
  for (double a = 0; a <= hi + eps; a += spacing) {
    if (a >= lo - eps) angles.push_back(a);
  }
  for (double a = -spacing; a >= lo - eps; a -= spacing) {
    if (a <= hi + eps) angles.insert(angles.begin(), a);
  }
  for (double a : angles) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < scan.ranges.size(); ++i) {
      const double b = first + inc * static_cast<double>(i);
      const double r = scan.ranges[i];
      if (std::abs(b - a) > window + eps || !std::isfinite(r) || r < scan.range_min || r > scan.range_max) continue;
      best = std::min(best, r);
    }
    core::ProximityReading ray;
    ray.p_BS = Eigen::Vector3d(mount_x, mount_y, mount_z);
    ray.u_B = Eigen::Vector3d(std::cos(mount_yaw + a), std::sin(mount_yaw + a), 0);
    ray.max_range = max_range;
    ray.hit = best <= max_range;
    ray.range = ray.hit ? best : max_range;
    out.push_back(ray);
  }
  return out;
}

}  // namespace youbot::hw::internal
