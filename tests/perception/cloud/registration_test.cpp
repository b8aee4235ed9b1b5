#include "youbot/perception/cloud/registration.hpp"

#include <gtest/gtest.h>

#include "support/perception_scenes.hpp"

namespace youbot::perception {
namespace {

constexpr double kDeg = M_PI / 180.0;

double AngleOf(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

// Two renders of the same object, the second after the object moved by a known transform:
// ICP recovers the motion within 2 mm / 0.5°.
TEST(RegisterClouds, RecoversAKnownObjectMotionWithinTwoMillimetresAndHalfADegree) {
  core::Scene scene = test::LoadTestScene("grasp_concave");
  const Eigen::Vector3d p_WO = test::FindObject(scene, "target").X_WO.translation();
  const std::vector<core::Pose2d> poses = test::ViewPoses(scene, p_WO, 4);
  const auto before = test::AcquireViews(scene, poses, 1);
  ASSERT_TRUE(before);
  // Move the object: 3 cm and 8° about z around its own position.
  Eigen::Isometry3d T_move = Eigen::Translation3d(0.02, -0.02, 0) * Eigen::Translation3d(p_WO) *
                             Eigen::AngleAxisd(8 * kDeg, Eigen::Vector3d::UnitZ()) *
                             Eigen::Translation3d(-p_WO);
  for (auto& o : scene.objects) {
    if (o.id == "target") o.X_WO = T_move * o.X_WO;
  }
  const auto after = test::AcquireViews(scene, poses, 2);
  ASSERT_TRUE(after);
  RegistrationParams params;
  params.planar = true;  // the object slid on the floor
  const auto reg = RegisterClouds(before->target.points, after->target.points,
                                  Eigen::Isometry3d::Identity(), params);
  ASSERT_TRUE(reg) << reg.error().message;
  // reference ≈ T · source, source = moved: T ≈ T_move⁻¹.
  // Error measured at the object (a rotation error about the world origin 0.9 m away would
  // otherwise read as translation).
  const Eigen::Isometry3d error = reg->T * T_move;
  EXPECT_LT((error * p_WO - p_WO).norm(), 0.002);
  EXPECT_LT(AngleOf(error.linear()), 0.5 * kDeg);
  // And the chosen grasp follows the object (6.3).
  const Eigen::Isometry3d X_WG(Eigen::Translation3d(p_WO + Eigen::Vector3d(0, 0, 0.05)));
  const Eigen::Isometry3d X_WG_new = UpdateGraspPose({reg->T}, X_WG);
  EXPECT_LT((X_WG_new.translation() - (T_move * X_WG).translation()).norm(), 0.002);
}

TEST(RegisterClouds, GeneralizedIcpAlsoRecoversAnOdometryError) {
  const core::Scene scene = test::LoadTestScene("grasp_bar");
  const Eigen::Vector3d p_WO = test::FindObject(scene, "target").X_WO.translation();
  const auto views = test::AcquireViews(scene, test::ViewPoses(scene, p_WO, 2), 3);
  ASSERT_TRUE(views);
  // The same cloud as if odometry were off by 1.5 cm and 2°.
  const Eigen::Isometry3d T_odo = Eigen::Translation3d(0.015, 0.005, 0) *
                                  Eigen::AngleAxisd(2 * kDeg, Eigen::Vector3d::UnitZ());
  const Eigen::Matrix3Xd shifted = T_odo * views->target.points;
  RegistrationParams params;
  params.generalized = true;
  const auto reg = RegisterClouds(views->target.points, shifted, Eigen::Isometry3d::Identity(), params);
  ASSERT_TRUE(reg) << reg.error().message;
  const Eigen::Isometry3d error = reg->T * T_odo;
  EXPECT_LT((error * p_WO - p_WO).norm(), 0.002);
  EXPECT_LT(AngleOf(error.linear()), 0.5 * kDeg);
}

TEST(RegisterClouds, RejectsTooFewPoints) {
  EXPECT_EQ(RegisterClouds(Eigen::Matrix3Xd::Random(3, 5), Eigen::Matrix3Xd::Random(3, 50),
                           Eigen::Isometry3d::Identity())
                .error()
                .code,
            core::ErrorCode::kInvalidArgument);
}

TEST(MergeViews, AppendsRegisteredViewsWithTheirViewpoints) {
  const core::Scene scene = test::LoadTestScene("grasp_bar");
  const Eigen::Vector3d p_WO = test::FindObject(scene, "target").X_WO.translation();
  const auto poses = test::ViewPoses(scene, p_WO, 3, 1.0);
  std::vector<PointCloud> views;
  for (const auto& pose : poses) {
    auto v = test::AcquireViews(scene, {pose}, 5);
    ASSERT_TRUE(v);
    views.push_back(v->target);
  }
  const auto merged = MergeViews(views);
  ASSERT_TRUE(merged);
  EXPECT_EQ(merged->cloud.viewpoints.size(), 3u);
  EXPECT_EQ(merged->corrections.size(), 3u);
  EXPECT_EQ(merged->cloud.size(), views[0].size() + views[1].size() + views[2].size());
  // The views are in W already (exact poses): every correction is small where the object is.
  for (const auto& T : merged->corrections) EXPECT_LT((T * p_WO - p_WO).norm(), 0.004);
}

}  // namespace
}  // namespace youbot::perception
