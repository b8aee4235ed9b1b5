#include "ros_conversions.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "youbot/core/frames.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/hw/scene_json.hpp"

namespace youbot::hw::internal {
namespace {

const ros::Time kStamp(12.5);

TEST(DriverConvention, ArmCommandsUseTheDriversNamesAndRadians) {
  const core::ArmVector q = (core::ArmVector() << 2.9, 1.1, -2.5, 1.7, 2.9).finished();
  const brics_actuator::JointPositions msg = MakeArmPositions(q, kStamp);
  ASSERT_EQ(msg.positions.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(msg.positions[i].joint_uri, "arm_joint_" + std::to_string(i + 1));
    EXPECT_EQ(msg.positions[i].unit, "rad");
    EXPECT_EQ(msg.positions[i].value, q[i]);  // q_u is the driver's own convention: no offset
  }
  const auto back = ReadArmValues(msg.positions, kUnitRadian);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(back[i].value_or(-1), q[i]);
  // A value in another unit is ignored (the driver warns and skips it).
  EXPECT_FALSE(ReadArmValues(msg.positions, kUnitRadianPerSecond)[0].has_value());
  const brics_actuator::JointVelocities v = MakeArmVelocities(q, kStamp);
  EXPECT_EQ(v.velocities[2].unit, "s^-1 rad");
}

TEST(DriverConvention, GripperOpeningIsOffsetPlusBothBars) {
  const double offset = 0.02;
  const brics_actuator::JointPositions msg = MakeGripperPositions(0.035, offset, kStamp);
  ASSERT_EQ(msg.positions.size(), 2u);
  EXPECT_EQ(msg.positions[0].joint_uri, "gripper_finger_joint_l");
  EXPECT_EQ(msg.positions[1].joint_uri, "gripper_finger_joint_r");
  EXPECT_EQ(msg.positions[0].unit, "m");
  EXPECT_NEAR(msg.positions[0].value, 0.0075, 1e-12);
  EXPECT_NEAR(ReadGripperOpening(msg, offset).value_or(0), 0.035, 1e-12);
  // Clamped to each bar's travel (0–0.0115 m).
  EXPECT_NEAR(MakeGripperPositions(0.1, offset, kStamp).positions[0].value, 0.0115, 1e-12);
  EXPECT_NEAR(MakeGripperPositions(0.0, offset, kStamp).positions[1].value, 0.0, 1e-12);
}

TEST(DriverConvention, JointStatesOfArmAndWheelsAreReadSeparately) {
  core::RobotState state;
  state.q << 0.1, 0.2, -0.3, 0.4, 0.5;
  state.v << 0.01, 0.02, 0.03, 0.04, 0.05;
  state.gripper_opening = 0.03;
  const sensor_msgs::JointState arm = MakeArmJointState(state, 0.02, kStamp);
  const JointStateReading r = ReadJointState(arm, 0.02);
  ASSERT_TRUE(r.q.has_value());
  EXPECT_TRUE(r.q->isApprox(state.q));
  EXPECT_TRUE(r.v->isApprox(state.v));
  EXPECT_NEAR(r.gripper_opening.value_or(0), 0.03, 1e-12);

  sensor_msgs::JointState wheels;  // the driver's base/joint_states, remapped to the same topic
  wheels.name = {"wheel_joint_fl", "wheel_joint_fr", "wheel_joint_bl", "wheel_joint_br"};
  wheels.position = {1, 2, 3, 4};
  const JointStateReading w = ReadJointState(wheels, 0.02);
  EXPECT_FALSE(w.q.has_value());
  EXPECT_FALSE(w.gripper_opening.has_value());

  sensor_msgs::JointState shuffled = arm;  // order does not matter, names do
  std::swap(shuffled.name[0], shuffled.name[4]);
  std::swap(shuffled.position[0], shuffled.position[4]);
  EXPECT_TRUE(ReadJointState(shuffled, 0.02).q->isApprox(state.q));
}

TEST(DriverConvention, OdometryPoseRoundTrips) {
  for (double yaw : {-3.0, -1.0, 0.0, 0.7, 3.1}) {
    const nav_msgs::Odometry o = MakeOdometry({1.5, -0.25, yaw}, {0.1, 0.2, 0.3}, kStamp);
    EXPECT_EQ(o.header.frame_id, "odom");
    EXPECT_EQ(o.child_frame_id, "base_footprint");
    const core::Pose2d p = ReadOdometryPose(o);
    EXPECT_NEAR(p.x, 1.5, 1e-12);
    EXPECT_NEAR(p.y, -0.25, 1e-12);
    EXPECT_NEAR(p.yaw, yaw, 1e-12);
    EXPECT_NEAR(ReadOdometryTwist(o).wz, 0.3, 1e-12);
  }
}

TEST(LaserScan, ProximityRaysEveryThirtyDegreesFromTheMount) {
  // ±120° in 1° steps, everything at 2 m except a near reading 0.5° off straight ahead.
  std::vector<float> ranges(241, 2.0f);
  ranges[120] = 0.8f;   // 0°
  ranges[121] = 0.6f;   // +1°: within the ±1° window of the 0° ray, the nearest wins
  ranges[150] = std::numeric_limits<float>::infinity();  // +30°: nothing
  ranges[60] = 1.2f;    // −60°
  const double deg = core::kPi / 180;
  const sensor_msgs::LaserScan scan = MakeLaserScan(ranges, -120 * deg, deg, 0.02, 5.6, kStamp);
  EXPECT_EQ(scan.header.frame_id, "base_laser_front_link");
  const std::vector<core::ProximityReading> rays =
      ReadProximityFromScan(scan, 0.30, 0.0, 0.054, 0.0, 30 * deg, 1.5);
  ASSERT_EQ(rays.size(), 9u);  // −120, −90, …, +120
  auto at = [&](double angle) {
    for (const auto& r : rays) {
      if (std::abs(std::atan2(r.u_B.y(), r.u_B.x()) - angle * deg) < 1e-6) return r;
    }
    ADD_FAILURE() << "no ray at " << angle;
    return core::ProximityReading{};
  };
  EXPECT_TRUE(at(0).hit);
  EXPECT_NEAR(at(0).range, 0.6, 1e-6);
  EXPECT_FALSE(at(30).hit);       // +inf
  EXPECT_FALSE(at(90).hit);       // 2 m is beyond the 1.5 m ray range
  EXPECT_NEAR(at(90).range, 1.5, 1e-12);
  EXPECT_NEAR(at(-60).range, 1.2, 1e-6);
  EXPECT_TRUE(at(-60).hit);
  EXPECT_TRUE(at(120).p_BS.isApprox(Eigen::Vector3d(0.30, 0, 0.054)));
  // A turned mount turns the rays, not the readings.
  const auto turned = ReadProximityFromScan(scan, 0.30, 0.0, 0.054, 0.5, 30 * deg, 1.5);
  EXPECT_NEAR(std::atan2(turned[4].u_B.y(), turned[4].u_B.x()), 0.5, 1e-9);
  EXPECT_NEAR(turned[4].range, 0.6, 1e-6);
}

core::RgbdFrame RenderDemoFrame() {
  RaycastCamera camera(MakeDemoScene());
  return camera.Render(CalcCameraPose(core::Pose2d{}), 3.25);
}

TEST(CameraMessages, CloudAndImageRoundTripToTheSameFrame) {
  const core::RgbdFrame frame = RenderDemoFrame();
  const sensor_msgs::PointCloud2 cloud = MakeCloud(frame, ToRosTime(frame.time));
  const sensor_msgs::Image image = MakeImage(frame, ToRosTime(frame.time));
  EXPECT_EQ(cloud.header.frame_id, "camera_rgb_optical_frame");
  EXPECT_EQ(cloud.width, 320u);
  EXPECT_EQ(cloud.height, 240u);
  core::CameraIntrinsics wrong;  // the fit must not need it
  wrong.fx = wrong.fy = 1;
  auto back = ReadRgbdFrame(cloud, &image, wrong);
  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_NEAR(back->time, frame.time, 1e-6);
  EXPECT_NEAR(back->intrinsics.fx, frame.intrinsics.fx, 1e-2);
  EXPECT_NEAR(back->intrinsics.fy, frame.intrinsics.fy, 1e-2);
  EXPECT_NEAR(back->intrinsics.cx, frame.intrinsics.cx, 1e-2);
  EXPECT_NEAR(back->intrinsics.cy, frame.intrinsics.cy, 1e-2);
  int valid = 0;
  for (std::size_t i = 0; i < frame.depth.size(); ++i) {
    ASSERT_NEAR(back->depth[i], frame.depth[i], 1e-6) << "pixel " << i;
    valid += frame.depth[i] > 0;
  }
  EXPECT_GT(valid, 1000);
  EXPECT_EQ(back->rgb, frame.rgb);
  // Without the image the colour comes from the cloud's packed rgb.
  auto from_cloud = ReadRgbdFrame(cloud, nullptr, wrong);
  ASSERT_TRUE(from_cloud.has_value());
  EXPECT_EQ(from_cloud->rgb, frame.rgb);
}

TEST(CameraMessages, Bgr8ImagesAreSwappedAndUnorganisedCloudsRefused) {
  const core::RgbdFrame frame = RenderDemoFrame();
  const sensor_msgs::PointCloud2 cloud = MakeCloud(frame, kStamp);
  sensor_msgs::Image bgr = MakeImage(frame, kStamp);
  bgr.encoding = "bgr8";
  for (std::size_t i = 0; i < bgr.data.size(); i += 3) std::swap(bgr.data[i], bgr.data[i + 2]);
  auto back = ReadRgbdFrame(cloud, &bgr, frame.intrinsics);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->rgb, frame.rgb);

  sensor_msgs::PointCloud2 flat = cloud;
  flat.width = flat.width * flat.height;
  flat.height = 1;
  flat.row_step = flat.point_step * flat.width;
  auto refused = ReadRgbdFrame(flat, nullptr, frame.intrinsics);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().code, core::ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace youbot::hw::internal
