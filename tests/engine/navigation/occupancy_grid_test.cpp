#include "youbot/engine/navigation/occupancy_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace youbot::engine {
namespace {

using Eigen::Matrix2Xd;
using Eigen::Vector2d;

// Points every 2 cm along the segment a→b.
void AddSegment(const Vector2d& a, const Vector2d& b, std::vector<Vector2d>* out) {
  const int n = static_cast<int>((b - a).norm() / 0.02) + 1;
  for (int i = 0; i <= n; ++i) out->push_back(a + (b - a) * (static_cast<double>(i) / n));
}

Matrix2Xd ToMatrix(const std::vector<Vector2d>& v) {
  Matrix2Xd m(2, static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = v[i];
  return m;
}

double MinDistanceAlongPath(const std::vector<Vector2d>& path, const Matrix2Xd& points) {
  double best = 1e9;
  for (size_t s = 0; s + 1 < path.size(); ++s) {
    for (double t = 0; t <= 1.0; t += 0.01) {
      const Vector2d p = path[s] + t * (path[s + 1] - path[s]);
      for (int i = 0; i < points.cols(); ++i) best = std::min(best, (points.col(i) - p).norm());
    }
  }
  return best;
}

TEST(SolveGridPath, GoesAroundAWallKeepingTheRobotRadius) {
  std::vector<Vector2d> pts;
  AddSegment({2, -1.5}, {2, 1.5}, &pts);
  const Matrix2Xd points = ToMatrix(pts);
  OccupancyGridParams params;
  const OccupancyGrid grid = MakeOccupancyGrid(params, points, {0, 0}, {4, 0});
  const auto path = SolveGridPath(grid, {0, 0}, {4, 0});
  ASSERT_TRUE(path.has_value()) << path.error().message;
  EXPECT_EQ(path->front(), Vector2d(0, 0));
  EXPECT_EQ(path->back(), Vector2d(4, 0));
  EXPECT_GE(MinDistanceAlongPath(*path, points), params.hard_radius - grid.resolution);
  double length = 0;
  for (size_t s = 0; s + 1 < path->size(); ++s) length += ((*path)[s + 1] - (*path)[s]).norm();
  // Around the end of the wall: at least 2·√(2² + 1.9²) ≈ 5.5 m, and not a detour beyond that.
  EXPECT_GT(length, 5.3);
  EXPECT_LT(length, 6.5);
}

TEST(SolveGridPath, ReturnsNoPathFoundWhenTheGoalIsEnclosed) {
  std::vector<Vector2d> pts;
  AddSegment({3, -1}, {5, -1}, &pts);
  AddSegment({5, -1}, {5, 1}, &pts);
  AddSegment({5, 1}, {3, 1}, &pts);
  AddSegment({3, 1}, {3, -1}, &pts);
  const OccupancyGrid grid = MakeOccupancyGrid({}, ToMatrix(pts), {0, 0}, {4, 0});
  const auto path = SolveGridPath(grid, {0, 0}, {4, 0});
  ASSERT_FALSE(path.has_value());
  EXPECT_EQ(path.error().code, core::ErrorCode::kNoPathFound);
}

TEST(SolveGridPath, ReturnsNoPathFoundWhenTheGoalIsOnAnObstacle) {
  std::vector<Vector2d> pts;
  AddSegment({4, -0.5}, {4, 0.5}, &pts);
  const OccupancyGrid grid = MakeOccupancyGrid({}, ToMatrix(pts), {0, 0}, {4.1, 0});
  const auto path = SolveGridPath(grid, {0, 0}, {4.1, 0});
  ASSERT_FALSE(path.has_value());
  EXPECT_EQ(path.error().code, core::ErrorCode::kNoPathFound);
}

TEST(SolveGridPath, IsStraightInFreeSpace) {
  const OccupancyGrid grid = MakeOccupancyGrid({}, Matrix2Xd(2, 0), {0, 0}, {3, 1});
  const auto path = SolveGridPath(grid, {0, 0}, {3, 1});
  ASSERT_TRUE(path.has_value());
  EXPECT_EQ(path->size(), 2u);
}

TEST(SolveGridPath, LeavesAStartThatIsTooCloseToAnObstacle) {
  std::vector<Vector2d> pts;
  AddSegment({0.3, -1}, {0.3, 1}, &pts);  // 0.3 m from the start: inside the robot radius
  const OccupancyGrid grid = MakeOccupancyGrid({}, ToMatrix(pts), {0, 0}, {-3, 0});
  EXPECT_TRUE(SolveGridPath(grid, {0, 0}, {-3, 0}).has_value());
}

}  // namespace
}  // namespace youbot::engine
