#include "youbot/perception/cloud/registration.hpp"

#include <gtest/gtest.h>

#include "support/perception_scenes.hpp"
#include "youbot/hw/scene_json.hpp"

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

// The demo's 3 cm cube seen from four poses around it (step 3 of the task chart), each view
// re-expressed through an odometry pose that is off by 6–10 mm and 1–2° (view 0 exact). A cube
// seen from two sides is the hard case: point-to-point ICP lays one view's two faces onto the
// other's by a 90° turn. With the maximum-consensus search over like-oriented points every view
// comes back onto the cube, and the merged cloud fits it as tightly as a single view does.
// Four views of the demo cube round it, each with the odometry error errors[k] (dx, dy [m],
// dyaw [rad]), or, with `scale`, the errors of odometry that integrates the base's motion from
// view to view with these scale errors of (vx, vy, wz); the oriented merge must put every view
// back onto the cube.
void ExpectOrientedMergeUndoes(std::vector<Eigen::Vector3d> errors,
                               const Eigen::Vector3d& scale = Eigen::Vector3d::Ones(),
                               double search = 0.024) {
  const core::Scene scene = hw::MakeDemoScene();
  const core::SceneObject& cube = test::FindObject(scene, "cube");
  const Eigen::Vector3d p_WO = cube.X_WO.translation();
  const auto poses = test::ViewPoses(scene, p_WO, 4);
  if (errors.empty()) {
    // Drive each leg in small steps at a constant body twist; odometry scales it.
    core::Pose2d odo = poses[0];
    errors.push_back(Eigen::Vector3d::Zero());
    for (std::size_t k = 1; k < poses.size(); ++k) {
      const int n = 200;
      core::Pose2d truth = poses[k - 1];
      for (int i = 0; i < n; ++i) {
        const double f = 1.0 / (n - i);  // the rest of the leg, evenly
        const double dyaw = core::WrapAngle(poses[k].yaw - truth.yaw) * f;
        const double c = std::cos(truth.yaw), s = std::sin(truth.yaw);
        const double dx = (poses[k].x - truth.x) * f, dy = (poses[k].y - truth.y) * f;
        const double bx = c * dx + s * dy, by = -s * dx + c * dy;  // in the base frame
        truth = {truth.x + dx, truth.y + dy, truth.yaw + dyaw};
        const double oc = std::cos(odo.yaw), os = std::sin(odo.yaw);
        odo = {odo.x + oc * scale.x() * bx - os * scale.y() * by,
               odo.y + os * scale.x() * bx + oc * scale.y() * by, odo.yaw + scale.z() * dyaw};
      }
      errors.emplace_back(odo.x - poses[k].x, odo.y - poses[k].y,
                          core::WrapAngle(odo.yaw - poses[k].yaw));
    }
  }
  hw::RaycastCameraConfig config;
  config.seed = 11;
  hw::RaycastCamera camera(scene, config);
  const ColourFilter green = MakeDefaultColourFilters().at("green");
  std::vector<PointCloud> views;
  std::vector<Eigen::Isometry3d> E;  // believed = E · true, in W
  for (std::size_t k = 0; k < poses.size(); ++k) {
    core::RgbdFrame frame = camera.Render(hw::CalcCameraPose(poses[k]));
    const core::Pose2d believed{poses[k].x + errors[k].x(), poses[k].y + errors[k].y(),
                                poses[k].yaw + errors[k].z()};
    const Eigen::Isometry3d X_WC_true = frame.X_WC;
    frame.X_WC = hw::CalcCameraPose(believed);
    E.push_back(frame.X_WC * X_WC_true.inverse());
    auto clouds = AcquireClouds(frame, green);
    ASSERT_TRUE(clouds) << clouds.error().message;
    ASSERT_GT(clouds->target.size(), 100);
    views.push_back(clouds->target);
  }
  // Mean distance of points to the true cube's surface.
  auto cube_fit = [&](const Eigen::Matrix3Xd& p) {
    double sum = 0;
    for (Eigen::Index i = 0; i < p.cols(); ++i) {
      const Eigen::Vector3d q = cube.X_WO.inverse() * Eigen::Vector3d(p.col(i));
      const Eigen::Vector3d d = q.cwiseAbs() - 0.5 * cube.parts.at(0).size;
      sum += std::abs(d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0));
    }
    return sum / static_cast<double>(p.cols());
  };
  RegistrationParams params;
  params.planar = true;
  params.normal_weight = 0.05;
  params.search_translation = search;
  params.fine_correspondence = 0.004;
  const auto merged = MergeViews(views, params);
  ASSERT_TRUE(merged);
  ASSERT_EQ(merged->corrections.size(), 4u);
  for (std::size_t k = 1; k < 4; ++k) {
    // Each corrected view lies on the cube as tightly as the exact view 0 does (sensor noise:
    // about 1.2 mm), where uncorrected it was off by up to 11 mm.
    EXPECT_GT(cube_fit(views[k].points), 0.003) << "view " << k;
    EXPECT_LT(cube_fit(merged->corrections[k] * views[k].points), 0.002) << "view " << k;
    const Eigen::Isometry3d residual = merged->corrections[k] * E[k];
    EXPECT_LT((residual * p_WO - p_WO).norm(), 0.004) << "view " << k;
    EXPECT_LT(AngleOf(residual.linear()), 5 * kDeg) << "view " << k;
  }
  EXPECT_LT(cube_fit(merged->cloud.points), 0.002);
}

TEST(MergeViews, OrientedMergeUndoesOdometryErrorsOnASmallCube) {
  ExpectOrientedMergeUndoes(
      {{0, 0, 0}, {0.008, -0.004, 1.5 * kDeg}, {-0.006, 0.007, -1 * kDeg}, {0.003, 0.009, 2 * kDeg}});
}

// Odometry drift accumulates while circling: with 2 % scale errors (the simulation draws them
// with σ = 1 %) the views put the cube up to 4.7 cm off, and they differ from each other by as
// much; a 5 cm window is searched coarse to fine.
TEST(MergeViews, OrientedMergeUndoesTheDriftOfACircleWithAWideWindow) {
  ExpectOrientedMergeUndoes({}, Eigen::Vector3d(1.02, 0.98, 1.02), 0.05);
}

}  // namespace
}  // namespace youbot::perception
