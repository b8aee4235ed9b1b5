#include "youbot/perception/cloud/preprocessing.hpp"

#include <random>

#include <gtest/gtest.h>

#include "youbot/perception/cloud/point_index.hpp"

namespace youbot::perception {
namespace {

// A noisy 10 cm square patch in the plane z = 0 seen from above, plus isolated outliers.
PointCloud MakePatch(int outliers, std::mt19937& rng) {
  std::normal_distribution<double> noise(0, 0.0005);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 50; ++i) {
    for (int j = 0; j < 50; ++j) pts.emplace_back(0.002 * i, 0.002 * j, noise(rng));
  }
  std::uniform_real_distribution<double> far(0.2, 0.4);
  for (int k = 0; k < outliers; ++k) pts.emplace_back(far(rng), far(rng), far(rng));
  PointCloud c;
  c.points.resize(3, static_cast<int>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) c.points.col(static_cast<int>(i)) = pts[i];
  c.view.assign(pts.size(), 0);
  c.viewpoints = {Eigen::Vector3d(0.05, 0.05, 1.0)};
  return c;
}

TEST(CalcDensityFilter, RemovesIsolatedPointsAndKeepsTheSurface) {
  std::mt19937 rng(42);
  const PointCloud c = MakePatch(10, rng);
  const std::vector<int> kept = CalcDensityFilter(c.points, 10, 3.0);
  int outliers_kept = 0;
  for (int i : kept) outliers_kept += i >= 2500 ? 1 : 0;
  EXPECT_EQ(outliers_kept, 0);  // erratum 8: a large mean neighbour distance is removed
  EXPECT_GT(static_cast<int>(kept.size()), 2400);
}

TEST(CalcUniformityFilter, KeepsNoTwoPointsCloserThanTheSpacing) {
  std::mt19937 rng(42);
  const PointCloud c = MakePatch(0, rng);
  const std::vector<int> kept = CalcUniformityFilter(c.points, 0.005);
  ASSERT_GT(kept.size(), 100u);  // erratum 9: not everything goes
  for (std::size_t a = 0; a < kept.size(); ++a) {
    for (std::size_t b = a + 1; b < kept.size(); ++b) {
      ASSERT_GE((c.points.col(kept[a]) - c.points.col(kept[b])).norm(), 0.005);
    }
  }
  // Every removed point has a kept point within the spacing (the subset covers the surface).
  const PointIndex index(c.points(Eigen::all, kept));
  for (int i = 0; i < c.size(); ++i) {
    ASSERT_FALSE(index.FindWithin(c.points.col(i), 0.005 + 1e-12).empty());
  }
}

TEST(CalcNormals, PointTowardsTheViewpointOnVerticalFacesToo) {
  // Erratum 10: a vertical face (x = 0 plane) seen from −x must get n = (−1, 0, 0).
  Eigen::Matrix3Xd pts(3, 400);
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j) pts.col(20 * i + j) = Eigen::Vector3d(0, 0.003 * i, 0.003 * j);
  }
  const std::vector<int> view(400, 0);
  const Eigen::Matrix3Xd n = CalcNormals(pts, pts, view, {Eigen::Vector3d(-1, 0.03, 0.03)}, 10);
  for (int i = 0; i < 400; ++i) ASSERT_NEAR(n(0, i), -1.0, 1e-6);
}

TEST(PreprocessCloud, GivesUnitNormalsFacingTheSensor) {
  std::mt19937 rng(42);
  const PointCloud c = MakePatch(5, rng);
  const auto out = PreprocessCloud(c);
  ASSERT_TRUE(out);
  ASSERT_GT(out->size(), 100);
  for (int i = 0; i < out->size(); ++i) {
    ASSERT_NEAR(out->normals.col(i).norm(), 1, 1e-9);
    ASSERT_GT(out->normals(2, i), 0.95);
    ASSERT_LT(out->points(2, i), 0.01);  // outliers gone
  }
  PointCloud bad = c;
  bad.view.clear();
  EXPECT_EQ(PreprocessCloud(bad).error().code, core::ErrorCode::kInvalidArgument);
}

