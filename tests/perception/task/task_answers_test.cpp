// The task's perception and planning answers without a server: camera frames rendered by the
// ray-cast camera, requests asked as the machine asks them, answers checked against the scene.
#include "youbot/engine/task/task_answers.hpp"
#include "youbot/engine/task/motion_planner.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "support/perception_scenes.hpp"
#include "youbot/hw/scene_json.hpp"

namespace youbot::engine {
namespace {

struct Views {
  Views() = default;
  explicit Views(core::Scene s, const std::string& object = "target")
      : scene(std::move(s)), p_WO(test::FindObject(scene, object).X_WO.translation()) {}

  core::Scene scene = test::LoadTestScene("grasp_small_cube");
  Eigen::Vector3d p_WO = test::FindObject(scene, "target").X_WO.translation();
  std::vector<core::Pose2d> poses = TaskViewPoses();
  hw::RaycastCamera camera{scene, hw::RaycastCameraConfig{}};

  // Where step 3 takes its views: at the object standoff, starting from the robot's side and
  // going round counter-clockwise over the view arc, facing the object.
  std::vector<core::Pose2d> TaskViewPoses() const {
    const TaskConfig c;
    const double start = std::atan2(scene.robot.y - p_WO.y(), scene.robot.x - p_WO.x());
    std::vector<core::Pose2d> out;
    for (int k = 0; k < c.object_views; ++k) {
      const double bearing = start + c.object_view_arc * k / (c.object_views - 1);
      out.push_back({p_WO.x() + c.object_standoff * std::cos(bearing),
                     p_WO.y() + c.object_standoff * std::sin(bearing), bearing + M_PI});
    }
    return out;
  }
  TaskConfig Config() const {
    TaskConfig c;
    c.gripper_min = scene.gripper_offset;
    c.gripper_max = scene.gripper_offset + 0.023;
    return c;
  }
  // Asks for the four views of step 3, as the machine does (view = views taken so far); each
  // must see the object, or (every = false) at least two.
  void Take(TaskAnswers& answers, TaskState& s, bool every = true) {
    int seen = 0;
    for (std::size_t k = 0; k < poses.size(); ++k) {
      CircleState circle;
      circle.view = static_cast<int>(k);
      s.in_step = circle;
      s.pose = poses[k];
      const FrameSource frame = [&]() -> core::Expected<core::RgbdFrame> {
        return camera.Render(hw::CalcCameraPose(s.pose));
      };
      const auto e = answers.Answer(s, PerceptionRequest::kAddObjectView, frame);
      ASSERT_TRUE(e && std::holds_alternative<TargetSighted>(*e));
      if (every) EXPECT_TRUE(std::get<TargetSighted>(*e).found) << "view " << k;
      seen += std::get<TargetSighted>(*e).found ? 1 : 0;
    }
    EXPECT_GE(seen, 2);
    s.pose = poses.front();  // back where the first view was taken, facing the object
  }
};

const perception::ColourFilter& Filter(const std::string& colour) {
  static const auto filters = perception::MakeDefaultColourFilters();
  return filters.at(colour);
}

TEST(TaskAnswers, FourViewsOfACubeOnTheFloorGiveAFeasibleGraspOnTheCube) {
  Views v;
  TaskAnswers answers(v.Config(), AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  v.Take(answers, s);
  const auto e = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  ASSERT_TRUE(e && std::holds_alternative<GraspsSynthesised>(*e));
  const auto& g = std::get<GraspsSynthesised>(*e);
  ASSERT_TRUE(g.ok) << g.message;
  EXPECT_GT(g.plan.feasible, 0);
  EXPECT_GE(g.plan.admissible, g.plan.feasible);
  // The TCP within the cube (4 cm) and the findings the task object reports.
  EXPECT_LT((g.plan.X_WE.translation() - v.p_WO).head<2>().norm(), 0.02);
  const TaskFindings& f = answers.findings();
  ASSERT_TRUE(f.chosen_grasp && f.admissible_grasps && f.feasible_grasps && f.grasp_candidates);
  EXPECT_EQ(*f.feasible_grasps, g.plan.feasible);
  EXPECT_FALSE(f.grasp_candidates->empty());
  EXPECT_TRUE(f.grasp_candidates->front().score.has_value());
  EXPECT_GT(answers.object_model().size(), 100);
}

// Two views a quarter turn apart, each square to one face of the cube (views 3 and 4 blocked,
// the wide batch's scene 4058): no face is seen opposite another, and the seen points alone
// give no grasp. The faces never seen are assumed to mirror the seen ones: the grasp closes on
// a seen face and its opposite, opening for the cube's true width.
TEST(TaskAnswers, ACubeSeenOnTwoAdjacentFacesOnlyIsGraspedAcrossAFaceAssumedOpposite) {
  core::Scene scene = test::LoadTestScene("grasp_small_cube");
  core::SceneObject& cube = scene.objects.front();
  cube.X_WO.linear() = Eigen::Matrix3d::Identity();  // faces along x and y
  Views v(scene);
  v.poses = {{v.p_WO.x() - 0.65, v.p_WO.y(), 0.0}, {v.p_WO.x(), v.p_WO.y() + 0.65, -M_PI / 2}};
  TaskAnswers answers(v.Config(), AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  v.Take(answers, s);
  const auto e = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  ASSERT_TRUE(e && std::holds_alternative<GraspsSynthesised>(*e));
  const auto& g = std::get<GraspsSynthesised>(*e);
  ASSERT_TRUE(g.ok) << g.message;
  EXPECT_NE(g.message.find("assumed to mirror the seen ones"), std::string::npos) << g.message;
  // Across two faces: the closing axis along x or y, the TCP over the cube's centre, and the
  // opening the cube's 3 cm plus the clearance the pads keep (not a pinch on a phantom face).
  const Eigen::Vector3d closing = g.plan.X_WE.linear().col(1);
  EXPECT_GT(std::max(std::abs(closing.x()), std::abs(closing.y())), 0.97);
  EXPECT_LT((g.plan.X_WE.translation() - v.p_WO).head<2>().norm(), 0.008);
  EXPECT_GT(g.plan.opening, 0.03);
  EXPECT_LT(g.plan.opening, 0.03 + 0.012);
}

TEST(TaskAnswers, NoViewOfTheObjectIsObjectNotFoundNotACrash) {
  TaskAnswers answers(TaskConfig{}, AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  const FrameSource broken = []() -> core::Expected<core::RgbdFrame> {
    return core::MakeError(core::ErrorCode::kHardwareFault, "camera unplugged");
  };
  const auto look = answers.Answer(s, PerceptionRequest::kAddObjectView, broken);
  ASSERT_TRUE(look && std::holds_alternative<TargetSighted>(*look));
  EXPECT_FALSE(std::get<TargetSighted>(*look).found);
  const auto e = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, broken);
  ASSERT_TRUE(e && std::holds_alternative<GraspsSynthesised>(*e));
  EXPECT_FALSE(std::get<GraspsSynthesised>(*e).ok);
  EXPECT_EQ(std::get<GraspsSynthesised>(*e).reason, ErrorCode::kObjectNotFound);
  EXPECT_FALSE(answers.Answer(s, PerceptionRequest::kNone, broken));
}

// Another grasp algorithm is one class: here one that keeps the seed's grasps but only those
// from the side (none on a cube on the floor, for this arm), and one that sees none at all.
class SideOnly : public GraspSynthesiser {
 public:
  explicit SideOnly(const TaskConfig& c) : seed_(c, true) {}
  GraspSynthesis Synthesise(const perception::OrientedCloud& model, const Eigen::Matrix3Xd& obstacles,
                            const TaskState& state) const override {
    ++calls;
    points = model.size();
    GraspSynthesis out = seed_.Synthesise(model, obstacles, state);
    auto& a = out.admissible;
    a.erase(std::remove_if(a.begin(), a.end(), [](const auto& g) { return g.vertical; }), a.end());
    out.ranked = core::MakeError(core::ErrorCode::kUnreachable, "no side grasp reachable");
    return out;
  }
  mutable int calls = 0;
  mutable int points = 0;

 private:
  SeedGraspSynthesiser seed_;
};

TEST(TaskAnswers, APluggedGraspAlgorithmDecidesTheGraspAndItsFailureIsReported) {
  Views v;
  auto side = std::make_shared<SideOnly>(v.Config());
  TaskAnswers answers(v.Config(), AnswerConfig{}, Filter("green"), Filter("blue"), side);
  TaskState s;
  v.Take(answers, s);
  const auto e = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  ASSERT_TRUE(e && std::holds_alternative<GraspsSynthesised>(*e));
  const auto& g = std::get<GraspsSynthesised>(*e);
  // Given the merged model, and when that gave no feasible grasp, the model completed by
  // symmetry (more points).
  EXPECT_EQ(side->calls, 2);
  EXPECT_GT(side->points, 100);
  EXPECT_FALSE(g.ok);
  EXPECT_NE(g.message.find("no side grasp reachable"), std::string::npos) << g.message;
  ASSERT_TRUE(answers.findings().feasible_grasps);
  EXPECT_EQ(*answers.findings().feasible_grasps, 0);
  EXPECT_FALSE(answers.findings().chosen_grasp);
}

// A look for the object that does not see it still feeds the memory and the navigator: the
// release colour in the same frame (the blue table, 1.4 m ahead) and the obstacle points of
// what stands above the floor (the grey crate), both where the scene has them.
TEST(TaskAnswers, ALookSeesTheOtherColourAndTheObstaclesInTheSameFrame) {
  const core::Scene scene = test::LoadTestScene("scenario_search_far_object");
  hw::RaycastCamera camera{scene, hw::RaycastCameraConfig{}};
  TaskAnswers answers(TaskConfig{}, AnswerConfig{}, Filter("green"), Filter("blue"));
  auto look_from = [&](const core::Pose2d& pose) {
    TaskState s;
    s.step = TaskStep::kFindObject;
    s.in_step = SearchState{};
    s.pose = pose;
    const FrameSource frame = [&]() -> core::Expected<core::RgbdFrame> {
      return camera.Render(hw::CalcCameraPose(pose));
    };
    const auto e = answers.Answer(s, PerceptionRequest::kLookForObject, frame);
    EXPECT_TRUE(e && std::holds_alternative<TargetSighted>(*e));
    return std::get<TargetSighted>(*e);
  };
  const Eigen::Vector3d p_table = test::FindObject(scene, "surface").X_WO.translation();
  const Eigen::Vector3d p_crate = test::FindObject(scene, "crate").X_WO.translation();
  const TargetSighted table = look_from({0, 0, std::atan2(p_table.y(), p_table.x())});
  EXPECT_FALSE(table.found);  // the cube is 3.1 m away the other way
  ASSERT_TRUE(table.other);
  EXPECT_GT(table.other->points, 50);
  EXPECT_LT((table.other->p_WCentroid - p_table).head<2>().norm(), 0.25);
  const TargetSighted crate = look_from({0, 0, std::atan2(p_crate.y(), p_crate.x())});
  EXPECT_FALSE(crate.found);
  EXPECT_FALSE(crate.other);  // no blue that way
  ASSERT_GT(crate.obstacles.cols(), 20);
  int on_crate = 0;
  for (Eigen::Index i = 0; i < crate.obstacles.cols(); ++i) {
    const Eigen::Vector2d d = crate.obstacles.col(i) - p_crate.head<2>();
    on_crate += d.cwiseAbs().maxCoeff() < 0.15 + 0.02;  // the crate is 0.3 m square
  }
  EXPECT_GT(on_crate, 0.9 * crate.obstacles.cols()) << on_crate << " of " << crate.obstacles.cols();
}

}  // namespace
}  // namespace youbot::engine

namespace youbot::engine {
namespace {

// A green can 0.9 m ahead, standing (rpy 0) or lying (axis along y), on the floor or on a
// 0.1 m blue table.
// The object (its scene JSON) at (0.9, 0), on a 0.4 m blue table `table` high (none at 0).
core::Scene SceneOnTable(std::string objects, double table) {
  if (table > 0) {
    objects += R"(, {"id": "table", "shape": "box", "size": [0.4, 0.4, )" + std::to_string(table) +
               R"(], "position": [0.9, 0, )" + std::to_string(table / 2) +
               R"(], "colour": "#2244cc", "fixed": true})";
  }
  auto scene = hw::ParseScene(R"({"robot": {"x": 0, "y": 0, "yaw": 0}, "objects": [)" + objects + "]}");
  EXPECT_TRUE(scene.has_value()) << (scene ? "" : scene.error().message);
  return scene ? *scene : core::Scene{};
}

core::Scene CanScene(bool lying, double table) {
  const double r = 0.015, l = 0.06;
  const double z = table + (lying ? r : l / 2);
  return SceneOnTable(R"({"id": "target", "shape": "cylinder", "radius": 0.015, "length": 0.06,
      "position": [0.9, 0, )" + std::to_string(z) + R"(], "rpy": [)" + (lying ? "1.5708" : "0") +
                          R"(, 0, 0], "colour": "#22aa44", "mass": 0.05})",
                      table);
}

// Step 12's look at what was placed at (0.9, 0) on the table of `placed`, `table` high, from
// `back` before it, facing it.
PlacementVerified VerifyOnTable(TaskAnswers& answers, TaskState& s, const core::Scene& placed,
                                double table = 0.1, double back = 0.7) {
  hw::RaycastCamera camera{placed, hw::RaycastCameraConfig{}};
  s.place.X_WO = Eigen::Isometry3d(Eigen::Translation3d(0.9, 0, table));
  s.pose = {0.9 - back, 0, 0};  // backed off, facing it
  const FrameSource frame = [&]() -> core::Expected<core::RgbdFrame> {
    return camera.Render(hw::CalcCameraPose(s.pose));
  };
  const auto e = answers.Answer(s, PerceptionRequest::kVerifyPlacement, frame);
  EXPECT_TRUE(e && std::holds_alternative<PlacementVerified>(*e));
  return e && std::holds_alternative<PlacementVerified>(*e) ? std::get<PlacementVerified>(*e)
                                                             : PlacementVerified{};
}

// Step 12's look at a can lying on the table where it was placed, after the task modelled it
// standing (`stood_first`) and then lying (a retry after it fell out of the fingers).
PlacementVerified VerifyLyingCan(bool stood_first) {
  TaskConfig config;
  TaskAnswers answers(config, AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  for (bool lying : {false, true}) {
    if (!lying && !stood_first) continue;
    Views v(CanScene(lying, 0));
    v.Take(answers, s);
    answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  }
  return VerifyOnTable(answers, s, CanScene(true, 0.1));
}

TEST(TaskAnswers, ACanThatStoodWhenFirstSeenAndIsPlacedLyingFellOver) {
  // The scenario suite's false success (can onto a round table, seed 3): the can squeezed out of
  // an off-centre grasp and fell, was grasped again lying and placed lying; the check compared
  // it with the lying model and called it placed.
  const PlacementVerified e = VerifyLyingCan(true);
  ASSERT_TRUE(e.seen) << e.message;
  EXPECT_TRUE(e.on_surface) << e.message;
  EXPECT_TRUE(e.fell_over) << e.message;
  EXPECT_NE(e.message.find("grasped lying"), std::string::npos) << e.message;
}

// A block 5.5 cm tall and 4.5 cm wide, seen standing, then lying on the table on its 4.5 cm
// side: 0.82 of its height, above the old "under 3/4" line (held-out scene 6098's false
// success was such a block, 0.67 with noise), nearer its width than its height: it fell over.
TEST(TaskAnswers, ABlockThatStoodAndLiesOnASideNearlyAsTallFellOver) {
  const auto block = [](bool lying, double table) {
    const std::string z = std::to_string(table + (lying ? 0.0225 : 0.0275));
    return SceneOnTable(R"({"id": "target", "shape": "box", "size": [0.03, 0.045, 0.055],
        "position": [0.9, 0, )" + z + R"(], "rpy": [)" + (lying ? "1.5708" : "0") +
                            R"(, 0, 0.3], "colour": "#22aa44", "mass": 0.05})",
                        table);
  };
  TaskAnswers answers(TaskConfig{}, AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  Views v(block(false, 0));
  v.Take(answers, s);
  answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  for (const bool lying : {true, false}) {
    const PlacementVerified r = VerifyOnTable(answers, s, block(lying, 0.1));
    ASSERT_TRUE(r.seen) << r.message;
    EXPECT_TRUE(r.on_surface) << r.message;
    EXPECT_EQ(r.fell_over, lying) << r.message;  // standing again, it did not
  }
}

TEST(TaskAnswers, ACanLyingFromTheStartIsPlacedAsItLay) {
  const PlacementVerified e = VerifyLyingCan(false);
  ASSERT_TRUE(e.seen) << e.message;
  EXPECT_TRUE(e.on_surface) << e.message;
  EXPECT_FALSE(e.fell_over) << e.message;
}

}  // namespace
}  // namespace youbot::engine

namespace youbot::engine {
namespace {

// A tool pose (W) with the approach `approach` and the fingers closing along y, TCP z high.
Eigen::Isometry3d ToolPose(const Eigen::Vector3d& approach, double z) {
  Eigen::Matrix3d R;
  R.col(2) = approach.normalized();
  R.col(1) = Eigen::Vector3d::UnitY();
  R.col(0) = R.col(1).cross(R.col(2));
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() << 0.6, 0, z;
  return X;
}

TEST(TaskAnswers, AGraspFromAboveCannotLetGoOfACanOnAHighTableAGraspFromTheSideCan) {
  const TaskConfig config;
  const core::Pose2d robot{0, 0, 0};
  // A 6 cm can on the floor, held from above 1.5 cm below its top, or from the side at half height.
  const Eigen::Isometry3d above = ToolPose({0, 0, -1}, 0.045);
  const Eigen::Isometry3d side = ToolPose({1, 0, 0}, 0.03);
  EXPECT_TRUE(CanReleaseAt(config, robot, above, 0.0, 0.08));
  EXPECT_FALSE(CanReleaseAt(config, robot, above, 0.0, 0.25));  // the vertical tool's ≈ 0.23 m
  EXPECT_TRUE(CanReleaseAt(config, robot, side, 0.0, 0.25));
  EXPECT_FALSE(CanReleaseAt(config, robot, side, 0.0, 0.9));  // above the arm altogether
}

// The release surface seen (remembered) before the grasp: of the grasps of a standing can the one
// chosen is one that can let go of it on that table's top, 26 cm high — from the side.
TEST(TaskAnswers, WithAHighReleaseTableRememberedTheGraspChosenCanLetGoOnIt) {
  TaskConfig config;
  TaskAnswers answers(config, AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  Views v(CanScene(false, 0));
  v.Take(answers, s);
  RememberedSighting table;
  table.surface = true;
  table.p_WCentroid = {0, 1.5, 0.2};
  table.p_WNearest = {0, 1.3, 0.26};
  table.top = 0.26;
  table.points = 2000;
  table.sightings = 3;
  s.memory.push_back(table);
  const auto e = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  ASSERT_TRUE(e && std::holds_alternative<GraspsSynthesised>(*e));
  const auto& g = std::get<GraspsSynthesised>(*e);
  ASSERT_TRUE(g.ok) << g.message;
  EXPECT_NE(g.message.find("let go of the object 0.260 m high on the release surface remembered 0.260 m high"),
            std::string::npos) << g.message;
  const double bottom = 0.0;
  EXPECT_TRUE(CanReleaseAt(config, s.pose, g.plan.X_WE, bottom, 0.26));
  EXPECT_GT(g.plan.X_WE.linear().col(2).head<2>().norm(), 0.3) << "not from above";
}

// A board over a grasp from the side (a bench's, 0.35 m above a TCP 3 cm high, reaching 0.2 m
// back towards the base) is overhead: the gripper rises within the headroom and backs out past
// the board's edge. A wall behind the object is not (its points reach down into the gripper's
// band), and the open floor has nothing overhead.
TEST(TaskAnswers, ABoardOverAGraspIsOverheadAWallIsNot) {
  const Eigen::Isometry3d side = ToolPose({1, 0, 0}, 0.03);  // TCP at (0.6, 0, 0.03), from −x
  const core::Pose2d base{0.2, 0, 0};
  std::vector<Eigen::Vector3d> board, wall;
  for (double x = 0.4; x <= 0.8; x += 0.01) {
    for (double y = -0.3; y <= 0.3; y += 0.01) board.emplace_back(x, y, 0.38);
  }
  for (double y = -0.3; y <= 0.3; y += 0.01) {
    for (double z = 0; z <= 0.4; z += 0.01) wall.emplace_back(0.45, y, z);
  }
  auto matrix = [](const std::vector<Eigen::Vector3d>& p) {
    Eigen::Matrix3Xd m(3, p.size());
    for (std::size_t i = 0; i < p.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = p[i];
    return m;
  };
  const GraspClearance under = CalcGraspClearance(matrix(board), side, base);
  EXPECT_NEAR(under.withdraw, 0.2 + 0.07, 0.011);  // its edge 0.2 m back, plus the margin
  EXPECT_NEAR(under.headroom, 0.38 - 0.03 - 0.035, 1e-6);
  EXPECT_TRUE(under.out.isApprox(Eigen::Vector2d(-1, 0)));
  const GraspClearance behind_a_wall = CalcGraspClearance(matrix(wall), side, base);
  EXPECT_EQ(behind_a_wall.withdraw, 0);
  const GraspClearance open = CalcGraspClearance(Eigen::Matrix3Xd(3, 0), side, base);
  EXPECT_EQ(open.withdraw, 0);
  EXPECT_TRUE(std::isinf(open.headroom));
}

// Structure cut off on both sides of an object (a bench's two legs, 0.3 m apart, seen up to
// 0.33 m) holds a roof over their extent at their highest point; one wall beside it does not.
TEST(TaskAnswers, CutOffStructureOnBothSidesOfTheObjectHoldsARoofOneWallDoesNot) {
  const Eigen::Vector3d object(1, 0, 0.015);
  std::vector<Eigen::Vector3d> legs, wall;
  for (double x = 0.85; x <= 1.15; x += 0.03) {
    for (const double y : {-0.3, 0.3}) legs.emplace_back(x, y, y > 0 ? 0.33 : 0.31);
    wall.emplace_back(x, 0.3, 0.33);
  }
  const Eigen::Matrix3Xd roof = HypothesiseRoof(legs, object, 0.03);
  ASSERT_GT(roof.cols(), 100);
  EXPECT_NEAR(roof.row(2).minCoeff(), 0.33, 1e-9);  // the highest the legs were seen
  EXPECT_NEAR(roof.row(2).maxCoeff(), 0.33, 1e-9);
  EXPECT_NEAR(roof.row(0).minCoeff(), 0.85 - 0.02, 0.011);
  EXPECT_NEAR(roof.row(1).maxCoeff(), 0.3 + 0.02, 0.011);
  EXPECT_EQ(HypothesiseRoof(wall, object, 0.03).cols(), 0);
  // Never lower than just over the object.
  EXPECT_NEAR(HypothesiseRoof(legs, object, 0.31).row(2).minCoeff(), 0.35, 1e-9);
}

// The seed's test case 10: a 3 cm cube on a shelf's lower board (top 0.15 m), the upper board's
// underside 0.41 m. No grasp from above fits under the upper board; from the side the palm,
// behind the fingers, meets the lower board unless the grasp is raised off it. The grasp chosen
// comes in from an open side, clear of the board it stands on, rises no higher than under the
// upper board and backs out past that board's edge (0.15 m from the cube) before the arm folds.
TEST(TaskAnswers, ACubeOnAShelfIsGraspedFromTheSideAndBackedOutFromUnderTheUpperBoard) {
  Views v(test::LoadTestScene("seed_tc10_cube_on_a_shelf"), "object");
  TaskAnswers answers(v.Config(), AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  v.Take(answers, s, false);  // the shelf's side panels hide it from two of the four views
  const auto e = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  ASSERT_TRUE(e && std::holds_alternative<GraspsSynthesised>(*e));
  const auto& g = std::get<GraspsSynthesised>(*e);
  ASSERT_TRUE(g.ok) << g.message;
  const Eigen::Isometry3d& X = g.plan.X_WE;
  EXPECT_LT((X.translation() - v.p_WO).norm(), 0.02);
  EXPECT_GT(X.linear().col(2).head<2>().norm(), 0.6) << "not from above";
  perception::GripperParams gripper;
  gripper.finger_offset = v.scene.gripper_offset;
  const perception::GripperCuboids c = perception::MakeGripperCuboids(gripper, X, g.plan.opening);
  for (const perception::Cuboid* k : {&c.finger_pos, &c.finger_neg, &c.palm}) {
    const Eigen::Matrix3d& R = k->X_WK.linear();
    const double lowest = k->X_WK.translation().z() - R.row(2).cwiseAbs().dot(k->half);
    EXPECT_GT(lowest, 0.15) << "into the board it stands on";
  }
  EXPECT_GT(g.plan.withdraw, 0.15) << g.message << "; " << answers.cut_off().size() << " cut off";
  EXPECT_LT(g.plan.withdraw, 0.35);
  EXPECT_GT(g.plan.headroom, 0.1);
  EXPECT_LT(X.translation().z() + g.plan.headroom, 0.41);
}

}  // namespace
}  // namespace youbot::engine

namespace youbot::engine {
namespace {

// Step 12's look at a can standing where it was placed on a 0.28 m table, from `back` [m] behind
// the placing pose (the base's centre), as after a release and the back-off.
PlacementVerified VerifyStandingCanOnAHighTable(double back) {
  TaskConfig config;
  TaskAnswers answers(config, AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  Views v(CanScene(false, 0));
  v.Take(answers, s);
  answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);  // modelled standing
  return VerifyOnTable(answers, s, CanScene(false, 0.28), 0.28, back);
}

// The held-out scene 2051's false failure: a standing block on a 28 cm table, seen from so far
// back that the view's upper edge cut off its top, was called fallen over. From there its height
// is not known (looked at again from nearer); from nearer it stands.
TEST(TaskAnswers, AStandingCanCutOffByTheViewsUpperEdgeIsNotCalledFallen) {
  const PlacementVerified far = VerifyStandingCanOnAHighTable(1.1);
  EXPECT_FALSE(far.fell_over) << far.message;
  EXPECT_FALSE(far.seen) << far.message;
  EXPECT_TRUE(far.cut_off) << far.message;
  EXPECT_NE(far.message.find("upper edge"), std::string::npos) << far.message;
  const PlacementVerified near = VerifyStandingCanOnAHighTable(TaskConfig{}.verify_near + 0.1);
  EXPECT_TRUE(near.seen && near.on_surface) << near.message;
  EXPECT_FALSE(near.fell_over || near.cut_off) << near.message;
}

}  // namespace
}  // namespace youbot::engine

namespace youbot::engine {
namespace {

// A 15 cm green bar lying across x at (x, y, z) and, when `table`, the blue table it is released
// on: 0.3 m deep (x 0.75–1.05), 0.8 m long along y, 0.1 m high.
core::Scene BarScene(const Eigen::Vector3d& bar, bool table) {
  std::string objects = R"({"id": "target", "shape": "box", "size": [0.03, 0.15, 0.03],
      "position": [)" + std::to_string(bar.x()) + ", " + std::to_string(bar.y()) + ", " +
                        std::to_string(bar.z()) + R"(], "colour": "#22aa44", "mass": 0.05})";
  if (table) {
    objects += R"(, {"id": "table", "shape": "box", "size": [0.3, 0.8, 0.1],
        "position": [0.9, 0, 0.05], "colour": "#2244cc", "fixed": true})";
  }
  auto scene =
      hw::ParseScene(R"({"robot": {"x": 0, "y": 0, "yaw": 0}, "objects": [)" + objects + "]}");
  EXPECT_TRUE(scene.has_value()) << (scene ? "" : scene.error().message);
  return scene ? *scene : core::Scene{};
}

// Step 12's looks at the bar after it was released on the table and came to rest at each of
// `rests`: slid [m] from the placing pose along the table (true) or fallen as far in front of it.
std::vector<PlacementVerified> VerifySlidBar(const std::vector<std::pair<double, bool>>& rests) {
  TaskConfig config;
  TaskAnswers answers(config, AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  Views v(BarScene({0.9, 0, 0.015}, false));
  v.Take(answers, s);
  const auto g = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  EXPECT_TRUE(g && std::holds_alternative<GraspsSynthesised>(*g) &&
              std::get<GraspsSynthesised>(*g).ok);
  if (g && std::holds_alternative<GraspsSynthesised>(*g)) {
    s.grasp.X_WE = std::get<GraspsSynthesised>(*g).plan.X_WE;
  }
  // The table (the bar now held, out of view), seen from the robot 0.75 m before its edge.
  s.pose = {0, 0, 0};
  s.in_step = CircleState{};
  const core::Scene table = BarScene({5, 5, 0.015}, true);
  hw::RaycastCamera table_camera{table, hw::RaycastCameraConfig{}};
  const FrameSource table_frame = [&]() -> core::Expected<core::RgbdFrame> {
    return table_camera.Render(hw::CalcCameraPose(s.pose));
  };
  const auto seen = answers.Answer(s, PerceptionRequest::kAddSurfaceView, table_frame);
  EXPECT_TRUE(seen && std::holds_alternative<TargetSighted>(*seen) &&
              std::get<TargetSighted>(*seen).found);
  const auto placing = answers.Answer(s, PerceptionRequest::kSolvePlacing, nullptr);
  EXPECT_TRUE(placing && std::holds_alternative<PlacingSolved>(*placing) &&
              std::get<PlacingSolved>(*placing).ok);
  std::vector<PlacementVerified> out(rests.size());
  if (!placing || !std::holds_alternative<PlacingSolved>(*placing)) return out;
  s.place.X_WO = std::get<PlacingSolved>(*placing).X_WO;
  const Eigen::Vector3d p = s.place.X_WO.translation();
  for (std::size_t k = 0; k < rests.size(); ++k) {
    const auto [slid, on_table] = rests[k];
    const Eigen::Vector3d rest =
        on_table ? Eigen::Vector3d(p.x(), p.y() + slid, 0.1 + 0.015)
                 : Eigen::Vector3d(0.75 - slid, p.y(), 0.015);  // fell off its near edge
    const core::Scene placed = BarScene(rest, true);
    hw::RaycastCamera camera{placed, hw::RaycastCameraConfig{}};
    const FrameSource frame = [&]() -> core::Expected<core::RgbdFrame> {
      return camera.Render(hw::CalcCameraPose(s.pose));
    };
    const auto e = answers.Answer(s, PerceptionRequest::kVerifyPlacement, frame);
    EXPECT_TRUE(e && std::holds_alternative<PlacementVerified>(*e));
    if (e && std::holds_alternative<PlacementVerified>(*e)) {
      out[k] = std::get<PlacementVerified>(*e);
    }
  }
  return out;
}

// The scenario suite's false failure (bar onto a high box, seed 8): the bar slid 15 cm along the
// box after the release and lay on it, and was called "not on the release surface" for being
// more than 12 cm from the placing pose. On the surface's outline it is on it; fallen in front of
// the table it is not.
TEST(TaskAnswers, ABarThatSlidAlongTheTableIsOnItOneFallenInFrontOfItIsNot) {
  const std::vector<PlacementVerified> e = VerifySlidBar({{0.2, true}, {0.15, false}});
  const PlacementVerified& slid = e[0];
  ASSERT_TRUE(slid.seen) << slid.message;
  EXPECT_TRUE(slid.on_surface) << slid.message;
  const PlacementVerified& fallen = e[1];
  ASSERT_TRUE(fallen.seen) << fallen.message;
  EXPECT_FALSE(fallen.on_surface) << fallen.message;
}

}  // namespace
}  // namespace youbot::engine

namespace youbot::engine {
namespace {

// A standing block held with a grasp from above that lets go on no side of a 27 cm table
// (RetryPlace sets it down): the set-down spot is on the floor, 0.5–0.9 m out from the table's
// nearest point, clear of the table and of what stands round it in the surface view (a grey box
// just where the first spot would be), and the whole robot reaches it from a stand whose chassis
// keeps off it; the look after the release sees it standing there, not fallen.
TEST(TaskAnswers, AnObjectIsSetDownOnFloorClearOfTheSurfaceAndOfWhatStandsRoundIt) {
  for (const bool box : {false, true}) {
    TaskConfig config;
    TaskAnswers answers(config, AnswerConfig{}, Filter("green"), Filter("blue"));
    TaskState s;
    const std::string block = R"({"id": "target", "shape": "box", "size": [0.03, 0.03, 0.07],
        "position": [0.9, 0, 0.035], "colour": "#22aa44", "mass": 0.05})";
    Views v(SceneOnTable(block, 0));
    v.Take(answers, s);
    const auto g = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
    ASSERT_TRUE(g && std::holds_alternative<GraspsSynthesised>(*g) && std::get<GraspsSynthesised>(*g).ok);
    s.grasp.X_WE = std::get<GraspsSynthesised>(*g).plan.X_WE;
    // Held (out of view); the table's near edge at x = 0.7, 1.3 m ahead of the robot, and the
    // grey box 0.75 m out from that edge towards it.
    auto table_at = [&](const std::string& objects) {
      auto scene = hw::ParseScene(R"({"robot": {"x": -0.6, "y": 0, "yaw": 0}, "objects": [)" + objects +
                                  R"({"id": "table", "shape": "box", "size": [0.4, 0.4, 0.27],
          "position": [0.9, 0, 0.135], "colour": "#2244cc", "fixed": true}]})");
      EXPECT_TRUE(scene.has_value()) << (scene ? "" : scene.error().message);
      return scene ? *scene : core::Scene{};
    };
    const std::string grey = R"({"id": "box", "shape": "box", "size": [0.12, 0.12, 0.12],
        "position": [-0.05, 0, 0.06], "colour": "#808080", "fixed": true}, )";
    const core::Scene table = table_at(box ? grey : "");
    s.pose = {-0.6, 0, 0};
    s.in_step = CircleState{};
    hw::RaycastCamera table_camera{table, hw::RaycastCameraConfig{}};
    const FrameSource table_frame = [&]() -> core::Expected<core::RgbdFrame> {
      return table_camera.Render(hw::CalcCameraPose(s.pose));
    };
    const auto seen = answers.Answer(s, PerceptionRequest::kAddSurfaceView, table_frame);
    ASSERT_TRUE(seen && std::get<TargetSighted>(*seen).found);
    s.setting_down = true;
    const auto placing = answers.Answer(s, PerceptionRequest::kSolvePlacing, nullptr);
    ASSERT_TRUE(placing && std::holds_alternative<PlacingSolved>(*placing));
    const auto& p = std::get<PlacingSolved>(*placing);
    ASSERT_TRUE(p.ok) << p.message;
    const Eigen::Vector3d spot = p.X_WO.translation();
    // Let go just above the floor (it was grasped standing on it).
    const double above = p.X_WE.translation().z() - s.grasp.X_WE.translation().z();
    EXPECT_GT(above, 0.0);
    EXPECT_LT(above, 0.012);
    const double from_table = std::max({0.7 - spot.x(), std::abs(spot.y()) - 0.2, spot.x() - 1.1});
    EXPECT_GT(from_table, 0.45) << spot.transpose();
    EXPECT_LT((spot.head<2>() - Eigen::Vector2d(0.7, 0)).norm(), 0.95) << spot.transpose();
    if (box) {
      EXPECT_GT((spot.head<2>() - Eigen::Vector2d(-0.05, 0)).norm(), 0.06 + 0.06 + 0.08) << spot.transpose();
    } else {
      EXPECT_LT((spot.head<2>() - Eigen::Vector2d(-0.05, 0)).norm(), 0.06) << spot.transpose();  // the first spot
    }
    s.place.X_WE = p.X_WE;
    s.place.X_WO = p.X_WO;
    const auto planned = answers.Answer(s, PerceptionRequest::kPlanPlace, nullptr);
    ASSERT_TRUE(planned && std::holds_alternative<PlaceMotionPlanned>(*planned));
    const auto& m = std::get<PlaceMotionPlanned>(*planned);
    ASSERT_TRUE(m.ok) << m.message;
    EXPECT_GT(std::hypot(m.plan.base.x - spot.x(), m.plan.base.y - spot.y()), 0.3);  // the chassis off the spot
    EXPECT_TRUE(IsFootprintClear(m.plan.base, m.plan.keepout, 0.0));
    // Let go there, standing: seen on the floor where it was put, not fallen.
    const std::string put = R"({"id": "target", "shape": "box", "size": [0.03, 0.03, 0.07], "position": [)" +
                            std::to_string(spot.x()) + ", " + std::to_string(spot.y()) +
                            R"(, 0.035], "colour": "#22aa44", "mass": 0.05}, )";
    const core::Scene after = table_at(put + (box ? grey : ""));
    hw::RaycastCamera camera{after, hw::RaycastCameraConfig{}};
    s.pose = {spot.x() - 0.75 * std::cos(0.3), spot.y() - 0.75 * std::sin(0.3), 0.3};
    const FrameSource frame = [&]() -> core::Expected<core::RgbdFrame> {
      return camera.Render(hw::CalcCameraPose(s.pose));
    };
    const auto e = answers.Answer(s, PerceptionRequest::kVerifyPlacement, frame);
    ASSERT_TRUE(e && std::holds_alternative<PlacementVerified>(*e));
    const auto& verified = std::get<PlacementVerified>(*e);
    EXPECT_TRUE(verified.seen && verified.on_surface) << verified.message;
    EXPECT_FALSE(verified.fell_over) << verified.message;
    EXPECT_LT((verified.p_WCentroid - spot).head<2>().norm(), 0.02);
  }
}

}  // namespace
}  // namespace youbot::engine

