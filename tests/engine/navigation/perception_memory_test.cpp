#include "youbot/engine/navigation/perception_memory.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace youbot::engine {
namespace {

using Eigen::Matrix2Xd;
using Eigen::Vector2d;

Matrix2Xd OnePoint(double x, double y) {
  Matrix2Xd p(2, 1);
  p << x, y;
  return p;
}

TEST(PerceptionMemory, ForgetsPointsAfterTheirTimeToLive) {
  PerceptionMemoryParams params;
  params.reactive_ttl = 2.0;
  params.map_ttl = 10.0;
  PerceptionMemory memory;
  RememberPoints(params, 0.0, OnePoint(1, 0), std::nullopt, &memory);
  RememberPoints(params, 5.0, OnePoint(2, 0), std::nullopt, &memory);
  EXPECT_EQ(CalcRecentPoints(memory, 5.5, params.reactive_ttl).cols(), 1)
      << "old point no longer acts";
  EXPECT_EQ(CalcRecentPoints(memory, 5.5, params.map_ttl).cols(), 2) << "but is still mapped";
  ForgetExpired(params, 10.5, &memory);
  ASSERT_EQ(memory.points.size(), 1u);
  EXPECT_DOUBLE_EQ(memory.points[0].p_W.x(), 2.0);
  ForgetExpired(params, 15.5, &memory);
  EXPECT_TRUE(memory.points.empty());
  EXPECT_TRUE(memory.cell_index.empty());
}

TEST(PerceptionMemory, KeepsOnePointPerCellRefreshingItsTime) {
  PerceptionMemoryParams params;
  PerceptionMemory memory;
  for (int k = 0; k < 100; ++k) {
    RememberPoints(params, 0.1 * k, OnePoint(1.001 + 1e-4 * k, 0.501), std::nullopt, &memory);
  }
  ASSERT_EQ(memory.points.size(), 1u);
  EXPECT_DOUBLE_EQ(memory.points[0].time, 9.9);
}

TEST(PerceptionMemory, IgnoresPerceptionsOfTheTargetObject) {
  PerceptionMemoryParams params;
  PerceptionMemory memory;
  Matrix2Xd p(2, 2);
  p << 1.0, 3.0, 0.0, 0.0;
  RememberPoints(params, 0.0, p, ExclusionDisc{Vector2d(1.02, 0), 0.1}, &memory);
  ASSERT_EQ(memory.points.size(), 1u);
  EXPECT_DOUBLE_EQ(memory.points[0].p_W.x(), 3.0);
}

TEST(PerceptionMemory, RayThroughAVacatedPlaceErasesTheOldPoint) {
  PerceptionMemoryParams params;
  PerceptionMemory memory;
  // An obstacle seen at x = 1, then the same ray sees past it to x = 2 (it moved away).
  RayPerception ray;
  ray.p_WS = Vector2d::Zero();
  ray.u_W = Vector2d::UnitX();
  ray.range = 1.0;
  ray.hit = true;
  RememberRays(params, 0.0, {ray}, std::nullopt, &memory);
  ray.range = 2.0;
  RememberRays(params, 0.05, {ray}, std::nullopt, &memory);
  ASSERT_EQ(memory.points.size(), 1u);
  EXPECT_NEAR(memory.points[0].p_W.x(), 2.0, 1e-12);
  // A ray that sees nothing within range clears its whole length.
  ray.range = 3.0;
  ray.hit = false;
  RememberRays(params, 0.1, {ray}, std::nullopt, &memory);
  EXPECT_TRUE(memory.points.empty());
}

TEST(PerceptionMemory, RayDoesNotEraseTheObstacleItHits) {
  PerceptionMemoryParams params;
  PerceptionMemory memory;
  RayPerception ray;
  ray.u_W = Vector2d::UnitX();
  ray.range = 1.0;
  ray.hit = true;
  for (int k = 0; k < 10; ++k) RememberRays(params, 0.05 * k, {ray}, std::nullopt, &memory);
  EXPECT_EQ(memory.points.size(), 1u);
}

TEST(ToRayPerceptions, ExpressesTheBaseSensorsInWorld) {
  core::ProximityReading front;
  front.p_BS = Eigen::Vector3d(0.3, 0, 0.05);
  front.u_B = Eigen::Vector3d::UnitX();
  front.range = 0.8;
  front.hit = true;
  const std::vector<RayPerception> rays = ToRayPerceptions({front}, {1, 2, M_PI / 2});
  ASSERT_EQ(rays.size(), 1u);
  EXPECT_TRUE(rays[0].p_WS.isApprox(Vector2d(1, 2.3)));
  EXPECT_TRUE(rays[0].u_W.isApprox(Vector2d(0, 1)));
  const Vector2d hit = rays[0].p_WS + rays[0].range * rays[0].u_W;
  EXPECT_TRUE(hit.isApprox(Vector2d(1, 3.1)));
}

TEST(CalcObstaclePoints2d, KeepsPointsTheBaseWouldHitOnly) {
  Eigen::Matrix3Xd p(3, 3);
  p << 1, 2, 3,         //
      0, 0, 0,          //
      0.005, 0.3, 1.2;  // floor, box, overhang above the base
  const Matrix2Xd q = CalcObstaclePoints2d(p);
  ASSERT_EQ(q.cols(), 1);
  EXPECT_DOUBLE_EQ(q(0, 0), 2.0);
}

}  // namespace
}  // namespace youbot::engine
