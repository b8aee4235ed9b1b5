#include "youbot/perception/cloud/acquisition.hpp"

#include <gtest/gtest.h>

#include "support/perception_scenes.hpp"

namespace youbot::perception {
namespace {

TEST(AcquireClouds, SplitsTheTargetFromObstaclesAndRemovesTheFloor) {
  const core::Scene scene = test::LoadTestScene("grasp_cluttered");
  hw::RaycastCamera camera(scene);
  const core::RgbdFrame frame = camera.Render(hw::CalcCameraPose(scene.robot));
  const auto clouds = AcquireClouds(frame, MakeDefaultColourFilters().at("green"));
  ASSERT_TRUE(clouds) << clouds.error().message;
  EXPECT_TRUE(clouds->floor_found);
  EXPECT_NEAR(clouds->floor_plane[3], 0.0, 0.005);
  const core::SceneObject& target = test::FindObject(scene, "target");
  const Eigen::Isometry3d X_OW = target.X_WO.inverse();
  ASSERT_GT(clouds->target.size(), 50);
  int on_target = 0;
  for (int i = 0; i < clouds->target.size(); ++i) {
    const Eigen::Vector3d p_O = X_OW * Eigen::Vector3d(clouds->target.points.col(i));
    on_target += p_O.cwiseAbs().maxCoeff() < 0.015 + 0.01 ? 1 : 0;
  }
  EXPECT_GT(on_target, 0.95 * clouds->target.size());  // flying pixels are the rest
  ASSERT_GT(clouds->obstacles.size(), 50);
  for (int i = 0; i < clouds->obstacles.size(); ++i) {
    ASSERT_GT(clouds->obstacles.points(2, i), 0.005) << "floor point left";
  }
  EXPECT_EQ(clouds->target.viewpoints.size(), 1u);
  EXPECT_TRUE(clouds->target.viewpoints[0].isApprox(frame.X_WC.translation()));
}

TEST(AcquireClouds, ReportsAnInvisibleColourAndBadFrames) {
  const core::Scene scene = test::LoadTestScene("grasp_small_cube");
  hw::RaycastCamera camera(scene);
  core::RgbdFrame frame = camera.Render(hw::CalcCameraPose(scene.robot));
  EXPECT_EQ(AcquireClouds(frame, MakeDefaultColourFilters().at("blue")).error().code,
            core::ErrorCode::kNotFound);
  frame.depth.pop_back();
  EXPECT_EQ(AcquireClouds(frame, MakeDefaultColourFilters().at("green")).error().code,
            core::ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace youbot::perception
