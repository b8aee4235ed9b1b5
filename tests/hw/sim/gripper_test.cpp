// The gripper holds what it grasps through its pads' contact and friction, not a constraint: lift
// a 3 cm cube by 10 cm, carry it 1 m, put it down; and a poor grasp (no squeeze, a pinch on the
// end edge of a bar) does not hold.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "support/sim_helpers.hpp"
#include "youbot/core/frames.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot::hw {
namespace {

/// TCP pose pointing down at p_W, fingers closing along W's y.
Eigen::Isometry3d DownwardTcp(const Eigen::Vector3d& p_W) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() << -1, 0, 0, 0, 1, 0, 0, 0, -1;
  X.translation() = p_W;
  return X;
}

engine::WholeBodyConfiguration Solve(const engine::ArmModel& model, const Eigen::Vector3d& p_W) {
  engine::Redundancy r;
  r.rho2 = 0.24;
  const core::Expected<engine::WholeBodyConfiguration> c =
      engine::SolveWholeBodyIk(model, DownwardTcp(p_W), r);
  EXPECT_TRUE(c.has_value()) << (c ? "" : c.error().message);
  return c ? *c : engine::WholeBodyConfiguration{};
}

/// Streams a cosine-blended joint motion from the current joints to q over T [s].
void MoveArm(SimBackend* sim, const core::ArmVector& q, double T) {
  const core::ArmVector q0 = sim->ReadState()->q;
  const int n = static_cast<int>(T / 0.01);
  for (int k = 1; k <= n; ++k) {
    const double s = 0.5 - 0.5 * std::cos(core::kPi * k / n);
    core::RobotCommand c;
    c.arm_mode = core::ArmMode::kPosition;
    c.arm = q0 + s * (q - q0);
    ASSERT_TRUE(sim->Send(c).has_value());
    ASSERT_TRUE(sim->Spin(0.01).has_value());
  }
  test::SpinFor(sim, 0.3);
}

void SetGripper(SimBackend* sim, double opening) {
  core::RobotCommand c;
  c.has_gripper = true;
  c.gripper_opening = opening;
  ASSERT_TRUE(sim->Send(c).has_value());
  test::SpinFor(sim, 1.5);
}

class GripperTest : public ::testing::Test {
 protected:
  void SetUp() override { Build(0.03, 0.02); }

  /// A cube of edge `size` [m] on the floor at (0.5, 0) and the robot placed so that the
  /// gripper reaches it pointing down; fingers mounted at `gripper_offset` [m].
  void Build(double size, double gripper_offset) {
    const std::string s = std::to_string(size);
    BuildWith(R"({"id": "cube", "shape": "box", "size": [)" + s + ", " + s + ", " + s +
                  R"(], "position": [0.5, 0, )" + std::to_string(size / 2) +
                  R"(], "colour": "#22aa44", "mass": 0.05})",
              gripper_offset);
  }

  /// The scene object `object` (JSON) and the robot placed so that the gripper reaches
  /// (0.5, 0, 0.035) pointing down, fingers closing along W's y.
  void BuildWith(const std::string& object, double gripper_offset) {
    // Grasp centre 3.5 cm above the floor so that the fingertips (3 cm past it) clear the floor.
    const Eigen::Vector3d p_grasp(0.5, 0.0, 0.035);
    grasp_ = Solve(model_, p_grasp);
    pre_ = Solve(model_, p_grasp + Eigen::Vector3d(0, 0, 0.10));
    ASSERT_NEAR(grasp_.base.x, pre_.base.x, 1e-6);
    const std::string robot = "{\"x\": " + std::to_string(grasp_.base.x) +
                              ", \"y\": " + std::to_string(grasp_.base.y) +
                              ", \"yaw\": " + std::to_string(grasp_.base.yaw) + "}";
    const core::Scene scene = test::SceneFromJson(
        R"({"robot": )" + robot.substr(0, robot.size() - 1) +
        ", \"gripper_offset\": " + std::to_string(gripper_offset) + R"(}, "objects": [)" +
        object + "]}");
    sim_ = std::make_unique<SimBackend>(test::FastSimConfig(scene));
  }

