#include "youbot/perception/place/place_planner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "support/place_clouds.hpp"

namespace youbot::perception {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3Xd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using test::Box;
using test::SampleBoxes;
using test::ToMatrix;

// A top-down grasp of an object centred at p: TCP at p, approach −z.
Isometry3d TopDownGrasp(const Vector3d& p) {
  Isometry3d X = Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI, Vector3d::UnitX()).toRotationMatrix();
  X.translation() = p;
  return X;
}

// Is the point (x, y) inside the box's footprint, `margin` in from its edges?
bool InsideFootprint(const Vector3d& p, const Box& box, double margin) {
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(box.yaw).toRotationMatrix();
  const Vector2d local = R.transpose() * (p.head<2>() - box.centre.head<2>());
  return std::abs(local.x()) <= box.size.x() / 2 - margin &&
         std::abs(local.y()) <= box.size.y() / 2 - margin;
}

// The corners of the object's footprint after the placing motion.
std::vector<Vector3d> PlacedCorners(const Box& object, const PlacingPose& pose) {
  std::vector<Vector3d> corners;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(object.yaw, Vector3d::UnitZ()).toRotationMatrix();
  for (double sx : {-0.5, 0.5}) {
    for (double sy : {-0.5, 0.5}) {
      const Vector3d c = object.centre + R * Vector3d(sx * object.size.x(), sy * object.size.y(),
                                                      -0.5 * object.size.z());
      corners.push_back(pose.X_WWp * c);
    }
  }
  return corners;
}

TEST(SolvePlacingPose, BoxOnALargerBoxLandsFullyInsideItsTop) {
  const Box object{{1.0, 0.0, 0.02}, {0.04, 0.04, 0.04}, 0.2};
  const Box support{{2.0, 1.0, 0.06}, {0.30, 0.20, 0.12}, 0.3};
  const Isometry3d X_WE_grasp = TopDownGrasp({1.0, 0.0, 0.025});
  const auto pose =
      SolvePlacingPose({}, SampleBoxes({object}, 0.005), X_WE_grasp, SampleBoxes({support}, 0.01));
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  EXPECT_FALSE(pose->concave) << "a box top is convex";
  for (const Vector3d& c : PlacedCorners(object, *pose)) {
    EXPECT_TRUE(InsideFootprint(c, support, 0.0)) << c.transpose();
    EXPECT_NEAR(c.z(), 0.12 + PlaceParams{}.release_height, 0.004) << "bottom on the top";
  }
  // The gripper moves rigidly with the object and is still pointing down.
  EXPECT_NEAR(pose->X_WE.translation().z() - pose->X_WO.translation().z(),
              X_WE_grasp.translation().z() - 0.02, 0.003);
  EXPECT_NEAR((pose->X_WE.linear() * Vector3d::UnitZ()).z(), -1.0, 1e-9);
  EXPECT_DOUBLE_EQ(pose->inside_fraction, 1.0);
}