namespace youbot::engine {
namespace {

// Step 5 / the lookout of step 6 track the object 3.2 m from the task's origin, which now looks
// turned 0.05 rad about its own centre (the odometry's yaw drifted): the motion found turns about
// W's origin, so its translation is 16 cm while the object's centre moved by nothing. That is
// a good tracking, not a mismatch (it was refused for a translation over 10 cm).
TEST(TaskAnswers, TrackingAnObjectFarFromTheOriginThatTurnedInPlaceIsAccepted) {
  auto scene = hw::ParseScene(R"({"robot": {"x": 2.3, "y": 0.6, "yaw": 0}, "objects": [
      {"id": "target", "shape": "box", "size": [0.03, 0.055, 0.04], "position": [3.0, 1.0, 0.02],
       "rpy": [0, 0, 0.4], "colour": "#22aa44", "mass": 0.05}]})");
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  Views v(*scene);
  TaskAnswers answers(v.Config(), AnswerConfig{}, Filter("green"), Filter("blue"));
  TaskState s;
  v.Take(answers, s);
  const auto g = answers.Answer(s, PerceptionRequest::kSynthesiseGrasps, nullptr);
  ASSERT_TRUE(g && std::holds_alternative<GraspsSynthesised>(*g));
  const Eigen::Vector3d c = perception::CalcCentroid(answers.object_model().points);
  const Eigen::Isometry3d turn = Eigen::Translation3d(c) * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()) *
                                 Eigen::Translation3d(-c);
  const FrameSource frame = [&]() -> core::Expected<core::RgbdFrame> {
    core::RgbdFrame f = v.camera.Render(hw::CalcCameraPose(s.pose));
    f.X_WC = turn * f.X_WC;  // where the drifted odometry believes the camera is
    return f;
  };
  const auto e = answers.Answer(s, PerceptionRequest::kTrackObject, frame);
  ASSERT_TRUE(e && std::holds_alternative<ObjectTracked>(*e));
  const auto& t = std::get<ObjectTracked>(*e);
  ASSERT_TRUE(t.ok);
  EXPECT_GT(t.X_motion.translation().norm(), 0.1);
  EXPECT_LT((t.X_motion * c - c).norm(), 0.01);
  EXPECT_NEAR(Eigen::AngleAxisd(t.X_motion.linear()).angle(), 0.05, 0.02);
}

}  // namespace
}  // namespace youbot::engine
