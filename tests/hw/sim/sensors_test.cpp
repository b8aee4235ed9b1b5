// What the simulated sensors see: camera, proximity rays; and runs are reproducible.
#include <gtest/gtest.h>

#include <cmath>

#include "support/sim_helpers.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot::hw {
namespace {

TEST(SimBackendCamera, SeesTheGreenCubeWhereItReallyIs) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  test::SpinFor(&sim, 0.2);
  const core::RgbdFrame f = *sim.ReadCamera();
  ASSERT_EQ(f.intrinsics.width, 320);
  ASSERT_EQ(f.intrinsics.height, 240);
  ASSERT_EQ(f.rgb.size(), 320u * 240u * 3u);
  // Segment greenish pixels and back-project them with the depth image.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int v = 0; v < f.intrinsics.height; ++v) {
    for (int u = 0; u < f.intrinsics.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * f.intrinsics.width + u);
      const int r = f.rgb[3 * i], g = f.rgb[3 * i + 1], b = f.rgb[3 * i + 2];
      const float z = f.depth[i];
      if (!(g > r + 40 && g > b + 30) || z <= 0) continue;
      const Eigen::Vector3d p_C((u - f.intrinsics.cx) / f.intrinsics.fx * z,
                                (v - f.intrinsics.cy) / f.intrinsics.fy * z, z);
      sum += f.X_WC * p_C;
      ++n;
    }
  }
  ASSERT_GT(n, 20) << "the cube should cover some pixels";
  const Eigen::Vector3d centroid = sum / n;
  const Eigen::Vector3d p_WO = test::ObjectPose(sim, "cube").translation();
  // The visible faces (top, front) are within half a cube of its centre.
  EXPECT_LT((centroid - p_WO).head<2>().norm(), 0.02) << "centroid " << centroid.transpose();
  EXPECT_NEAR(centroid.z(), p_WO.z(), 0.02);
}

// The arm as the simulation starts it (and as a task's step 0 holds it) is out of the camera's
// image: on an empty floor every quadrant of the depth image reads the floor. Folded at the rest
// pose (q1 = 0.02) the gripper hid 17 % of the top-left quadrant (an object there went unseen).
TEST(SimBackendCamera, TheStartingArmPoseLeavesTheWholeImageToTheFloor) {
  SimBackend sim(test::FastSimConfig(test::SceneFromJson(R"({"objects": []})")));
  test::SpinFor(&sim, 0.2);
  const core::RgbdFrame f = *sim.ReadCamera();
  const int w = f.intrinsics.width, h = f.intrinsics.height;
  for (int quadrant = 0; quadrant < 4; ++quadrant) {
    int invalid = 0;
    for (int v = (quadrant / 2) * h / 2; v < (quadrant / 2 + 1) * h / 2; ++v) {
      for (int u = (quadrant % 2) * w / 2; u < (quadrant % 2 + 1) * w / 2; ++u) {
        const float z = f.depth[static_cast<std::size_t>(v * w + u)];
        invalid += !(z > 0.5f);  // nothing nearer than the floor's nearest (about 0.6 m)
      }
    }
    EXPECT_LT(invalid, 0.02 * (w / 2) * (h / 2))
        << "quadrant " << quadrant << " (0 top-left, 1 top-right, 2, 3 bottom)";
  }
}

TEST(SimBackendCamera, RendersAtMostAtItsRateAndFollowsTheBase) {
  SimConfig config = test::FastSimConfig(MakeDemoScene());
  config.camera_width = 640;
  config.camera_height = 480;
  SimBackend sim(config);
  const core::RgbdFrame a = *sim.ReadCamera();
  EXPECT_EQ(a.intrinsics.width, 640);
  test::SpinFor(&sim, 0.05);
  EXPECT_EQ(sim.ReadCamera()->time, a.time) << "10 Hz: no new frame after 50 ms";
  core::RobotCommand turn;
  turn.has_base = true;
  turn.base = {0, 0, 0.5};
  test::SpinFor(&sim, 1.0, 0.01, &turn);
  const core::RgbdFrame b = *sim.ReadCamera();
  EXPECT_GT(b.time, a.time);
  const double yaw = std::atan2(b.X_WC.linear()(1, 2), b.X_WC.linear()(0, 2));  // optical z
  EXPECT_NEAR(yaw, sim.ReadState()->ground_truth.yaw, 0.02) << "camera turns with the base";
}

TEST(SimBackendProximity, MeasuresTheRangeToABoxAhead) {
  const core::Scene scene = test::SceneFromJson(R"({"objects": [
      {"id": "box", "shape": "box", "size": [0.2, 0.4, 0.3], "position": [1.0, 0, 0.15], "fixed": true}]})");
  SimBackend sim(test::FastSimConfig(scene));
  const std::vector<core::ProximityReading> rays = *sim.ReadProximity();
  ASSERT_EQ(rays.size(), 6u);
  EXPECT_TRUE(rays[0].hit);
  EXPECT_NEAR(rays[0].range, 0.9 - rays[0].p_BS.x(), 0.005) << "front face at x = 0.9 m";
  EXPECT_NEAR(rays[0].u_B.x(), 1.0, 1e-12);
  EXPECT_FALSE(rays[3].hit) << "nothing behind";
  EXPECT_EQ(rays[3].range, rays[3].max_range);
}

TEST(SimBackendProximity, SeesAnObstacleBesideARotatedBase) {
  const core::Scene scene = test::SceneFromJson(R"({"robot": {"yaw": 1.5707963}, "objects": [
      {"id": "box", "shape": "box", "size": [0.4, 0.2, 0.3], "position": [0, 1.0, 0.15], "fixed": true}]})");
  SimBackend sim(test::FastSimConfig(scene));
  const std::vector<core::ProximityReading> rays = *sim.ReadProximity();
  EXPECT_TRUE(rays[0].hit) << "straight ahead of the base is +y in W";
  EXPECT_NEAR(rays[0].range, 0.9 - rays[0].p_BS.x(), 0.005);
}

/// Runs a short scripted session and returns the final state and one camera frame.
std::pair<core::RobotState, core::RgbdFrame> Script(std::uint64_t seed) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene(), seed));
  core::RobotCommand c;
  c.has_base = true;
  c.base = {0.3, 0.05, 0.2};
  c.arm_mode = core::ArmMode::kPosition;  // swing the arm out, not in front of the camera
  c.arm = (core::ArmVector() << 1.2, 0.8, -1.0, 1.0, 2.9).finished();
  test::SpinFor(&sim, 1.5, 0.01, &c);
  return {*sim.ReadState(), *sim.ReadCamera()};
}

TEST(SimBackendDeterminism, SameSeedGivesTheSameRun) {
  const auto [a, fa] = Script(42);
  const auto [b, fb] = Script(42);
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.ground_truth.x, b.ground_truth.x);
  EXPECT_EQ(a.odometry.x, b.odometry.x);
  EXPECT_EQ(a.odometry.yaw, b.odometry.yaw);
  EXPECT_EQ(fa.depth, fb.depth);
  EXPECT_EQ(fa.rgb, fb.rgb);
}

TEST(SimBackendDeterminism, AnotherSeedChangesNoiseNotPhysics) {
  const auto [a, fa] = Script(42);
  const auto [b, fb] = Script(7);
  EXPECT_EQ(a.ground_truth.x, b.ground_truth.x) << "physics has no randomness";
  EXPECT_NE(a.odometry.x, b.odometry.x) << "odometry drift is seeded";
  EXPECT_NE(fa.depth, fb.depth) << "depth noise is seeded";
}

}  // namespace
}  // namespace youbot::hw