// The tilted placing pose: the approach leans the way asked, the object's lowest point is at the
// release height, its centre stays over the same spot, and a tilt beyond what the object falls
// back from (a 3 cm cube: atan(1.5 / 1.5) = 0.79 rad across a face, less the 4 mm margin) is
// refused; so is a tilt a tall object would tip over the far edge from as it lands (a 3 × 3 × 6
// cm block standing, at 0.25 rad: falling back gains 5.3 mm, tipping over takes 3.5 mm).
TEST(CalcTiltedPlacing, LeansTheToolTheWayAskedWithTheObjectsBottomAtReleaseHeight) {
  const Box block{{1.0, 0.0, 0.015}, {0.03, 0.03, 0.03}, 0.4};
  const Box table{{2.0, 1.0, 0.09}, {0.40, 0.30, 0.18}, 0.3};
  const Matrix3Xd object = SampleBoxes({block}, 0.003);
  const Isometry3d X_WE_grasp = TopDownGrasp({1.0, 0.0, 0.03});
  {
    const Box tall{{1.0, 0.0, 0.03}, {0.03, 0.03, 0.06}, 0.4};
    const Matrix3Xd standing = SampleBoxes({tall}, 0.003);
    const Isometry3d X_grasp = TopDownGrasp({1.0, 0.0, 0.045});
    const auto pose = SolvePlacingPose({}, standing, X_grasp, SampleBoxes({table}, 0.01));
    ASSERT_TRUE(pose.has_value()) << pose.error().message;
    EXPECT_FALSE(CalcTiltedPlacing({}, *pose, standing, Vector2d(1, 1).normalized(), 0.25).has_value())
        << "the standing block would tip over the far edge";
  }
  const auto pose = SolvePlacingPose({}, object, X_WE_grasp, SampleBoxes({table}, 0.01));
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  const Vector2d toward = Vector2d(1, 1).normalized();
  const auto tilted = CalcTiltedPlacing({}, *pose, object, toward, 0.25);
  ASSERT_TRUE(tilted.has_value());
  const Vector3d a = tilted->X_WE.linear().col(2);
  EXPECT_NEAR(std::acos(-a.z()), 0.25, 1e-9) << "tilted by 0.25 rad from straight down";
  EXPECT_NEAR(a.head<2>().normalized().dot(toward), 1.0, 1e-9) << "leaning along `toward`";
  const Matrix3Xd placed = tilted->X_WE * X_WE_grasp.inverse() * object;
  EXPECT_NEAR(placed.row(2).minCoeff(), pose->surface_height + PlaceParams{}.release_height, 1e-9);
  const Vector3d middle = 0.5 * (placed.rowwise().minCoeff() + placed.rowwise().maxCoeff());
  EXPECT_LT((middle.head<2>() - pose->X_WO.translation().head<2>()).norm(), 0.004);
  EXPECT_GT(tilted->X_WE.translation().z(), pose->X_WE.translation().z()) << "the TCP rises";
  EXPECT_GE(tilted->clearance, PlaceParams{}.edge_margin);
  EXPECT_GT(tilted->tip_margin, 0.004);
  EXPECT_FALSE(CalcTiltedPlacing({}, *pose, object, toward, 0.7).has_value())
      << "the block would topple";
}

// An inclined grasp (approach 0.7 rad off vertical): the arm's plane holds the approach, so the
// stand lies on the side it comes from. Turned about the vertical through the object's centre,
// the approach comes from the robot's side (`toward` from the robot over the surface); heights
// and the object's place stay, and it stays inside the top. A vertical grasp is not turned.
TEST(CalcTurnedPlacing, TurnsAnInclinedApproachToComeFromTheRobotsSide) {
  const Box block{{1.0, 0.0, 0.015}, {0.03, 0.03, 0.03}, 0.0};
  const Box table{{2.0, 1.0, 0.09}, {0.40, 0.30, 0.18}, 0.3};
  const Matrix3Xd object = SampleBoxes({block}, 0.002);
  const Matrix3Xd support = SampleBoxes({table}, 0.01);
  Isometry3d X_WE_grasp = TopDownGrasp({1.0, 0.0, 0.02});
  X_WE_grasp.linear() = Eigen::AngleAxisd(0.7, Vector3d::UnitY()).toRotationMatrix() * X_WE_grasp.linear();
  const auto pose = SolvePlacingPose({}, object, X_WE_grasp, support);
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  for (const Vector2d toward : {Vector2d(1, 0), Vector2d(-1, 1).normalized(), Vector2d(0, -1)}) {
    const auto turned = CalcTurnedPlacing({}, *pose, object, toward);
    ASSERT_TRUE(turned.has_value()) << toward.transpose();
    const Vector3d a = turned->X_WE.linear().col(2);
    EXPECT_NEAR(a.head<2>().normalized().dot(toward), 1.0, 1e-9) << "the approach comes from the robot's side";
    EXPECT_NEAR(a.z(), pose->X_WE.linear().col(2).z(), 1e-9) << "as inclined as grasped";
    EXPECT_NEAR(turned->X_WE.translation().z(), pose->X_WE.translation().z(), 1e-12);
    const Matrix3Xd placed = turned->X_WE * X_WE_grasp.inverse() * object;
    EXPECT_NEAR(placed.row(2).minCoeff(), pose->surface_height + PlaceParams{}.release_height, 1e-9);
    const Vector3d middle = 0.5 * (placed.rowwise().minCoeff() + placed.rowwise().maxCoeff());
    EXPECT_LT((middle.head<2>() - pose->X_WO.translation().head<2>()).norm(), 0.004) << "turned in place";
    EXPECT_GE(turned->clearance, PlaceParams{}.edge_margin);
    for (Eigen::Index i = 0; i < placed.cols(); i += 50) {
      EXPECT_TRUE(InsideFootprint(placed.col(i), table, 0.0)) << placed.col(i).transpose();
    }
  }
  const auto vertical = SolvePlacingPose({}, object, TopDownGrasp({1.0, 0.0, 0.02}), support);
  ASSERT_TRUE(vertical.has_value());
  EXPECT_FALSE(CalcTurnedPlacing({}, *vertical, object, Vector2d(1, 0)).has_value());
}

