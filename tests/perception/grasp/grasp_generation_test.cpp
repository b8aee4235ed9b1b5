#include "youbot/perception/grasp/grasp_generation.hpp"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "support/perception_scenes.hpp"

namespace youbot::perception {
namespace {

TEST(CheckLocalPlane, FailsWhenAPointIsInFrontOfThePlaneWithinTheRadius) {
  Eigen::Matrix3Xd points(3, 3);
  points << 0, 0.01, 0.05,  //
      0, 0, 0,              //
      -0.001, 0.002, 0.01;
  const PointIndex index(points);
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  EXPECT_FALSE(CheckLocalPlane(index, Eigen::Vector3d::Zero(), n, 0.02, 0.0));   // 2 mm in front
  EXPECT_TRUE(CheckLocalPlane(index, Eigen::Vector3d::Zero(), n, 0.02, 0.003));  // tolerated
  EXPECT_TRUE(CheckLocalPlane(index, Eigen::Vector3d::Zero(), n, 0.005, 0.0));   // out of radius
}

TEST(CheckCuboid, SeesOnlyPointsInsideTheOrientedBox) {
  const Eigen::Isometry3d X_WK =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(0.1, 0, 0);
  Eigen::Matrix3Xd points(3, 2);
  points.col(0) = X_WK * Eigen::Vector3d(0.009, 0.009, 0);  // inside the rotated box's corner
  points.col(1) = Eigen::Vector3d(0.1, 0, 0);               // inside it only if not rotated
  const PointIndex index(points.col(0));
  Cuboid box;
  box.X_WK = X_WK;
  box.half = Eigen::Vector3d(0.01, 0.01, 0.01);
  EXPECT_FALSE(CheckCuboid(index, box));
  EXPECT_TRUE(box.Contains(points.col(0)));
  EXPECT_FALSE(box.Contains(points.col(1)));
  box.X_WK = Eigen::Isometry3d(Eigen::Translation3d(0.1, 0, 0.05));
  EXPECT_TRUE(CheckCuboid(index, box));
}

// The k-d tree must not lose a single grasp against linear scans.
TEST(GenerateGrasps, SpatialIndexFindsExactlyTheExhaustiveGrasps) {
  const core::Scene scene = test::LoadTestScene("grasp_small_cube");
  const test::PipelineRun run = test::RunGraspPipeline(scene, GraspAlgorithm::kApproximated);
  for (GraspAlgorithm algorithm : {GraspAlgorithm::kApproximated, GraspAlgorithm::kExact}) {
    GenerationParams params;
    params.algorithm = algorithm;
    params.use_spatial_index = true;
    const std::vector<GraspCandidate> fast = GenerateGrasps(run.target, params);
    params.use_spatial_index = false;
    const std::vector<GraspCandidate> slow = GenerateGrasps(run.target, params);
    ASSERT_EQ(fast.size(), slow.size());
    ASSERT_GT(fast.size(), 0u);
    for (std::size_t i = 0; i < fast.size(); ++i) {
      ASSERT_EQ(fast[i].point, slow[i].point);
      ASSERT_TRUE(fast[i].position.isApprox(slow[i].position));
      ASSERT_EQ(fast[i].opening, slow[i].opening);
    }
  }
}

TEST(GenerateGrasps, EveryCandidateIsCollisionFreeAgainstTheCloudAndFitsTheGripper) {
  const core::Scene scene = test::LoadTestScene("grasp_bar");
  const test::PipelineRun run = test::RunGraspPipeline(scene, GraspAlgorithm::kExact);
  const PointIndex index(run.target.points);
  const GripperParams g = test::GripperFor(scene);
  ASSERT_FALSE(run.candidates.empty());
  for (const GraspCandidate& c : run.candidates) {
    ASSERT_GE(c.opening, g.min_opening() - 1e-12);
    ASSERT_LE(c.opening, g.max_opening() + 1e-12);
    ASSERT_NEAR(c.approach.norm(), 1, 1e-9);
    ASSERT_NEAR(c.approach.dot(c.closing), 0, 1e-9);
    const GripperCuboids cub = MakeGripperCuboids(g, MakeGraspFrame(c.position, c.approach, c.closing), c.opening);
    ASSERT_TRUE(CheckCuboid(index, cub.finger_pos));
    ASSERT_TRUE(CheckCuboid(index, cub.finger_neg));
    ASSERT_TRUE(CheckCuboid(index, cub.palm));
    if (c.vertical) {
      ASSERT_EQ(c.approach, Eigen::Vector3d(0, 0, -1));
    }
  }
}

// Span of the true object between the pads of `c` (its surface points in the pads'
// cross-section with |y_G| < l1/2) along the sliding axis; 0 when nothing is between them.
double TrueSpanBetweenPads(const Eigen::Matrix3Xd& truth, const GraspCandidate& c,
                           const GripperParams& g) {
  const Eigen::Isometry3d X_GW = MakeGraspFrame(c.position, c.approach, c.closing).inverse();
  double lo = 1, hi = -1;
  for (int i = 0; i < truth.cols(); ++i) {
    const Eigen::Vector3d p_G = X_GW * Eigen::Vector3d(truth.col(i));
    if (std::abs(p_G.x()) > 0.5 * g.finger_width || std::abs(p_G.y()) > 0.5 * c.opening) continue;
    if (p_G.z() > g.tip_ahead || p_G.z() < g.finger_root()) continue;
    lo = std::min(lo, p_G.y());
    hi = std::max(hi, p_G.y());
  }
  return hi > lo ? hi - lo : 0;
}

// The U's walls are 1.5 cm thick and the gripper closes to 2 cm: a grasp across a wall closes on
// nothing. Every candidate must hold a part at least L_min wide between its pads (the cloud's
// noise aside); without the squeeze test the same cloud gives such candidates.
TEST(GenerateGrasps, NoCandidateClosesPastAPartThinnerThanTheClosedGripper) {
  const core::Scene scene = test::LoadTestScene("grasp_concave");
  const test::PipelineRun run = test::RunGraspPipeline(scene, GraspAlgorithm::kApproximated);
  const GripperParams g = test::GripperFor(scene);
  const Eigen::Matrix3Xd truth =
      test::SampleObjectSurface(test::FindObject(scene, "target"), 0.001);
  for (GraspAlgorithm algorithm : {GraspAlgorithm::kApproximated, GraspAlgorithm::kExact}) {
    GenerationParams params;
    params.algorithm = algorithm;
    params.gripper = g;
    const std::vector<GraspCandidate> grasps = GenerateGrasps(run.target, params);
    ASSERT_FALSE(grasps.empty());
    for (const GraspCandidate& c : grasps) {
      ASSERT_GE(TrueSpanBetweenPads(truth, c, g), g.min_opening() - 0.001)
          << "opening " << c.opening << " at " << c.position.transpose() << ", closing "
          << c.closing.transpose();
    }
    params.min_squeeze = -g.min_opening();  // no squeeze test
    int thin = 0;
    for (const GraspCandidate& c : GenerateGrasps(run.target, params)) {
      if (TrueSpanBetweenPads(truth, c, g) < g.min_opening() - 0.001) ++thin;
    }
    EXPECT_GT(thin, 0) << "the scene no longer has grasps across a wall to reject";
  }
}


// A 3.8 cm wide block in a gripper that opens to 4.3 cm: 2.5 mm a side. Points 3 mm outside
// one long face, one every 1.2 cm along it and past its ends (depth noise, mixed pixels at a silhouette), veto
// every grasp across the width when any point in a finger's way blocks it (both algorithms);
// tolerating two per finger (finger_min_points = 3, the exact algorithm) finds them again, and a face's worth of points (a wall every
// 2 mm there) still blocks. Counted: grasps from above across the width.
TEST(GenerateGrasps, AFewStrayPointsBlockAFingerOnlyWhenAskedToBeStrict) {
  const double wx = 0.06, wy = 0.038, h = 0.03, step = 0.003;
  std::vector<Eigen::Vector3d> p, n;
  for (double x = -wx / 2; x <= wx / 2 + 1e-9; x += step) {
    for (double y = -wy / 2; y <= wy / 2 + 1e-9; y += step) {
      p.emplace_back(x, y, h);
      n.emplace_back(0, 0, 1);
    }
    for (double z = step; z < h; z += step) {
      for (const double sy : {-1.0, 1.0}) {
        p.emplace_back(x, sy * wy / 2, z);
        n.emplace_back(0, sy, 0);
      }
    }
  }
  for (double y = -wy / 2; y <= wy / 2 + 1e-9; y += step) {
    for (double z = step; z < h; z += step) {
      for (const double sx : {-1.0, 1.0}) {
        p.emplace_back(sx * wx / 2, y, z);
        n.emplace_back(sx, 0, 0);
      }
    }
  }
  const auto cloud_with = [&](double spacing) {
    std::vector<Eigen::Vector3d> q = p, m = n;
    for (double x = -0.036; x <= 0.036 + 1e-9; x += spacing) {
      q.emplace_back(x, wy / 2 + 0.003, 0.6 * h);
      m.emplace_back(0, 1, 0);
    }
    OrientedCloud c;
    c.points.resize(3, static_cast<Eigen::Index>(q.size()));
    c.normals.resize(3, static_cast<Eigen::Index>(q.size()));
    for (std::size_t i = 0; i < q.size(); ++i) {
      c.points.col(static_cast<Eigen::Index>(i)) = q[i] + Eigen::Vector3d(1, 0, 0);
      c.normals.col(static_cast<Eigen::Index>(i)) = m[i];
    }
    return c;
  };
  const auto across = [](const std::vector<GraspCandidate>& grasps) {
    return std::count_if(grasps.begin(), grasps.end(),
                         [](const GraspCandidate& c) { return std::abs(c.closing.y()) > 0.9 && c.approach.z() < -0.9; });
  };
  for (GraspAlgorithm algorithm : {GraspAlgorithm::kApproximated, GraspAlgorithm::kExact}) {
    GenerationParams params;
    params.algorithm = algorithm;
    EXPECT_GT(across(GenerateGrasps(cloud_with(1.0), params)), 0) << "the clean block is graspable";
    EXPECT_EQ(across(GenerateGrasps(cloud_with(0.012), params)), 0);
  }
  // The task's fallback (SeedGraspSynthesiser): the exact algorithm, two stray points tolerated.
  GenerationParams tolerant;
  tolerant.algorithm = GraspAlgorithm::kExact;
  tolerant.finger_min_points = 3;
  EXPECT_GT(across(GenerateGrasps(cloud_with(0.012), tolerant)), 0);
  EXPECT_EQ(across(GenerateGrasps(cloud_with(0.002), tolerant)), 0);
}

}  // namespace
}  // namespace youbot::perception