  /// Pose of the cube in the TCP frame.
  Eigen::Isometry3d CubeInTcp() const {
    return sim_->ReadTcpPose().inverse() * test::ObjectPose(*sim_, "cube");
  }

  const engine::ArmModel model_ = engine::MakeYoubotArmModel();
  engine::WholeBodyConfiguration grasp_, pre_;
  std::unique_ptr<SimBackend> sim_;
};

TEST_F(GripperTest, LiftsACubeTenCentimetresAndCarriesItOneMetreWithoutSlipping) {
  MoveArm(sim_.get(), pre_.q, 3.0);
  MoveArm(sim_.get(), grasp_.q, 2.0);
  EXPECT_NEAR(test::ObjectPose(*sim_, "cube").translation().z(), 0.015, 0.002)
      << "the open fingers went down around the cube without moving it";
  SetGripper(sim_.get(), 0.0);  // close: clamped to the finger offset, stops on the cube
  const core::RobotState closed = *sim_->ReadState();
  ASSERT_TRUE(closed.gripper_holding);
  EXPECT_NEAR(closed.gripper_opening, 0.03, 0.002) << "fingers stopped on the 3 cm cube";
  const Eigen::Isometry3d X_EO_grasped = CubeInTcp();

  MoveArm(sim_.get(), pre_.q, 2.0);
  EXPECT_NEAR(test::ObjectPose(*sim_, "cube").translation().z(), 0.115, 0.005) << "lifted 10 cm";

  // Carry 1 m: accelerate, cruise, brake.
  const double x0 = sim_->ReadState()->ground_truth.x;
  core::RobotCommand drive;
  drive.has_base = true;
  drive.base = {0.3, 0, 0};
  while (sim_->ReadState()->ground_truth.x - x0 < 1.0 - 0.03) {
    ASSERT_TRUE(sim_->Send(drive).has_value());
    ASSERT_TRUE(sim_->Spin(0.01).has_value());
  }
  core::RobotCommand stop;
  stop.has_base = true;
  test::SpinFor(sim_.get(), 1.0, 0.01, &stop);
  EXPECT_NEAR(sim_->ReadState()->ground_truth.x - x0, 1.0, 0.03);
  EXPECT_NEAR(test::ObjectPose(*sim_, "cube").translation().x(), 1.5, 0.03) << "carried along";

  const Eigen::Isometry3d X_EO = CubeInTcp();
  EXPECT_LT((X_EO.translation() - X_EO_grasped.translation()).norm(), 0.002)
      << "slip in the fingers [m]";
  EXPECT_TRUE(sim_->ReadState()->gripper_holding);
}

TEST_F(GripperTest, OpeningReleasesTheCubeOntoTheFloor) {
  MoveArm(sim_.get(), pre_.q, 3.0);
  MoveArm(sim_.get(), grasp_.q, 2.0);
  SetGripper(sim_.get(), 0.0);
  ASSERT_TRUE(sim_->ReadState()->gripper_holding);
  SetGripper(sim_.get(), 1.0);  // open fully (clamped to offset + 23 mm)
  EXPECT_FALSE(sim_->ReadState()->gripper_holding);
  EXPECT_NEAR(sim_->ReadState()->gripper_opening, 0.043, 1e-3);
  MoveArm(sim_.get(), pre_.q, 2.0);
  EXPECT_NEAR(test::ObjectPose(*sim_, "cube").translation().z(), 0.015, 0.002)
      << "the cube stays on the floor when the open gripper leaves";
}

TEST_F(GripperTest, WideFingerMountingHoldsALargerCube) {
  Build(0.05, 0.04);  // opening 40–63 mm: a 5 cm cube does not fit the standard mounting
  MoveArm(sim_.get(), pre_.q, 3.0);
  MoveArm(sim_.get(), grasp_.q, 2.0);
  SetGripper(sim_.get(), 0.0);
  ASSERT_TRUE(sim_->ReadState()->gripper_holding);
  EXPECT_NEAR(sim_->ReadState()->gripper_opening, 0.05, 0.002);
  MoveArm(sim_.get(), pre_.q, 2.0);
  EXPECT_NEAR(test::ObjectPose(*sim_, "cube").translation().z(), 0.125, 0.005) << "lifted 10 cm";
}