// π/2 lays the object on a side: a cube held across two faces has a flat side there, so it is
// laid on it, inside the top; held across its diagonal it would land on an edge, and a can's
// side is round (it would roll): both refused.
TEST(CalcTiltedPlacing, LaysABoxOnItsSideButNotACan) {
  const Box table{{2.0, 1.0, 0.09}, {0.40, 0.30, 0.18}, 0.3};
  const Matrix3Xd support = SampleBoxes({table}, 0.01);
  const Vector2d toward(1, 0);
  {
    const Box cube{{1.0, 0.0, 0.015}, {0.03, 0.03, 0.03}, 0.0};
    const Matrix3Xd object = SampleBoxes({cube}, 0.002);
    const Isometry3d X_WE_grasp = TopDownGrasp({1.0, 0.0, 0.035});  // closing along y: a face normal
    const auto pose = SolvePlacingPose({}, object, X_WE_grasp, support);
    ASSERT_TRUE(pose.has_value()) << pose.error().message;
    const Box turned{{1.0, 0.0, 0.015}, {0.03, 0.03, 0.03}, M_PI / 4};
    const Matrix3Xd diagonal = SampleBoxes({turned}, 0.002);
    const auto pose_diagonal = SolvePlacingPose({}, diagonal, X_WE_grasp, support);
    ASSERT_TRUE(pose_diagonal.has_value());
    EXPECT_FALSE(CalcTiltedPlacing({}, *pose_diagonal, diagonal, toward, M_PI / 2).has_value())
        << "held across the diagonal: on an edge";
    const auto laid = CalcTiltedPlacing({}, *pose, object, toward, M_PI / 2);
    ASSERT_TRUE(laid.has_value());
    EXPECT_NEAR(laid->X_WE.linear().col(2).z(), 0.0, 1e-9) << "the tool horizontal";
    const Matrix3Xd placed = laid->X_WE * X_WE_grasp.inverse() * object;
    EXPECT_NEAR(placed.row(2).minCoeff(), pose->surface_height + PlaceParams{}.release_height, 1e-9);
    EXPECT_GE(laid->clearance, PlaceParams{}.edge_margin);
  }
  {
    // An upright can, r = 1.5 cm, 7 cm high: its side and top, 2 mm apart.
    std::vector<Vector3d> pts;
    for (double z = 0; z <= 0.07; z += 0.002) {
      for (double a = 0; a < 2 * M_PI; a += 0.002 / 0.015) {
        pts.emplace_back(1.0 + 0.015 * std::cos(a), 0.015 * std::sin(a), z);
      }
    }
    for (double r = 0; r < 0.015; r += 0.002) {
      for (double a = 0; a < 2 * M_PI; a += 0.1) pts.emplace_back(1.0 + r * std::cos(a), r * std::sin(a), 0.07);
    }
    const Matrix3Xd can = ToMatrix(pts);
    const Isometry3d X_WE_grasp = TopDownGrasp({1.0, 0.0, 0.05});
    const auto pose = SolvePlacingPose({}, can, X_WE_grasp, support);
    ASSERT_TRUE(pose.has_value()) << pose.error().message;
    EXPECT_FALSE(CalcTiltedPlacing({}, *pose, can, toward, 0.2).has_value())
        << "a 7 cm can let go at 0.2 rad tips over as it lands";
    EXPECT_FALSE(CalcTiltedPlacing({}, *pose, can, toward, M_PI / 2).has_value()) << "it would roll";
  }
}

