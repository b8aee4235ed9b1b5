#include <gtest/gtest.h>

#include "support/perception_scenes.hpp"

namespace youbot::perception {
namespace {

TEST(GraspPipeline, ObjectWiderThanTheGripperGivesNoGraspError) {
  const core::Scene scene = test::LoadTestScene("grasp_too_wide");
  for (GraspAlgorithm algorithm : {GraspAlgorithm::kApproximated, GraspAlgorithm::kExact}) {
    const test::PipelineRun run = test::RunGraspPipeline(scene, algorithm);
    ASSERT_GT(run.target.size(), 50) << "the object must be seen";
    if (run.grasps) {
      const ScoredGrasp& b = run.grasps->front();
      std::cout << "unexpected: " << run.grasps->size() << " phase " << b.grasp.phase << " p "
                << b.grasp.position.transpose() << " a " << b.grasp.approach.transpose() << " s "
                << b.grasp.closing.transpose() << " l1 " << b.grasp.opening << "\n";
    }
    ASSERT_FALSE(run.grasps);
    EXPECT_EQ(run.grasps.error().code, core::ErrorCode::kNoGraspFound);
    EXPECT_EQ(core::to_string(run.grasps.error().code), "no_grasp");
  }
}

TEST(GraspPipeline, WideFingerMountingGraspsTheSameObject) {
  // 60 mm box: out of reach of the 20–43 mm mounting, inside the wide 50–73 mm one.
  core::Scene scene = test::LoadTestScene("grasp_too_wide");
  scene.gripper_offset = 0.05;
  const test::PipelineRun run = test::RunGraspPipeline(scene, GraspAlgorithm::kApproximated);
  ASSERT_TRUE(run.grasps) << run.grasps.error().message;
  EXPECT_GT(run.grasps->front().grasp.opening, 0.06);
}

TEST(SelectGrasps, ReturnsNoGraspForNoCandidates) {
  OrientedCloud target;
  target.points = Eigen::Matrix3Xd::Random(3, 20);
  target.normals = Eigen::Matrix3Xd::Zero(3, 20);
  const auto result = SelectGrasps(engine::MakeYoubotArmModel(), {}, target, Eigen::Matrix3Xd(3, 0));
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().code, core::ErrorCode::kNoGraspFound);
  EXPECT_EQ(result.error().condition, "no_candidates");
}

TEST(SelectGrasps, RejectsGraspsOutOfTheArmsReachOrInsideObstacles) {
  // A single hand-made vertical grasp 0.9 m ahead at 0.03 m: feasible alone, infeasible
  // with an obstacle point where the finger would be, and at 2 m height.
  OrientedCloud target;
  target.points = Eigen::Vector3d(0.9, 0, 0.02).replicate(1, 20) + 0.01 * Eigen::Matrix3Xd::Random(3, 20);
  target.normals = Eigen::Matrix3Xd::Zero(3, 20);
  target.normals.row(2).setOnes();
  GraspCandidate c;
  c.position = Eigen::Vector3d(0.9, 0, 0.035);
  c.approach = -Eigen::Vector3d::UnitZ();
  c.closing = Eigen::Vector3d::UnitY();
  c.opening = 0.04;
  c.vertical = true;
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const Eigen::Matrix3Xd none(3, 0);
  ASSERT_TRUE(SelectGrasps(model, {c}, target, none));
  Eigen::Matrix3Xd obstacle(3, 1);
  obstacle.col(0) = Eigen::Vector3d(0.9, 0.027, 0.04);  // inside the +y finger
  const auto blocked = SelectGrasps(model, {c}, target, obstacle);
  ASSERT_FALSE(blocked);
  EXPECT_EQ(blocked.error().condition, "infeasible");
  GraspCandidate high = c;
  high.position.z() = 2.0;
  EXPECT_FALSE(SelectGrasps(model, {high}, target, none));
}

// ρ4 resolution (seed 3.15) turns the base so that the arm plane points at a grasp off to the
// side; with it off (seed 7.3's baseline) the base keeps its heading and moves sideways.
TEST(SelectGrasps, AlignsTheArmPlaneWithTheGraspUnlessRho4ResolutionIsOff) {
  OrientedCloud target;
  const Eigen::Vector3d p(0.6, 0.6, 0.02);
  target.points = p.replicate(1, 20) + 0.01 * Eigen::Matrix3Xd::Random(3, 20);
  target.normals = Eigen::Matrix3Xd::Zero(3, 20);
  target.normals.row(2).setOnes();
  GraspCandidate c;
  c.position = Eigen::Vector3d(p.x(), p.y(), 0.035);
  c.approach = -Eigen::Vector3d::UnitZ();
  c.opening = 0.04;
  c.vertical = true;
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const Eigen::Matrix3Xd none(3, 0);
  SelectionParams params;  // the base at the origin, heading +x
  SelectionParams no_rho4 = params;
  no_rho4.align_rho4 = false;
  // A closing direction joint 5 realises both ways (its range has a gap).
  core::Expected<std::vector<ScoredGrasp>> aligned = core::MakeError(core::ErrorCode::kInternal, "none"),
                                           fixed = aligned;
  for (int k = 0; k < 8 && !(aligned && fixed); ++k) {
    c.closing = Eigen::Vector3d(std::cos(k * M_PI / 8), std::sin(k * M_PI / 8), 0);
    aligned = SelectGrasps(model, {c}, target, none, params);
    fixed = SelectGrasps(model, {c}, target, none, no_rho4);
  }
  ASSERT_TRUE(aligned) << aligned.error().message;
  ASSERT_TRUE(fixed) << fixed.error().message;
  const core::Pose2d& a = aligned->front().configuration.base;
  const core::Pose2d& f = fixed->front().configuration.base;
  EXPECT_NEAR(f.yaw, 0.0, 1e-9) << "heading kept";
  EXPECT_GT(std::abs(a.yaw), 0.5) << "turned towards the grasp (π/4 off the heading)";
  EXPECT_LT(std::hypot(a.x, a.y), std::hypot(f.x, f.y)) << "less base travel when aligned";
}

}  // namespace
}  // namespace youbot::perception
