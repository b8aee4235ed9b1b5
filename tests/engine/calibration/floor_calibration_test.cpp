#include "youbot/engine/calibration/floor_calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "support/calibration_scans.hpp"

namespace youbot::engine {
namespace {

constexpr double kDeg = M_PI / 180;

std::vector<test::FloorBox> RandomBoxes(std::mt19937* rng) {
  std::uniform_real_distribution<double> x(1.0, 2.0), y(-0.6, 0.6), s(0.08, 0.35);
  std::vector<test::FloorBox> boxes;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d c(x(*rng), y(*rng), 0);
    const Eigen::Vector3d half(s(*rng) / 2, s(*rng) / 2, 0);
    boxes.push_back({c - half, c + half + Eigen::Vector3d(0, 0, s(*rng))});
  }
  return boxes;
}

TEST(SolveFloorCalibration, RecoversHeightPitchAndRollFromNoisyScansWithObjectsInView) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> height(0.40, 0.70), pitch(20 * kDeg, 50 * kDeg),
      roll(-5 * kDeg, 5 * kDeg);
  for (int trial = 0; trial < 10; ++trial) {
    const double h = height(rng), p = pitch(rng), r = roll(rng);
    const Eigen::Matrix3Xd scan = test::MakeFloorScan(h, p, r, RandomBoxes(&rng), &rng);
    const auto calib = SolveFloorCalibration({}, scan);
    ASSERT_TRUE(calib.has_value()) << calib.error().message;
    EXPECT_NEAR(calib->height, h, 0.002) << "trial " << trial;
    EXPECT_NEAR(calib->pitch, p, 0.2 * kDeg) << "trial " << trial;
    EXPECT_NEAR(calib->roll, r, 0.2 * kDeg) << "trial " << trial;
    EXPECT_LT(calib->inliers, scan.cols()) << "the objects' points are not floor";
  }
}

TEST(SolveFloorCalibration, PlainLeastSquaresIsPulledOffByObjectsWhereRansacIsNot) {
  std::mt19937 rng(42);
  const double h = 0.5, p = 35 * kDeg;
  // A big box in the middle of the view.
  const std::vector<test::FloorBox> boxes = {{{1.0, -0.4, 0}, {1.6, 0.4, 0.3}}};
  const Eigen::Matrix3Xd scan = test::MakeFloorScan(h, p, 0, boxes, &rng);
  FloorCalibrationParams no_ransac;
  no_ransac.inlier_distance = 10.0;  // everything is an inlier …
  no_ransac.refine_rounds = 0;       // … and no refit on the nearest points
  const auto ls = SolveFloorCalibration(no_ransac, scan);
  const auto robust = SolveFloorCalibration({}, scan);
  ASSERT_TRUE(ls.has_value() && robust.has_value());
  EXPECT_GT(std::abs(ls->height - h) + std::abs(ls->pitch - p), 0.01);
  EXPECT_NEAR(robust->height, h, 0.002);
  EXPECT_NEAR(robust->pitch, p, 0.2 * kDeg);
}

TEST(SolveFloorCalibration, IgnoresAWallFacingTheCamera) {
  std::mt19937 rng(42);
  const double h = 0.55, p = 25 * kDeg;
  const std::vector<test::FloorBox> wall = {{{1.6, -3, 0}, {1.7, 3, 2.0}}};
  const auto calib = SolveFloorCalibration({}, test::MakeFloorScan(h, p, 0, wall, &rng));
  ASSERT_TRUE(calib.has_value());
  EXPECT_NEAR(calib->height, h, 0.002);
  EXPECT_NEAR(calib->pitch, p, 0.2 * kDeg);
}

TEST(SolveFloorCalibration, ReturnsNotFoundWithoutAFloorAndInvalidArgumentWithoutPoints) {
  Eigen::Matrix3Xd wall(3, 2000);  // a plane facing the camera 1 m ahead
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < wall.cols(); ++i) wall.col(i) = Eigen::Vector3d(u(rng), u(rng), 1.0);
  const auto none = SolveFloorCalibration({}, wall);
  ASSERT_FALSE(none.has_value());
  EXPECT_EQ(none.error().code, core::ErrorCode::kNotFound);
  const auto empty = SolveFloorCalibration({}, Eigen::Matrix3Xd(3, 0));
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, core::ErrorCode::kInvalidArgument);
}

TEST(CalcCameraPose, DefaultMountLooksForwardAndDown) {
  FloorCalibration c;
  c.height = 0.5;
  c.pitch = 35 * kDeg;
  const Eigen::Isometry3d X_BC = CalcCameraPose(c, 0.2, 0, 0);
  const Eigen::Vector3d z_B = X_BC.linear().col(2);  // optical axis in B
  EXPECT_NEAR(z_B.x(), std::cos(35 * kDeg), 1e-12);
  EXPECT_NEAR(z_B.y(), 0, 1e-12);
  EXPECT_NEAR(z_B.z(), -std::sin(35 * kDeg), 1e-12);
  EXPECT_NEAR(X_BC.linear().col(0).y(), -1, 1e-12) << "image x is the robot's right";
  EXPECT_NEAR(X_BC.translation().z(), 0.5, 1e-12);
}

}  // namespace
}  // namespace youbot::engine