TEST(SolvePlacingPose, ElongatedObjectIsAlignedWithAnElongatedSurface) {
  const Box bar{{0.5, -0.5, 0.02}, {0.20, 0.04, 0.04}, 0.0};
  const Box shelf{{1.5, 0.5, 0.10}, {0.50, 0.12, 0.20}, 1.0};
  const auto pose = SolvePlacingPose({}, SampleBoxes({bar}, 0.005), TopDownGrasp({0.5, -0.5, 0.03}),
                                     SampleBoxes({shelf}, 0.01));
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  const Vector3d bar_axis = pose->X_WWp.linear() * Vector3d::UnitX();
  const double angle = std::atan2(bar_axis.y(), bar_axis.x());
  const double misalignment = std::abs(std::remainder(angle - shelf.yaw, M_PI));
  EXPECT_LT(misalignment, 5 * M_PI / 180) << "bar at " << angle << " rad, shelf at " << shelf.yaw;
  for (const Vector3d& c : PlacedCorners(bar, *pose)) EXPECT_TRUE(InsideFootprint(c, shelf, 0.0));
}

TEST(SolvePlacingPose, OnAnLShapedSurfaceTheObjectLandsInsideTheLNotInItsNotch) {
  // L = a 0.6 × 0.2 arm along x and a 0.2 × 0.4 arm along y on its left end; the notch is
  // the 0.4 × 0.4 square between them, where the L's centroid lies.
  const Box arm_x{{0.3, 0.1, 0.05}, {0.6, 0.2, 0.10}, 0.0};
  const Box arm_y{{0.1, 0.4, 0.05}, {0.2, 0.4, 0.10}, 0.0};
  const Box notch{{0.4, 0.4, 0.05}, {0.4, 0.4, 0.10}, 0.0};
  const Box cube{{-1.0, 0.0, 0.03}, {0.06, 0.06, 0.06}, 0.4};
  const auto pose =
      SolvePlacingPose({}, SampleBoxes({cube}, 0.005), TopDownGrasp({-1.0, 0.0, 0.04}),
                       SampleBoxes({arm_x, arm_y}, 0.01));
  ASSERT_TRUE(pose.has_value()) << pose.error().message;
  EXPECT_TRUE(pose->concave) << "the L's convex hull would include the notch";
  for (const Vector3d& c : PlacedCorners(cube, *pose)) {
    EXPECT_TRUE(InsideFootprint(c, arm_x, 0.0) || InsideFootprint(c, arm_y, 0.0)) << c.transpose();
    EXPECT_FALSE(InsideFootprint(c, notch, 0.005)) << c.transpose();
  }
}

