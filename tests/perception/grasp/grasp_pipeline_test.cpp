#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "support/perception_scenes.hpp"

namespace youbot::perception {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

struct Case {
  std::string scene;
  GraspAlgorithm algorithm;
};

std::string Name(const testing::TestParamInfo<Case>& info) {
  return info.param.scene + (info.param.algorithm == GraspAlgorithm::kExact ? "_exact" : "_approx");
}

class GraspPipelineTest : public testing::TestWithParam<Case> {};

// Ground truth: the best grasp grips the true object between its pads, collision-free.
TEST_P(GraspPipelineTest, BestGraspHoldsTheTrueObjectBetweenItsPadsWithoutCollision) {
  const core::Scene scene = test::LoadTestScene(GetParam().scene);
  const test::PipelineRun run = test::RunGraspPipeline(scene, GetParam().algorithm);
  ASSERT_TRUE(run.grasps) << run.grasps.error().message;
  const std::vector<ScoredGrasp>& grasps = *run.grasps;
  ASSERT_FALSE(grasps.empty());
  RecordProperty("candidates", std::to_string(run.candidates.size()));
  RecordProperty("admissible", std::to_string(grasps.size()));
  const ScoredGrasp& best = grasps.front();
  // Seed 7.5: on the floor the small arm can only grasp from above.
  if (GetParam().scene == "grasp_small_cube" || GetParam().scene == "grasp_tiny_cube" ||
      GetParam().scene == "grasp_bar" ||
      GetParam().scene == "grasp_concave" || GetParam().scene == "grasp_small_sphere" ||
      GetParam().scene == "grasp_cluttered") {
    EXPECT_TRUE(best.grasp.vertical);
    EXPECT_NEAR(best.grasp.approach.z(), -1.0, 1e-12);
  }
  const GripperParams gripper = test::GripperFor(scene);
  const Isometry3d& X_WG = best.X_WE;
  const Isometry3d X_GW = X_WG.inverse();

  // Opening within the gripper's range.
  EXPECT_GE(best.grasp.opening, gripper.min_opening() - 1e-9);
  EXPECT_LE(best.grasp.opening, gripper.max_opening() + 1e-9);

  // The true target between the pads: its surface points in the pads' cross-section all lie
  // within (−l1/2, l1/2) along the sliding axis, and both pads are close to a face.
  const Eigen::Matrix3Xd truth = test::SampleObjectSurface(test::FindObject(scene, "target"), 0.001);
  double y_min = 1e9, y_max = -1e9;
  int between = 0;
  for (int i = 0; i < truth.cols(); ++i) {
    const Vector3d p_G = X_GW * Vector3d(truth.col(i));
    if (std::abs(p_G.x()) > 0.5 * gripper.finger_width) continue;
    if (p_G.z() > gripper.tip_ahead || p_G.z() < gripper.finger_root()) continue;
    if (std::abs(p_G.y()) > 0.5 * best.grasp.opening + gripper.finger_thickness) continue;
    ++between;
    y_min = std::min(y_min, p_G.y());
    y_max = std::max(y_max, p_G.y());
  }
  ASSERT_GT(between, 10) << "nothing of the object between the fingers";
  const double half = 0.5 * best.grasp.opening;
  EXPECT_LT(y_max, half) << "the +y finger is inside the object";
  EXPECT_GT(y_min, -half) << "the -y finger is inside the object";
  EXPECT_GT(y_max - y_min, 0) << "width along the sliding direction";
  EXPECT_LT(best.grasp.opening - (y_max - y_min), 0.012) << "pads far from the faces";
  EXPECT_LT(half - y_max, 0.008) << "+y pad far from its face";
  EXPECT_LT(y_min + half, 0.008) << "-y pad far from its face";

  // No collision with any true object or the floor, for every robot cuboid at the grasp.
  const std::vector<Cuboid> robot =
      CalcRobotCuboids(engine::MakeYoubotArmModel(), best.configuration, gripper,
                       best.grasp.opening, SelectionParams{}.link_width);
  for (const core::SceneObject& object : scene.objects) {
    const Eigen::Matrix3Xd surface = test::SampleObjectSurface(object, 0.003);
    for (std::size_t k = 0; k < robot.size(); ++k) {
      for (int i = 0; i < surface.cols(); ++i) {
        ASSERT_FALSE(robot[k].Contains(surface.col(i), 0.001))
            << "cuboid " << k << " hits " << object.id << " at " << surface.col(i).transpose();
      }
    }
  }
  for (std::size_t k = 1; k < robot.size(); ++k) {
    const Eigen::Matrix3d& R = robot[k].X_WK.linear();
    const double low = robot[k].X_WK.translation().z() - (R.row(2).cwiseAbs() * robot[k].half)(0);
    EXPECT_GE(low, 0.0) << "cuboid " << k << " below the floor";
  }
}

INSTANTIATE_TEST_SUITE_P(
    SeedCases, GraspPipelineTest,
    testing::Values(Case{"grasp_small_cube", GraspAlgorithm::kApproximated},
                    // 2.5 cm: lower than the fingers (tips 3 cm ahead of the TCP), so the grasp
                    // is raised off the floor by selection.
                    Case{"grasp_tiny_cube", GraspAlgorithm::kApproximated},
                    Case{"grasp_bar", GraspAlgorithm::kApproximated},
                    Case{"grasp_concave", GraspAlgorithm::kApproximated},
                    Case{"grasp_small_sphere", GraspAlgorithm::kApproximated},
                    Case{"grasp_cube_on_cube", GraspAlgorithm::kApproximated},
                    Case{"grasp_cylinder_on_cube", GraspAlgorithm::kApproximated},
                    Case{"grasp_cluttered", GraspAlgorithm::kApproximated},
                    Case{"grasp_small_cube", GraspAlgorithm::kExact},
                    Case{"grasp_tiny_cube", GraspAlgorithm::kExact},
                    Case{"grasp_bar", GraspAlgorithm::kExact},
                    Case{"grasp_concave", GraspAlgorithm::kExact},
                    Case{"grasp_small_sphere", GraspAlgorithm::kExact},
                    Case{"grasp_cube_on_cube", GraspAlgorithm::kExact},
                    Case{"grasp_cylinder_on_cube", GraspAlgorithm::kExact},
                    Case{"grasp_cluttered", GraspAlgorithm::kExact}),
    Name);

}  // namespace
}  // namespace youbot::perception