TEST_F(GripperTest, ClosingOnlyToTheCubesWidthDoesNotLiftIt) {
  // The pads touch the cube but do not squeeze it: nothing but friction could hold it, and
  // friction needs a normal force.
  MoveArm(sim_.get(), pre_.q, 3.0);
  MoveArm(sim_.get(), grasp_.q, 2.0);
  SetGripper(sim_.get(), 0.03);
  EXPECT_FALSE(sim_->ReadState()->gripper_holding);
  MoveArm(sim_.get(), pre_.q, 2.0);
  EXPECT_NEAR(test::ObjectPose(*sim_, "cube").translation().z(), 0.015, 0.002)
      << "the cube stays on the floor";
}

/// Tilt [rad] of a bar's long (x) axis from the horizontal.
double BarTilt(const Eigen::Isometry3d& X_WO) {
  return std::asin(std::min(1.0, std::abs(X_WO.linear().col(0).z())));
}

constexpr const char* kBar =
    R"({"id": "bar", "shape": "box", "size": [0.14, 0.03, 0.03], "position": [%X%, 0, 0.015],
        "colour": "#22aa44", "mass": 0.1})";

std::string BarAt(double x) {
  std::string s = kBar;
  s.replace(s.find("%X%"), 3, std::to_string(x));
  return s;
}

TEST_F(GripperTest, ABarGraspedAtItsMiddleStaysLevelWhenLifted) {
  BuildWith(BarAt(0.5), 0.02);
  MoveArm(sim_.get(), pre_.q, 3.0);
  MoveArm(sim_.get(), grasp_.q, 2.0);
  SetGripper(sim_.get(), 0.0);
  ASSERT_TRUE(sim_->ReadState()->gripper_holding);
  MoveArm(sim_.get(), pre_.q, 2.0);
  test::SpinFor(sim_.get(), 2.0);
  const Eigen::Isometry3d X = test::ObjectPose(*sim_, "bar");
  EXPECT_NEAR(X.translation().z(), 0.115, 0.005) << "lifted 10 cm";
  EXPECT_LT(BarTilt(X), 2.0 * core::kPi / 180) << "held level";
  EXPECT_TRUE(sim_->ReadState()->gripper_holding);
}

TEST_F(GripperTest, ABarPinchedOnItsEndEdgeTurnsOutOfTheFingers) {
  // The bar's end edge runs across the middle of the pads: half a patch, 7 cm from the bar's
  // centre of mass. The pads' torsional friction cannot hold that moment, so the bar swings
  // down about the pinch (a weld would have lifted it level).
  BuildWith(BarAt(0.5 + 0.07), 0.02);
  MoveArm(sim_.get(), pre_.q, 3.0);
  MoveArm(sim_.get(), grasp_.q, 2.0);
  SetGripper(sim_.get(), 0.0);
  ASSERT_TRUE(sim_->ReadState()->gripper_holding) << "both pads touch the bar's end";
  MoveArm(sim_.get(), pre_.q, 2.0);
  test::SpinFor(sim_.get(), 2.0);
  const Eigen::Isometry3d X = test::ObjectPose(*sim_, "bar");
  EXPECT_GT(BarTilt(X), 30.0 * core::kPi / 180) << "z " << X.translation().z();
}

TEST_F(GripperTest, ClosingOnNothingDoesNotHold) {
  SetGripper(sim_.get(), 0.0);
  EXPECT_FALSE(sim_->ReadState()->gripper_holding);
  EXPECT_NEAR(sim_->ReadState()->gripper_opening, 0.02, 1e-3) << "closed to the finger offset";
}

}  // namespace
}  // namespace youbot::hw