// A 3 cm cube (centre (1, 0.5), yawed 0.4 rad) seen only on its top and the two side faces
// that face a camera at −x, −y: the half turn about the top's centre puts the two faces never
// seen where they are, and the normals estimated on the whole cloud point out of the cube.
TEST(CompleteByHalfTurn, GivesABoxSeenOnTwoFacesTheOppositeTwo) {
  const double h = 0.015, yaw = 0.4;
  const Eigen::Vector2d centre(1.0, 0.5);
  const Eigen::Rotation2Dd R(yaw);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.0005);
  std::vector<Eigen::Vector3d> pts;
  for (double a = -h; a <= h + 1e-9; a += 0.002) {
    for (double b = -h; b <= h + 1e-9; b += 0.002) {
      const Eigen::Vector2d top = centre + R * Eigen::Vector2d(a, b);
      pts.emplace_back(top.x(), top.y(), 2 * h + noise(rng));             // top
      const Eigen::Vector2d fx = centre + R * Eigen::Vector2d(-h + noise(rng), a);
      pts.emplace_back(fx.x(), fx.y(), h + b);                            // the −x face
      const Eigen::Vector2d fy = centre + R * Eigen::Vector2d(a, -h + noise(rng));
      pts.emplace_back(fy.x(), fy.y(), h + b);                            // the −y face
    }
  }
  PointCloud seen;
  seen.points.resize(3, static_cast<int>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) seen.points.col(static_cast<int>(i)) = pts[i];
  seen.view.assign(pts.size(), 0);
  const Eigen::Vector2d camera = centre + R * Eigen::Vector2d(-0.5, -0.5);
  seen.viewpoints = {Eigen::Vector3d(camera.x(), camera.y(), 0.5)};

  const PointCloud whole = CompleteByHalfTurn(seen);
  ASSERT_EQ(whole.size(), 2 * seen.size());
  ASSERT_EQ(whole.viewpoints.size(), 2u);
  // Points on the +x and +y faces now, each within 2 mm of its plane.
  int on_px = 0, on_py = 0;
  for (Eigen::Index i = seen.size(); i < whole.size(); ++i) {
    const Eigen::Vector3d& p = whole.points.col(i);
    const Eigen::Vector2d q = R.inverse() * (p.head<2>() - centre);
    if (p.z() < 2 * h - 0.003 && std::abs(q.x() - h) < 0.002) ++on_px;
    if (p.z() < 2 * h - 0.003 && std::abs(q.y() - h) < 0.002) ++on_py;
  }
  EXPECT_GT(on_px, 200);
  EXPECT_GT(on_py, 200);
  // Their normals (estimated on the completed cloud) point out of the cube.
  auto oriented = PreprocessCloud(whole);
  ASSERT_TRUE(oriented) << oriented.error().message;
  int outward = 0, sides = 0;
  for (Eigen::Index i = 0; i < oriented->size(); ++i) {
    const Eigen::Vector3d& p = oriented->points.col(i);
    const Eigen::Vector2d q = R.inverse() * (p.head<2>() - centre);
    if (p.z() > 2 * h - 0.004 || std::abs(q.x() - h) > 0.002 || std::abs(q.y()) > h - 0.004) continue;
    ++sides;
    const Eigen::Vector2d n = R.inverse() * oriented->normals.col(i).head<2>();
    outward += n.x() > 0.9 ? 1 : 0;
  }
  EXPECT_GT(sides, 10);
  EXPECT_GE(outward, sides * 9 / 10);
}

TEST(CompleteByHalfTurn, LeavesACloudWithoutViewpointsOrTooSmallAsItIs) {
  std::mt19937 rng(42);
  PointCloud c = MakePatch(0, rng);
  c.viewpoints.clear();
  EXPECT_EQ(CompleteByHalfTurn(c).size(), c.size());
  PointCloud few;
  few.points = Eigen::Matrix3Xd::Random(3, 10);
  few.view.assign(10, 0);
  few.viewpoints = {Eigen::Vector3d(0, 0, 1)};
  EXPECT_EQ(CompleteByHalfTurn(few).size(), 10);
}

}  // namespace
}  // namespace youbot::perception