TEST(SolvePlacingPose, ObjectLargerThanTheSurfaceIsAClearError) {
  const Box big{{0, 0, 0.1}, {0.40, 0.40, 0.2}, 0.0};
  const Box stool{{1, 1, 0.1}, {0.20, 0.20, 0.2}, 0.0};
  const auto pose = SolvePlacingPose({}, SampleBoxes({big}, 0.01), TopDownGrasp({0, 0, 0.2}),
                                     SampleBoxes({stool}, 0.01));
  ASSERT_FALSE(pose.has_value());
  EXPECT_EQ(pose.error().code, core::ErrorCode::kNoPathFound);
  EXPECT_EQ(pose.error().condition, "object_larger_than_surface");
}

TEST(SolvePlacingPose, ObjectTooLongForANarrowSurfaceInEveryDirectionIsAnError) {
  // Smaller in area than the surface, but 0.3 m long on a 0.25 × 0.25 top with a margin.
  const Box rod{{0, 0, 0.01}, {0.30, 0.02, 0.02}, 0.0};
  const Box stool{{1, 1, 0.1}, {0.20, 0.20, 0.2}, 0.0};
  const auto pose = SolvePlacingPose({}, SampleBoxes({rod}, 0.005), TopDownGrasp({0, 0, 0.02}),
                                     SampleBoxes({stool}, 0.01));
  ASSERT_FALSE(pose.has_value());
  EXPECT_EQ(pose.error().code, core::ErrorCode::kNoPathFound);
}

TEST(SolveTopSurface, FindsTheHighestHorizontalPlaneNotTheLargest) {
  // A low wide platform (0.05 m) with a small high box on it (0.25 m): the top is the box.
  const Box platform{{0, 0, 0.025}, {0.8, 0.8, 0.05}, 0.0};
  const Box block{{0.1, 0.1, 0.15}, {0.2, 0.2, 0.2}, 0.0};
  const auto top = SolveTopSurface({}, SampleBoxes({platform, block}, 0.01));
  ASSERT_TRUE(top.has_value());
  EXPECT_NEAR(top->height, 0.25, 0.003);
}

TEST(SolveTopSurface, ReturnsNoPathFoundForASupportWithoutAHorizontalTop) {
  std::vector<Vector3d> wall;
  for (double y = 0; y < 0.5; y += 0.01) {
    for (double z = 0; z < 0.5; z += 0.01) wall.emplace_back(1.0, y, z);
  }
  const auto top = SolveTopSurface({}, ToMatrix(wall));
  ASSERT_FALSE(top.has_value());
  EXPECT_EQ(top.error().code, core::ErrorCode::kNoPathFound);
}

TEST(SolvePlacingPose, RejectsEmptyOrNonFiniteClouds) {
  const Matrix3Xd support = SampleBoxes({Box{{0, 0, 0.1}, {0.3, 0.3, 0.2}, 0}}, 0.01);
  const auto empty = SolvePlacingPose({}, Matrix3Xd(3, 0), TopDownGrasp({0, 0, 0}), support);
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, core::ErrorCode::kInvalidArgument);
  Matrix3Xd object = SampleBoxes({Box{{1, 0, 0.02}, {0.04, 0.04, 0.04}, 0}}, 0.01);
  object(0, 3) = std::nan("");
  const auto nan = SolvePlacingPose({}, object, TopDownGrasp({1, 0, 0.03}), support);
  ASSERT_FALSE(nan.has_value());
  EXPECT_EQ(nan.error().code, core::ErrorCode::kInvalidArgument);
}

TEST(IsInsidePolygon, RayCastingHandlesConcavePolygons) {
  const std::vector<Vector2d> l = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  EXPECT_TRUE(IsInsidePolygon({0.5, 0.5}, l));
  EXPECT_TRUE(IsInsidePolygon({0.5, 1.5}, l));
  EXPECT_TRUE(IsInsidePolygon({1.5, 0.5}, l));
  EXPECT_FALSE(IsInsidePolygon({1.5, 1.5}, l)) << "the notch";
  EXPECT_FALSE(IsInsidePolygon({-0.1, 0.5}, l));
}

}  // namespace
}  // namespace youbot::perception
