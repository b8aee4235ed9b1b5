#include "youbot/engine/task/task_machine.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include <gtest/gtest.h>

#include "youbot/core/frames.hpp"
#include "youbot/engine/task/motion_planner.hpp"
#include "support/nav_worlds.hpp"

namespace youbot::engine {
namespace {

// A kinematic robot that follows the machine's set-points exactly (base twist integrated,
// arm positions reached at once), so each test drives the machine through whole steps.
class FakeRobot {
 public:
  FakeRobot() {
    state_.q = TaskConfig{}.camera_clear_q;
    state_.gripper_opening = 0.043;
  }
  core::RobotState& state() { return state_; }
  void Apply(const std::vector<core::RobotCommand>& commands) {
    for (const auto& c : commands) {
      if (c.has_base) twist_ = c.base;
      if (c.arm_mode == core::ArmMode::kPosition) state_.q = c.arm;
      if (c.has_gripper) {
        state_.gripper_opening = holdable_ && c.gripper_opening < 0.03 ? 0.03 : c.gripper_opening;
        state_.gripper_holding = holdable_ && c.gripper_opening < 0.03;
      }
    }
  }
  void Step(double dt) {
    if (stuck_) twist_ = core::BaseTwist{};  // pushed against something: the base stays put
    core::Pose2d p = state_.odometry;
    const double c = std::cos(p.yaw), s = std::sin(p.yaw);
    p.x += (c * twist_.vx - s * twist_.vy) * dt;
    p.y += (s * twist_.vx + c * twist_.vy) * dt;
    p.yaw += twist_.wz * dt;
    if (!blocked_ || !blocked_(state_.odometry, p)) state_.odometry = p;  // else: no motion
    state_.time += dt;
  }
  bool holdable_ = true;
  bool stuck_ = false;
  /// Moves (from, to) the chassis cannot make: it is against something.
  std::function<bool(const core::Pose2d&, const core::Pose2d&)> blocked_;

 private:
  core::RobotState state_;
  core::BaseTwist twist_;
};

// Runs the machine with the fake robot; `answer` replies to perception requests.
struct Harness {
  TaskConfig config;
  TaskState state;
  FakeRobot robot;
  std::vector<std::string> log;
  std::function<TaskEvent(PerceptionRequest, const TaskState&)> answer;

  void Feed(const TaskEvent& event) {
    auto t = Transition(state, event, config);
    ASSERT_TRUE(t.has_value()) << t.error().message;
    for (auto& m : t->messages) log.push_back(m);
    robot.Apply(t->commands);
    state = t->next;
    if (t->request != PerceptionRequest::kNone && answer) Feed(answer(t->request, state));
  }
  // Runs cycles until the step is reached, the task ends, or `seconds` pass.
  void RunUntil(int step, double seconds) {
    if (!state.started) Feed(TaskStarted{0.0, robot.state()});
    const double end = robot.state().time + seconds;
    while (robot.state().time < end && state.outcome == TaskOutcome::kRunning && StepNumber(state.step) < step) {
      robot.Step(0.02);
      CycleMeasured c;
      c.time = robot.state().time;
      c.state = robot.state();
      Feed(c);
    }
  }
};

TargetSighted Seen(const Eigen::Vector3d& p) {
  TargetSighted s;
  s.found = true;
  s.p_WCentroid = p;
  s.p_WNearest = p;
  s.points = 100;
  return s;
}

// A vertical grasp of an object at p_WO reachable from a base 0.45 m behind it.
GraspPlan VerticalGraspAt(const TaskConfig& config, const Eigen::Vector3d& p_WO) {
  GraspPlan g;
  g.X_WE.translation() = p_WO;
  Redundancy r;
  r.rho2 = 0.14;  // as chosen by synthesis for the demo cube
  r.rho4 = 0;
  core::Expected<WholeBodyConfiguration> c = core::MakeError(core::ErrorCode::kInternal, "none");
  for (double yaw : {1.5, -1.5, 3.0, 0.0}) {  // a closing direction joint 5 can realise
    g.X_WE.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                       Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())).toRotationMatrix();
    c = SolveWholeBodyIk(config.arm, g.X_WE, r);
    if (c) break;
  }
  g.X_WE_pregrasp = g.X_WE;
  g.X_WE_pregrasp.translation().z() += 0.08;
  EXPECT_TRUE(c.has_value()) << (c ? "" : c.error().message);
  g.base = c ? c->base : core::Pose2d{};
  g.redundancy = r;
  g.opening = 0.03;
  g.admissible = 10;
  g.feasible = 3;
  return g;
}

// Synthesis's answer: VerticalGraspAt the object.
GraspsSynthesised GraspFound(const TaskConfig& config, const Eigen::Vector3d& p_WO) {
  GraspsSynthesised g;
  g.ok = true;
  g.plan = VerticalGraspAt(config, p_WO);
  return g;
}

// The answers of a pick with nothing in the way: the object seen where it is, grasped
// vertically, not moved.
std::function<TaskEvent(PerceptionRequest, const TaskState&)> PickAnswers(const TaskConfig& config,
                                                                          const Eigen::Vector3d& p_WO) {
  return [&config, p_WO](PerceptionRequest r, const TaskState&) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) return GraspFound(config, p_WO);
    if (r == PerceptionRequest::kTrackObject) return ObjectTracked{};
    return Seen(p_WO);
  };
}

TEST(TaskMachine, StartsWithTheArmOutOfViewAndTheGripperOpen) {
  TaskConfig config;
  core::RobotState s;
  auto t = Transition(TaskState{}, TaskStarted{0.0, s}, config);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->next.step, TaskStep::kStart);
  bool arm = false, gripper = false;
  for (const auto& c : t->commands) {
    if (c.arm_mode == core::ArmMode::kPosition) arm = c.arm.isApprox(config.camera_clear_q);
    if (c.has_gripper) gripper = c.gripper_opening == config.gripper_max;
  }
  EXPECT_TRUE(arm);
  EXPECT_TRUE(gripper);
}

TEST(TaskMachine, RejectsEventsBeforeTheStartAndAfterTheEnd) {
  TaskConfig config;
  auto early = Transition(TaskState{}, CycleMeasured{}, config);
  ASSERT_FALSE(early);
  EXPECT_EQ(early.error().code, core::ErrorCode::kBusy);
  TaskState ended;
  ended.outcome = TaskOutcome::kSucceeded;
  auto late = Transition(ended, CancelRequested{}, config);
  ASSERT_FALSE(late);
  EXPECT_EQ(late.error().code, core::ErrorCode::kBusy);
  // An answer nobody asked for.
  TaskState running;
  running.started = true;
  auto unasked = Transition(running, Seen({1, 0, 0}), config);
  ASSERT_FALSE(unasked);
  EXPECT_EQ(unasked.error().code, core::ErrorCode::kBusy);
}

TEST(TaskMachine, FailsWithObjectNotFoundAfterAFullTurnWhenNotExploring) {
  Harness h;
  h.config.explore = false;
  h.answer = [](PerceptionRequest, const TaskState&) { return TaskEvent{TargetSighted{}}; };
  h.RunUntil(2, 30.0);
  EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(h.state.failure, ErrorCode::kObjectNotFound);
  EXPECT_EQ(h.state.step, TaskStep::kFindObject);
  EXPECT_GT(std::get<SearchState>(h.state.in_step).searched, 2 * M_PI);
  EXPECT_EQ(h.state.search.looked_from.size(), 1u);
}

// Nothing is ever seen: the robot turns, drives to vantage points on the spiral and turns
// there, and gives up within its bounds, saying where it looked.
TEST(TaskMachine, ExploresVantagePointsWithinItsBoundsBeforeObjectNotFound) {
  Harness h;
  h.answer = [](PerceptionRequest, const TaskState&) { return TaskEvent{TargetSighted{}}; };
  h.RunUntil(2, 1200.0);
  ASSERT_EQ(h.state.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(h.state.failure, ErrorCode::kObjectNotFound);
  const SearchRecord& r = h.state.search;
  EXPECT_GE(r.looked_from.size(), 3u);  // the start and at least two vantage points
  EXPECT_LE(static_cast<int>(r.vantages.size()), h.config.explore_vantages);
  EXPECT_LE(r.explore_distance, h.config.explore_distance + 0.5);
  EXPECT_LE(r.explore_seconds, h.config.explore_seconds + 1.0);
  for (const core::Pose2d& v : r.vantages) {
    EXPECT_LE(std::hypot(v.x, v.y), h.config.explore_radius_max + 1e-9);
  }
  // It turned where it went: each later full turn was made at a vantage point it was sent to.
  for (std::size_t i = 1; i < r.looked_from.size(); ++i) {
    double nearest = 1e9;
    for (const core::Pose2d& v : r.vantages) {
      nearest = std::min(nearest, std::hypot(v.x - r.looked_from[i].x, v.y - r.looked_from[i].y));
    }
    EXPECT_LT(nearest, 0.1) << "turn " << i;
  }
  EXPECT_NE(h.state.message.find("vantage"), std::string::npos) << h.state.message;
}

// The first two vantage points cannot be reached (the base pushes against something and
// stays put until each one's time is up): they are given up, not counted as visited, never
// chosen again, and the robot still looks from as many vantage points as its bound allows.
TEST(TaskMachine, VantagePointsGivenUpDoNotCountAsVisited) {
  Harness h;
  h.config.explore_seconds = 2000;  // the count of vantage points is the bound that acts
  h.config.explore_distance = 200;
  h.answer = [&h](PerceptionRequest, const TaskState& s) -> TaskEvent {
    const auto* search = std::get_if<SearchState>(&s.in_step);
    h.robot.stuck_ = search && search->phase == SearchPhase::kExplore && s.search.given_up.size() < 2;
    return TargetSighted{};
  };
  h.RunUntil(2, 3000.0);
  ASSERT_EQ(h.state.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(h.state.failure, ErrorCode::kObjectNotFound);
  const SearchRecord& r = h.state.search;
  EXPECT_EQ(r.given_up.size(), 2u);
  EXPECT_EQ(static_cast<int>(r.vantages.size()), h.config.explore_vantages);
  EXPECT_EQ(static_cast<int>(r.looked_from.size()), 1 + h.config.explore_vantages);  // a turn at each
  for (const core::Pose2d& g : r.given_up) {
    for (const core::Pose2d& v : r.vantages) EXPECT_GE(std::hypot(g.x - v.x, g.y - v.y), 0.7);
  }
  EXPECT_NE(h.state.message.find("every vantage point visited"), std::string::npos) << h.state.message;
  EXPECT_NE(h.state.message.find("2 more given up"), std::string::npos) << h.state.message;
}

// An object the camera sees only from within 1.5 m (far beyond where the floor leaves the
// view): found from a vantage point, then approached.
TEST(TaskMachine, FindsAnObjectSeenOnlyFromAVantagePoint) {
  Harness h;
  const Eigen::Vector3d p_WO(2.6, 1.2, 0.015);
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    const double d = std::hypot(p_WO.x() - s.pose.x, p_WO.y() - s.pose.y);
    const double bearing = std::atan2(p_WO.y() - s.pose.y, p_WO.x() - s.pose.x);
    if (r == PerceptionRequest::kLookForObject &&
        (d > 1.5 || std::abs(std::remainder(bearing - s.pose.yaw, 2 * M_PI)) > 0.4)) {
      return TargetSighted{};
    }
    return Seen(p_WO);
  };
  h.RunUntil(3, 600.0);
  ASSERT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
  EXPECT_EQ(h.state.step, TaskStep::kCircleObject);
  EXPECT_GE(h.state.search.vantages.size(), 1u);
  EXPECT_GT(h.state.search.explore_distance, 0.5);
}

// The surface, seen while the robot looked for the object, is where step 7 looks first: it
// turns to it and finds it without another full turn.
TEST(TaskMachine, LooksFirstWhereTheSurfaceWasSeenWhileFindingTheObject) {
  Harness h;
  // The turn of step 1 (counter-clockwise from yaw 0) passes the surface before the object.
  const Eigen::Vector3d p_WO(-0.5, 0.87, 0.033);
  const Eigen::Vector3d p_WS(0.8, 1.4, 0.1);
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) return GraspFound(h.config, p_WO);
    if (r == PerceptionRequest::kTrackObject) return ObjectTracked{};
    const double bearing = std::atan2(p_WS.y() - s.pose.y, p_WS.x() - s.pose.x);
    const bool facing_surface = std::abs(std::remainder(bearing - s.pose.yaw, 2 * M_PI)) < 0.3;
    if (r == PerceptionRequest::kLookForSurface) return facing_surface ? Seen(p_WS) : TargetSighted{};
    const double to_object = std::atan2(p_WO.y() - s.pose.y, p_WO.x() - s.pose.x);
    TargetSighted t = Seen(p_WO);
    if (r == PerceptionRequest::kLookForObject) {
      t.found = std::abs(std::remainder(to_object - s.pose.yaw, 2 * M_PI)) < 0.3;
      if (facing_surface) t.other = TargetSighted::Other{p_WS, p_WS, 500};
    }
    return t;
  };
  h.RunUntil(8, 400.0);
  ASSERT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
  EXPECT_EQ(h.state.step, TaskStep::kApproachReleaseSurface);
  EXPECT_EQ(h.state.search.recalls, 1);
  EXPECT_EQ(h.state.search.recalled_found, 1);
  EXPECT_TRUE(h.state.search.looked_from.empty());  // no full turn in step 7 (nor in step 1)
  EXPECT_LT(h.state.step_seconds[7], 6.0);
  ASSERT_FALSE(h.state.memory.empty());
}

TEST(TaskMachine, TurnsUntilTheObjectIsSeenThenApproachesToTheStandoff) {
  Harness h;
  const Eigen::Vector3d p_WO(0.0, 2.0, 0.015);  // to the left: found after a quarter turn
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    if (r == PerceptionRequest::kLookForObject) {
      const double bearing = std::atan2(p_WO.y() - s.pose.y, p_WO.x() - s.pose.x);
      if (std::abs(std::remainder(bearing - s.pose.yaw, 2 * M_PI)) < 0.4) return Seen(p_WO);
      return TargetSighted{};
    }
    return Seen(p_WO);
  };
  h.RunUntil(3, 60.0);
  ASSERT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
  EXPECT_EQ(h.state.step, TaskStep::kCircleObject);
  const core::Pose2d& p = h.robot.state().odometry;
  EXPECT_NEAR(std::hypot(p.x - p_WO.x(), p.y - p_WO.y()), h.config.object_standoff, 0.06);
  EXPECT_GT(h.state.step_seconds[1], 0.5);  // it turned
}

TEST(TaskMachine, ViewsAgainThenFailsWithNoGraspWhenSynthesisFindsNone) {
  Harness h;
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.015);
  h.answer = [&](PerceptionRequest r, const TaskState&) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) {
      GraspsSynthesised g;
      g.reason = ErrorCode::kNoGraspFound;
      g.message = "no candidates";
      return g;
    }
    return Seen(p_WO);
  };
  h.RunUntil(5, 300.0);
  EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(h.state.failure, ErrorCode::kNoGraspFound);
  EXPECT_EQ(h.state.attempt, h.config.max_grasp_attempts - 1);  // viewed again, then gave up
  EXPECT_EQ(h.state.step, TaskStep::kGraspSynthesis);
}

// Step 3 with the circle blocked after two views (the base cannot reach the third view pose):
// after view_timeout each further view pose is skipped and the machine goes on to grasp
// synthesis with the views it has, rather than failing the task.
TEST(TaskMachine, SkipsAnUnreachableViewPoseWhenTwoViewsAreInHand) {
  Harness h;
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.015);
  int views = 0;
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) {
      GraspsSynthesised g;
      g.reason = ErrorCode::kNoGraspFound;
      return g;
    }
    if (r == PerceptionRequest::kAddObjectView) {
      ++views;
      if (std::get<CircleState>(s.in_step).view == 1) h.robot.stuck_ = true;
    }
    return Seen(p_WO);
  };
  h.RunUntil(4, 200.0);
  ASSERT_EQ(h.state.step, TaskStep::kGraspSynthesis) << (h.log.empty() ? "" : h.log.back());
  EXPECT_EQ(h.state.outcome, TaskOutcome::kRunning);
  EXPECT_EQ(views, 2);  // views 3 and 4 skipped
  // Each skipped after view_timeout, not at once and not after the motion timeout.
  const double circling = h.state.step_seconds[StepNumber(TaskStep::kCircleObject)];
  EXPECT_GT(circling, 2 * h.config.view_timeout);
  EXPECT_LT(circling, 2 * h.config.view_timeout + 15.0);
}

// An obstacle seen in the first view stands where the second view pose would put the chassis:
// the views go round the other way instead of pushing into it.
TEST(TaskMachine, CirclesTheOtherWayWhenAViewPoseIsBlocked) {
  Harness h;
  Eigen::Vector2d blocked_at = Eigen::Vector2d::Zero();
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.015);
  std::vector<Eigen::Vector2d> visited;
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) return GraspsSynthesised{};
    TargetSighted seen = Seen(p_WO);
    if (r == PerceptionRequest::kAddObjectView) {
      visited.emplace_back(s.pose.x, s.pose.y);
      // A table on the robot's right-hand side of the object, where view pose 2 would be.
      const Eigen::Vector2d away = (Eigen::Vector2d(s.pose.x, s.pose.y) - p_WO.head<2>()).normalized();
      const Eigen::Vector2d right(away.y(), -away.x());
      const Eigen::Vector2d centre = p_WO.head<2>() - 0.7 * right;
      seen.obstacles.resize(2, 0);
      if (visited.size() == 1) {
        seen.obstacles.resize(2, 49);
        for (int i = 0; i < 49; ++i) seen.obstacles.col(i) = centre + 0.05 * Eigen::Vector2d(i % 7 - 3, i / 7 - 3);
        blocked_at = centre;
      }
    }
    return seen;
  };
  h.RunUntil(4, 300.0);
  ASSERT_EQ(h.state.step, TaskStep::kGraspSynthesis) << (h.log.empty() ? "" : h.log.back());
  ASSERT_GE(visited.size(), 3u);
  // The views go clockwise round the object (the default is counter-clockwise).
  const auto bearing = [&](const Eigen::Vector2d& p) { return std::atan2(p.y() - p_WO.y(), p.x() - p_WO.x()); };
  EXPECT_LT(core::WrapAngle(bearing(visited[1]) - bearing(visited[0])), -0.5);
  for (const Eigen::Vector2d& p : visited) EXPECT_GT((p - blocked_at).norm(), 0.3) << p.transpose();
}

// A skipped view pose puts the next one opposite the robot: the base goes round the circle (or
// stops circling), never straight across, which runs over the object.
TEST(TaskMachine, NeverDrivesAcrossTheCircleOfViewPoses) {
  Harness h;
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.015);
  int views = 0;
  h.answer = [&](PerceptionRequest r, const TaskState&) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) return GraspsSynthesised{};
    TargetSighted seen = Seen(p_WO);
    if (r == PerceptionRequest::kAddObjectView && ++views == 2) {
      // Seen from view pose 2: an obstacle at view pose 3, opposite where the robot arrived.
      const Eigen::Vector2d arrival(1.0 - h.config.object_standoff, 0.0);  // from the origin
      const Eigen::Vector2d centre = p_WO.head<2>() + 0.7 * (p_WO.head<2>() - arrival).normalized();
      seen.obstacles.resize(2, 49);
      for (int i = 0; i < 49; ++i) seen.obstacles.col(i) = centre + 0.05 * Eigen::Vector2d(i % 7 - 3, i / 7 - 3);
    }
    return seen;
  };
  h.RunUntil(3, 60.0);
  ASSERT_EQ(h.state.step, TaskStep::kCircleObject);
  double closest = 1e9;
  while (h.state.step == TaskStep::kCircleObject && h.robot.state().time < 200 && h.state.outcome == TaskOutcome::kRunning) {
    h.RunUntil(4, 0.02);
    const core::Pose2d& p = h.robot.state().odometry;
    closest = std::min(closest, std::hypot(p.x - p_WO.x(), p.y - p_WO.y()));
  }
  EXPECT_EQ(views, 2) << "view pose 3 skipped, view pose 4 not reached across";
  EXPECT_NE(h.state.step, TaskStep::kCircleObject) << "circling ended";
  EXPECT_GT(closest, 0.45) << "the base came close to the object";
}

TEST(TaskMachine, RetriesAnEmptyGraspAndGivesUpWithGraspFailed) {
  Harness h;
  h.robot.holdable_ = false;  // the fingers always close on nothing
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.033);
  int syntheses = 0;
  h.answer = [&](PerceptionRequest r, const TaskState&) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) {
      ++syntheses;
      return GraspFound(h.config, p_WO);
    }
    if (r == PerceptionRequest::kTrackObject) return ObjectTracked{};
    return Seen(p_WO);
  };
  h.RunUntil(7, 400.0);
  EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed) << h.state.message;
  EXPECT_EQ(h.state.failure, ErrorCode::kGraspFailed);
  EXPECT_EQ(h.state.attempt, h.config.max_grasp_attempts);
  EXPECT_EQ(syntheses, h.config.max_grasp_attempts);  // re-synthesised before every retry
}

// A back-off the arm cannot finish (here: 0.6 m straight up from the floor with the base
// standing) folds the open gripper from where it stopped and the retries go on; before, the
// first such back-off failed the task as unreachable.
TEST(TaskMachine, FoldsFromWhereABackOffStopsAndRetriesTheGrasp) {
  Harness h;
  h.robot.holdable_ = false;
  h.config.lift_height = 0.6;
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.033);
  h.answer = PickAnswers(h.config, p_WO);
  h.RunUntil(7, 400.0);
  EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed) << h.state.message;
  EXPECT_EQ(h.state.failure, ErrorCode::kGraspFailed) << h.state.message;
  EXPECT_EQ(h.state.attempt, h.config.max_grasp_attempts);  // not unreachable at the first
}

TEST(TaskMachine, GraspsLiftsAndGoesOnToFindTheReleaseSurface) {
  Harness h;
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.033);
  h.config.grasp_lookout = 0.75;
  std::vector<TaskStep> tracked_in;
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) return GraspFound(h.config, p_WO);
    if (r == PerceptionRequest::kTrackObject) {
      tracked_in.push_back(s.step);
      ObjectTracked t;
      t.ok = true;  // the object moved 1 cm (step 5), then the odometry drifted 5 mm (lookout)
      t.X_motion.translation() = Eigen::Vector3d(tracked_in.size() == 1 ? 0.01 : 0.005, 0, 0);
      return t;
    }
    return Seen(p_WO);
  };
  h.RunUntil(7, 200.0);
  ASSERT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
  EXPECT_EQ(h.state.step, TaskStep::kFindReleaseSurface);
  EXPECT_EQ(h.state.attempt, 0);
  // Tracked in step 5, and again in step 6 from a lookout short of the stand (the base drove
  // there from the view pose): both corrections.
  EXPECT_EQ(tracked_in, (std::vector<TaskStep>{TaskStep::kPlanGrasp, TaskStep::kGrasp}));
  EXPECT_NEAR(h.state.grasp.X_WE.translation().x(), 1.015, 1e-9);
  EXPECT_TRUE(h.robot.state().gripper_holding);
  EXPECT_GT(h.state.base_travel, 0.3);
}

// The object slips out of the fingers on the way to the release surface: the task notices
// within drop_confirm, forgets where the object was, looks for it again (step 1) and grasps
// it where it fell, as a grasp attempt; the last allowed attempt fails with the reason.
// Before, it drove on, lowered an empty gripper onto the surface and looked there for it.
TEST(TaskMachine, AnObjectDroppedWhileCarryingIsLookedForAgainAndGraspedWhereItFell) {
  Harness h;
  Eigen::Vector3d p_WO(1.0, 0.0, 0.033);
  h.answer = [&](PerceptionRequest r, const TaskState&) -> TaskEvent {
    if (r == PerceptionRequest::kSynthesiseGrasps) return GraspFound(h.config, p_WO);
    if (r == PerceptionRequest::kTrackObject) return ObjectTracked{};
    return Seen(p_WO);
  };
  h.RunUntil(8, 200.0);
  ASSERT_EQ(h.state.step, TaskStep::kApproachReleaseSurface) << h.state.message;
  ASSERT_TRUE(h.robot.state().gripper_holding);
  // It falls: the fingers close to their stop, on nothing.
  h.robot.state().gripper_holding = false;
  h.robot.state().gripper_opening = h.config.gripper_min;
  p_WO = Eigen::Vector3d(h.robot.state().odometry.x + 0.5, h.robot.state().odometry.y - 0.3, 0.033);
  const double dropped_at = h.robot.state().time;
  for (int cycle = 0; cycle < 250 && h.state.step != TaskStep::kFindObject &&
                     h.state.outcome == TaskOutcome::kRunning; ++cycle) {
    h.RunUntil(13, 0.02);
  }
  ASSERT_EQ(h.state.step, TaskStep::kFindObject) << h.state.message;
  EXPECT_LE(h.robot.state().time - dropped_at, h.config.drop_confirm + 0.05);
  EXPECT_EQ(h.state.attempt, 1);
  EXPECT_FALSE(h.state.target_known);
  for (const RememberedSighting& m : h.state.memory) EXPECT_TRUE(m.surface);  // the old spot forgotten
  EXPECT_TRUE(std::any_of(h.log.begin(), h.log.end(), [](const std::string& m) {
    return m.find("slipped out of the gripper while carrying") != std::string::npos;
  }));
  // Found and grasped again where it fell, then carried on.
  h.RunUntil(7, 300.0);
  ASSERT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
  EXPECT_EQ(h.state.step, TaskStep::kFindReleaseSurface);
  EXPECT_TRUE(h.robot.state().gripper_holding);
  EXPECT_NEAR(h.state.grasp.X_WE.translation().x(), p_WO.x(), 1e-9);
  EXPECT_NEAR(h.state.grasp.X_WE.translation().y(), p_WO.y(), 1e-9);

  // Dropped again with no attempt left: grasp_failed, saying so.
  h.state.attempt = h.config.max_grasp_attempts - 1;
  h.RunUntil(8, 200.0);
  h.robot.state().gripper_holding = false;
  h.RunUntil(13, 5.0);
  EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(h.state.failure, ErrorCode::kGraspFailed);
  EXPECT_NE(h.state.message.find("slipped out of the gripper while carrying"), std::string::npos)
      << h.state.message;
}

// From a view pose on the far side of the object the base goes round it to the grasp stand,
// never nearer than stand_pass_clearance (straight, it drove the chassis through the object).
TEST(TaskMachine, GoesRoundTheObjectToAGraspStandOnTheFarSide) {
  Harness h;
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.033);
  h.answer = PickAnswers(h.config, p_WO);
  h.RunUntil(6, 200.0);
  ASSERT_EQ(h.state.step, TaskStep::kGrasp);
  const core::Pose2d stand = h.state.grasp.base;
  // Opposite the stand, 0.7 m from the object, facing it.
  const Eigen::Vector2d away = (p_WO.head<2>() - Eigen::Vector2d(stand.x, stand.y)).normalized();
  const Eigen::Vector2d start = p_WO.head<2>() + 0.7 * away + 0.03 * Eigen::Vector2d(-away.y(), away.x());
  h.robot.state().odometry = {start.x(), start.y(), std::atan2(-away.y(), -away.x())};
  double nearest = 1e9;
  const auto grasp_phase = [&h] {
    const auto* g = std::get_if<GraspState>(&h.state.in_step);
    return g ? g->phase : GraspPhase::kToStand;
  };
  while (h.state.outcome == TaskOutcome::kRunning && h.state.step == TaskStep::kGrasp &&
         grasp_phase() == GraspPhase::kToStand &&
         h.robot.state().time < 300) {
    h.RunUntil(7, 0.02);
    const core::Pose2d& p = h.robot.state().odometry;
    nearest = std::min(nearest, std::hypot(p.x - p_WO.x(), p.y - p_WO.y()));
  }
  EXPECT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
  EXPECT_NE(grasp_phase(), GraspPhase::kToStand);  // arrived at the stand
  EXPECT_GE(nearest, std::min(h.config.stand_pass_clearance,
                              0.9 * std::hypot(stand.x - p_WO.x(), stand.y - p_WO.y())) - 0.02);
}

// The base blocked on its way to the grasp stand (here: it cannot move at all): within
// base_stuck_time + a little it grasps from where it stands when the arm reaches the grasp
// from there, and fails with a clear message when it does not, instead of waiting out the
// motion timeout.
TEST(TaskMachine, GraspsFromWhereTheBaseIsBlockedWhenTheArmReaches) {
  for (const bool near : {true, false}) {
    Harness h;
    const Eigen::Vector3d p_WO(1.0, 0.0, 0.033);
    h.answer = PickAnswers(h.config, p_WO);
    h.RunUntil(6, 200.0);
    ASSERT_EQ(h.state.step, TaskStep::kGrasp);
    if (near) {  // 1.5 cm and 0.3 rad short of the stand: it could not turn beside something
      core::Pose2d stand = h.state.grasp.base;
      stand.x -= 0.015;
      stand.yaw += 0.3;
      h.robot.state().odometry = stand;
    }
    h.robot.stuck_ = true;
    const double t0 = h.robot.state().time;
    const core::Pose2d blocked_at = h.robot.state().odometry;
    h.RunUntil(7, 20.0);
    if (near) {  // grasped and lifted from where the base stood
      EXPECT_EQ(h.state.step, TaskStep::kFindReleaseSurface) << h.state.message;
      EXPECT_TRUE(h.robot.state().gripper_holding);
      EXPECT_NEAR(std::hypot(h.robot.state().odometry.x - blocked_at.x, h.robot.state().odometry.y - blocked_at.y), 0, 1e-9);
    } else {  // out of reach: it backs out grasp_unsticks times (not moving either), then fails
      EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
      EXPECT_EQ(h.state.failure, ErrorCode::kUnreachable) << h.state.message;
      EXPECT_NE(h.state.message.find("backed out and came in again 2 times"), std::string::npos)
          << h.state.message;
      EXPECT_FALSE(h.robot.state().gripper_holding);
      EXPECT_LT(h.robot.state().time - t0,
                (1 + 2 * h.config.grasp_unsticks) * h.config.base_stuck_time + 1.0);
    }
  }
}

// Beside the stand the chassis cannot turn: its corner meets what the object stands on (every
// move into a pose within 0.15 m of the stand turned more than 0.3 rad from it is blocked, but
// for moves away from the stand). The base stopped there 0.1 m and 1 rad off, out of the arm's
// reach, as in held-out scene 8029 (0.099 m, 0.86 rad). It backs out, turns clear, comes in again turned and grasps; with no back-out
// (grasp_unsticks 0) the task fails unreachable there.
TEST(TaskMachine, BlockedTurningBesideTheStandBacksOutTurnsAndComesInAgain) {
  for (const int unsticks : {2, 0}) {
    Harness h;
    h.config.grasp_unsticks = unsticks;
    const Eigen::Vector3d p_WO(1.0, 0.0, 0.033);
    h.answer = PickAnswers(h.config, p_WO);
    h.RunUntil(6, 200.0);
    ASSERT_EQ(h.state.step, TaskStep::kGrasp);
    const core::Pose2d stand = h.state.grasp.base;
    const Eigen::Vector2d out = (Eigen::Vector2d(stand.x, stand.y) - p_WO.head<2>()).normalized();
    h.robot.state().odometry = {stand.x + 0.1 * out.x(), stand.y + 0.1 * out.y(), stand.yaw + 1.0};
    // Near the stand turned: a move that is not away from the stand is blocked.
    h.robot.blocked_ = [stand](const core::Pose2d& from, const core::Pose2d& to) {
      const double r_from = std::hypot(from.x - stand.x, from.y - stand.y);
      const double r_to = std::hypot(to.x - stand.x, to.y - stand.y);
      return r_to < 0.15 && std::abs(core::WrapAngle(to.yaw - stand.yaw)) > 0.3 && r_to <= r_from;
    };
    ASSERT_FALSE(SolveArmSetpoint(h.config.arm, h.robot.state().odometry, h.state.grasp.X_WE,
                                  h.config.segment_limit_margin));  // out of reach from there
    h.RunUntil(7, 60.0);
    if (unsticks > 0) {
      EXPECT_EQ(h.state.step, TaskStep::kFindReleaseSurface) << h.state.message;
      EXPECT_TRUE(h.robot.state().gripper_holding);
      EXPECT_TRUE(std::any_of(h.log.begin(), h.log.end(), [](const std::string& m) {
        return m.find("backing out") != std::string::npos;
      }));
    } else {
      EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
      EXPECT_EQ(h.state.failure, ErrorCode::kUnreachable) << h.state.message;
    }
  }
}

// Step 11's plan finds no stand (or step 12 cannot come down): holding the object, the robot
// approaches the surface again from another side, views and plans there; after
// max_place_attempts it fails with unreachable (here with no set-down, below).
TEST(TaskMachine, ApproachesTheSurfaceFromAnotherSideWhenThePlaceIsUnreachable) {
  Harness h;
  h.config.max_setdowns = 0;
  const Eigen::Vector3d p_WO(1.0, 0.0, 0.033), p_WS(0.0, 1.6, 0.12);
  std::vector<core::Pose2d> planned_from;
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    switch (r) {
      case PerceptionRequest::kSynthesiseGrasps: return GraspFound(h.config, p_WO);
      case PerceptionRequest::kTrackObject: return ObjectTracked{};
      case PerceptionRequest::kLookForSurface:
      case PerceptionRequest::kAddSurfaceView: return Seen(p_WS);
      case PerceptionRequest::kSolvePlacing: {
        PlacingSolved p;
        p.ok = true;
        p.X_WE.translation() = p_WS + Eigen::Vector3d(0, 0, 0.05);
        p.X_WO.translation() = p_WS + Eigen::Vector3d(0, 0, 0.02);
        return p;
      }
      case PerceptionRequest::kPlanPlace: {
        planned_from.push_back(s.pose);
        PlaceMotionPlanned m;
        m.message = "no whole-robot configuration reaches the TCP pose";
        return m;
      }
      default: return Seen(p_WO);
    }
  };
  h.RunUntil(13, 600.0);
  EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(h.state.failure, ErrorCode::kUnreachable);
  EXPECT_EQ(h.state.place_attempt, h.config.max_place_attempts) << h.state.message;
  ASSERT_EQ(planned_from.size(), 3u);  // the surface approached twice again, a plan from each
  // Each plan from another stand: bearings round the surface at least 0.5 rad apart.
  std::vector<double> bearing;
  for (const core::Pose2d& p : planned_from) bearing.push_back(std::atan2(p.y - p_WS.y(), p.x - p_WS.x()));
  for (std::size_t i = 0; i < bearing.size(); ++i) {
    for (std::size_t j = i + 1; j < bearing.size(); ++j) {
      EXPECT_GT(std::abs(core::WrapAngle(bearing[i] - bearing[j])), 0.5) << i << " " << j;
    }
  }
  EXPECT_TRUE(h.robot.state().gripper_holding);  // never let go off the surface
}

// No side of the surface lets go of the object with the grasp it holds (a grasp from above of a
// tall object, a 27 cm table): after max_place_attempts the object is set down on the floor
// (steps 10–12 with the floor as the surface), grasped again there (steps 2–6, attempts counted
// afresh) and placed on the surface with that grasp — once: a second grasp that cannot let go
// either fails the task, holding on to the object.
TEST(TaskMachine, AnObjectNoPlaceLetsGoOfIsSetDownOnTheFloorAndGraspedAgain) {
  for (const bool second_fits : {true, false}) {
    Harness h;
    const Eigen::Vector3d p_WO(1.0, 0.0, 0.033), p_WS(0.0, 1.6, 0.12);
    Eigen::Vector3d object_at = p_WO;  // where the object is seen
    std::vector<Eigen::Vector3d> grasped_at;
    int setdown_plans = 0;
    // A place reachable from a base behind it, the object 2 cm above the TCP's release height.
    const auto plan_at = [&h](const Eigen::Vector3d& p_WE) {
      const GraspPlan g = VerticalGraspAt(h.config, p_WE);
      PlaceMotionPlanned m;
      m.ok = true;
      m.plan.X_WE = g.X_WE;
      m.plan.X_WE_preplace = g.X_WE_pregrasp;
      m.plan.base = g.base;
      m.plan.preplace_base = g.base;
      return m;
    };
    h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
      switch (r) {
        case PerceptionRequest::kSynthesiseGrasps:
          grasped_at.push_back(object_at);
          return GraspFound(h.config, object_at);
        case PerceptionRequest::kTrackObject: return ObjectTracked{};
        case PerceptionRequest::kLookForSurface:
        case PerceptionRequest::kAddSurfaceView: return Seen(p_WS);
        case PerceptionRequest::kSolvePlacing: {
          // The floor 0.6 m out from the surface towards the robot, or the surface.
          const Eigen::Vector2d out = (Eigen::Vector2d(s.pose.x, s.pose.y) - p_WS.head<2>()).normalized();
          const Eigen::Vector3d at = s.setting_down ? Eigen::Vector3d(p_WS.x() + 0.6 * out.x(), p_WS.y() + 0.6 * out.y(), 0.0)
                                                    : p_WS;
          PlacingSolved p;
          p.ok = true;
          p.X_WE.translation() = at + Eigen::Vector3d(0, 0, 0.033);
          p.X_WO.translation() = at + Eigen::Vector3d(0, 0, 0.02);
          return p;
        }
        case PerceptionRequest::kPlanPlace:
          if (s.setting_down) {
            ++setdown_plans;
            return plan_at(s.place.X_WE.translation());
          }
          if (s.setdowns > 0 && second_fits) return plan_at(s.place.X_WE.translation());
          {
            PlaceMotionPlanned m;
            m.message = "no whole-robot configuration reaches the TCP pose";
            return m;
          }
        case PerceptionRequest::kVerifyPlacement: {
          PlacementVerified v;
          v.seen = v.on_surface = true;
          v.p_WCentroid = s.place.X_WO.translation();
          v.message = "seen";
          if (s.setting_down) object_at = Eigen::Vector3d(v.p_WCentroid.x(), v.p_WCentroid.y(), 0.033);
          return v;
        }
        default: return Seen(object_at);
      }
    };
    h.RunUntil(13, 1500.0);
    EXPECT_EQ(h.state.setdowns, 1);
    EXPECT_EQ(setdown_plans, 1);
    ASSERT_EQ(grasped_at.size(), 2u) << h.state.message;  // the object synthesised again where it was set down
    EXPECT_GT((grasped_at[1] - grasped_at[0]).head<2>().norm(), 0.5);
    EXPECT_NEAR((grasped_at[1].head<2>() - p_WS.head<2>()).norm(), 0.6, 1e-6);
    const bool said = std::any_of(h.log.begin(), h.log.end(), [](const std::string& m) {
      return m.find("setting the object down on the floor") != std::string::npos;
    });
    EXPECT_TRUE(said);
    if (second_fits) {
      EXPECT_EQ(h.state.outcome, TaskOutcome::kSucceeded) << h.state.message;
      EXPECT_FALSE(h.robot.state().gripper_holding);
    } else {
      EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
      EXPECT_EQ(h.state.failure, ErrorCode::kUnreachable) << h.state.message;
      EXPECT_TRUE(h.robot.state().gripper_holding);  // the second time it is not let go off the surface
      EXPECT_EQ(h.state.place_attempt, h.config.max_place_attempts);
    }
  }
}

// In along the approach at full stretch, where the base stopped a few mm off its stand: the last
// poses of the segment ask joint 4 for 4 mrad past its range (held-out scenes 6053, 6093 under a
// board: "arm IK on the segment: joint 4 would be at q = 3.4305 rad, outside [0.0241, 3.4272]").
// The joint is held at its limit, the TCP within segment_limit_slack of the segment, and the
// gripper closes; 0.05 rad past, a whole cm off, it is not: nothing held yet, the attempt is
// given up (backed off, to view and plan again), and on the last attempt the task fails
// unreachable.
TEST(TaskMachine, AJointAFewMradPastItsLimitAlongTheSegmentIsHeldThere) {
  for (const auto [past, attempt] : {std::pair{0.004, 0}, std::pair{0.05, 0}, std::pair{0.05, 2}}) {
    Harness h;
    h.state.attempt = attempt;
    const TaskConfig& c = h.config;
    core::ArmVector q_beyond;
    q_beyond << 2.9, 1.2, -2.0, 0.0, 2.9;
    q_beyond[3] = c.arm.q_max[3] + past;
    const core::Pose2d base{0, 0, 0};
    const Eigen::Isometry3d X_WE = CalcTcpPose(c.arm, base, q_beyond);
    ASSERT_FALSE(SolveArmSetpoint(c.arm, base, X_WE, c.segment_limit_margin)) << "reachable within the limits";
    h.state.started = true;
    h.state.step = TaskStep::kGrasp;
    GraspState g;
    g.phase = GraspPhase::kToPregrasp;
    h.state.in_step = g;
    h.state.grasp.base = base;
    h.state.grasp.X_WE = X_WE;
    core::ArmVector q_within = q_beyond;  // the segment starts where joint 4 is well inside
    q_within[3] = c.arm.q_max[3] - 0.05;
    h.state.grasp.X_WE_pregrasp = CalcTcpPose(c.arm, base, q_within);
    auto q_pre = SolveArmSetpoint(c.arm, base, h.state.grasp.X_WE_pregrasp, c.segment_limit_margin);
    ASSERT_TRUE(q_pre) << q_pre.error().message;
    h.robot.state().odometry = base;
    h.robot.state().q = *q_pre;
    h.state.q = h.state.q_target = *q_pre;
    h.state.pose = base;
    const auto phase = [&h] {
      const auto* s = std::get_if<GraspState>(&h.state.in_step);
      return s ? s->phase : GraspPhase::kToStand;
    };
    while (h.state.outcome == TaskOutcome::kRunning && h.state.step == TaskStep::kGrasp &&
           (phase() == GraspPhase::kToPregrasp || phase() == GraspPhase::kCloseIn) &&
           h.robot.state().time < 20) {
      h.RunUntil(7, 0.02);
    }
    if (past < 0.01) {
      EXPECT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
      EXPECT_EQ(phase(), GraspPhase::kClosing);
      EXPECT_NEAR(h.robot.state().q[3], c.arm.q_max[3] - c.segment_limit_margin, 1e-9);
      EXPECT_LE((CalcTcpPose(c.arm, base, h.robot.state().q).translation() - X_WE.translation()).norm(),
                c.segment_limit_slack);
    } else if (attempt + 1 < c.max_grasp_attempts) {
      EXPECT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
      EXPECT_EQ(phase(), GraspPhase::kBackOff);
      EXPECT_EQ(h.state.attempt, attempt + 1);
    } else {
      EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
      EXPECT_EQ(h.state.failure, ErrorCode::kUnreachable) << h.state.message;
      EXPECT_NE(h.state.message.find("arm IK on the segment"), std::string::npos) << h.state.message;
    }
  }
}

// Step 12, holding the object, on the way to a stand shifted for the pre-place: the base cannot
// turn the last 0.67 rad in beside the support (the scenario suite's bar onto the high box, seeds
// 1 and 2 in one ctest run: "the place (to_preplace_stand) motion did not complete in 30 s").
// Blocked, it approaches the surface again from another side, holding on to the object.
TEST(TaskMachine, ABaseBlockedShortOfThePrePlaceStandApproachesAgainFromAnotherSide) {
  Harness h;
  const Eigen::Vector3d p_WS(0.3, 1.4, 0.2);
  h.answer = [&](PerceptionRequest, const TaskState&) -> TaskEvent { return Seen(p_WS); };
  h.state.started = true;
  h.state.step = TaskStep::kPlace;
  PlaceState place;
  place.phase = PlacePhase::kToPreplaceStand;
  h.state.in_step = place;
  h.robot.state().odometry = {0.552, 1.934, -1.083};
  h.robot.state().gripper_holding = true;
  h.state.pose = h.robot.state().odometry;
  h.state.p_WNearest = p_WS;
  h.state.place.base = {0.537, 1.926, -1.750};
  h.state.place.preplace_base = h.state.place.base;
  h.robot.stuck_ = true;
  const double t0 = h.robot.state().time;
  while (h.robot.state().time < t0 + h.config.base_stuck_time + 2.0 &&
         h.state.step == TaskStep::kPlace && h.state.outcome == TaskOutcome::kRunning) {
    h.robot.Step(0.02);
    CycleMeasured c;
    c.time = h.robot.state().time;
    c.state = h.robot.state();
    h.Feed(c);
  }
  EXPECT_EQ(h.state.outcome, TaskOutcome::kRunning) << h.state.message;
  EXPECT_EQ(h.state.step, TaskStep::kApproachReleaseSurface) << h.state.message;
  EXPECT_EQ(h.state.place_attempt, 1);
  const bool said = std::any_of(h.log.begin(), h.log.end(), [](const std::string& m) {
    return m.find("pre-place stand: the base is blocked") != std::string::npos &&
           m.find("from another side") != std::string::npos;
  });
  EXPECT_TRUE(said);
  EXPECT_TRUE(h.robot.state().gripper_holding);
}

// After the release (step 12, backing away): the check must see the object on the surface.
// Not seen is not success: it looks again from farther back and turned either way, facing the
// placing pose, and fails when no look finds it.
Harness AfterTheRelease(const Eigen::Vector3d& p_placed) {
  Harness h;
  h.state.started = true;
  h.state.step = TaskStep::kPlace;
  PlaceState place;
  place.phase = PlacePhase::kBackAway;
  h.robot.state().odometry = {p_placed.x() - 0.75, p_placed.y(), 0.0};
  place.backoff_goal = h.robot.state().odometry;
  h.state.in_step = place;
  h.state.pose = h.robot.state().odometry;
  h.state.place.X_WO.translation() = p_placed;
  return h;
}

TEST(TaskMachine, APlacedObjectNobodySeesIsNotASuccess) {
  const Eigen::Vector3d p_placed(1.0, 0.5, 0.13);
  Harness h = AfterTheRelease(p_placed);
  std::vector<core::Pose2d> looked_from;
  h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
    EXPECT_EQ(r, PerceptionRequest::kVerifyPlacement);
    looked_from.push_back(s.pose);
    return PlacementVerified{};  // nothing of the object's colour in view
  };
  h.RunUntil(13, 120.0);
  EXPECT_EQ(h.state.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(h.state.failure, ErrorCode::kGraspFailed);
  ASSERT_EQ(looked_from.size(), static_cast<std::size_t>(h.config.verify_looks));
  // The second look from verify_backoff farther back, the next ones turned either way from
  // facing the placing pose.
  const auto distance = [&](const core::Pose2d& p) { return std::hypot(p.x - p_placed.x(), p.y - p_placed.y()); };
  EXPECT_NEAR(distance(looked_from[1]) - distance(looked_from[0]), h.config.verify_backoff, 0.04);
  const auto bearing = [&](const core::Pose2d& p) {
    return core::WrapAngle(p.yaw - std::atan2(p_placed.y() - p.y, p_placed.x() - p.x));
  };
  EXPECT_NEAR(bearing(looked_from[1]), 0.0, 0.06);
  EXPECT_NEAR(bearing(looked_from[2]), h.config.verify_turn, 0.06);
  EXPECT_NEAR(bearing(looked_from[3]), -h.config.verify_turn, 0.06);
}

// Backing away to look, a wall's end stands behind the robot (the obstacle scene in CI: the
// chassis pushed against it 0.5 m from the placed cube, inside the camera's near limit, and four
// looks saw nothing). The rays or the lack of progress tell it is blocked; it looks from a stand
// turned round the placed object instead, at the distance it meant to back off to, never
// touching the wall.
TEST(TaskMachine, ABackOffBlockedByAWallLooksFromBesideIt) {
  const Eigen::Vector3d p_placed(1.0, 0.5, 0.13);
  for (const double side : {1.0, -1.0}) {  // the wall's end behind the robot's left, then right
    Harness h = AfterTheRelease(p_placed);
    h.robot.state().odometry = {p_placed.x() - 0.4, p_placed.y(), 0.0};
    h.state.pose = h.robot.state().odometry;
    PlaceState& place = std::get<PlaceState>(h.state.in_step);
    place.backoff_goal = {p_placed.x() - 0.7, p_placed.y(), 0.0};
    // The wall: 0.2 m thick, from 0.05 m beside the robot's axis outwards, its face 0.1 m
    // behind the chassis' rear.
    const double rear = h.robot.state().odometry.x - 0.285;
    const std::vector<test::Polygon> walls = {
        test::MakeBox(rear - 0.2, p_placed.y() + side * 0.45, 0.2, 0.8)};
    std::vector<core::Pose2d> looked_from;
    h.answer = [&](PerceptionRequest r, const TaskState& s) -> TaskEvent {
      EXPECT_EQ(r, PerceptionRequest::kVerifyPlacement);
      looked_from.push_back(s.pose);
      PlacementVerified v;
      v.seen = v.on_surface = true;
      return v;
    };
    double pushing = 0;  // time spent pressed against the wall [s]
    while (h.state.outcome == TaskOutcome::kRunning && h.robot.state().time < 60.0) {
      const core::Pose2d before = h.robot.state().odometry;
      h.robot.Step(0.02);
      // Against the wall the chassis stops, or slides along it (without turning) if it can.
      core::Pose2d& now = h.robot.state().odometry;
      const auto touches = [&](const core::Pose2d& p) {
        return test::PolygonDistance(test::Footprint(p), walls[0]) <= 0.0;
      };
      if (touches(now)) {
        pushing += 0.02;
        core::Pose2d moved = before;
        for (const core::Pose2d& p : {core::Pose2d{now.x, now.y, before.yaw},
                                      core::Pose2d{before.x, now.y, before.yaw},
                                      core::Pose2d{now.x, before.y, before.yaw}}) {
          if (!touches(p)) {
            moved = p;
            break;
          }
        }
        now = moved;
      }
      CycleMeasured c;
      c.time = h.robot.state().time;
      c.state = h.robot.state();
      c.rays = test::SenseRays(test::RaySensorConfig{6, 1}, c.state.odometry, walls);
      h.Feed(c);
    }
    EXPECT_EQ(h.state.outcome, TaskOutcome::kSucceeded) << h.state.message;
    ASSERT_EQ(looked_from.size(), 1u);
    const core::Pose2d& at = looked_from[0];
    EXPECT_NEAR(std::hypot(at.x - p_placed.x(), at.y - p_placed.y()), 0.7, 0.05);
    // Turned round the placed object away from the wall, facing it.
    const double bearing = std::atan2(at.y - p_placed.y(), at.x - p_placed.x());
    EXPECT_NEAR(core::WrapAngle(bearing - core::kPi), side * h.config.verify_restand_turn, 0.05);
    EXPECT_NEAR(core::WrapAngle(at.yaw - (bearing + core::kPi)), 0.0, 0.06);
    // Thin rays miss the wall's end right behind: it may touch it, but stops pushing soon.
    EXPECT_LT(pushing, h.config.verify_progress_time + 0.5);
    const bool said = std::any_of(h.log.begin(), h.log.end(), [](const std::string& m) {
      return m.find("the way back is blocked") != std::string::npos;
    });
    EXPECT_TRUE(said);
  }
}

TEST(TaskMachine, APlacedObjectSeenOnALaterLookIsASuccessAndOneSeenOffTheSurfaceIsNot) {
  const Eigen::Vector3d p_placed(1.0, 0.5, 0.13);
  for (const bool on_surface : {true, false}) {
    Harness h = AfterTheRelease(p_placed);
    int looks = 0;
    h.answer = [&](PerceptionRequest, const TaskState&) -> TaskEvent {
      PlacementVerified v;
      v.seen = ++looks == 3;
      v.on_surface = v.seen && on_surface;
      return v;
    };
    h.RunUntil(13, 120.0);
    EXPECT_EQ(looks, 3);
    EXPECT_EQ(h.state.outcome, on_surface ? TaskOutcome::kSucceeded : TaskOutcome::kFailed);
    if (!on_surface) EXPECT_EQ(h.state.failure, ErrorCode::kGraspFailed);
  }
}

TEST(TaskMachine, CancelStopsTheBaseAndHoldsTheArm) {
  Harness h;
  h.answer = [](PerceptionRequest, const TaskState&) { return TaskEvent{TargetSighted{}}; };
  h.RunUntil(2, 2.0);
  auto t = Transition(h.state, CancelRequested{}, h.config);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->next.outcome, TaskOutcome::kCancelled);
  EXPECT_EQ(t->next.failure, ErrorCode::kCancelled);
  bool stopped = false, held = false;
  for (const auto& c : t->commands) {
    if (c.has_base) stopped = c.base.vx == 0 && c.base.vy == 0 && c.base.wz == 0;
    if (c.arm_mode == core::ArmMode::kPosition) held = c.arm.isApprox(h.state.q);
  }
  EXPECT_TRUE(stopped);
  EXPECT_TRUE(held);
}

TEST(TaskMachine, EStopEndsTheTaskWithoutSendingAnything) {
  Harness h;
  h.answer = [](PerceptionRequest, const TaskState&) { return TaskEvent{TargetSighted{}}; };
  h.RunUntil(2, 1.0);
  auto t = Transition(h.state, EStopLatched{}, h.config);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->next.outcome, TaskOutcome::kFailed);
  EXPECT_EQ(t->next.failure, ErrorCode::kEStop);
  EXPECT_TRUE(t->commands.empty());
}

TEST(TaskMachine, NamesEveryStepAndReason) {
  for (int i = 0; i < kNumTaskSteps; ++i) EXPECT_NE(TaskStepName(i), "unknown");
  EXPECT_EQ(to_string(ErrorCode::kReleaseSurfaceNotFound), "release_surface_not_found");
  EXPECT_EQ(to_string(ErrorCode::kNoPathFound), "no_path");
}

TEST(MotionPlanner, LinePoseInterpolatesAndClamps) {
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity(), b = Eigen::Isometry3d::Identity();
  b.translation() = Eigen::Vector3d(0, 0, 0.1);
  EXPECT_NEAR(CalcLinePose(a, b, 0.5).translation().z(), 0.05, 1e-12);
  EXPECT_NEAR(CalcLinePose(a, b, 2.0).translation().z(), 0.1, 1e-12);
}

TEST(MotionPlanner, SupportConfigurationKeepsTheChassisOffTheSupport) {
  const ArmModel arm = MakeYoubotArmModel();
  // A 0.5 × 0.4 m table top at x ∈ [0.75, 1.25], placing 0.06 m inside its near edge.
  Eigen::Matrix2Xd table(2, 0);
  std::vector<Eigen::Vector2d> pts;
  for (double x = 0.75; x <= 1.25; x += 0.02) {
    for (double y = -0.2; y <= 0.2; y += 0.02) pts.emplace_back(x, y);
  }
  table.resize(2, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) table.col(static_cast<Eigen::Index>(i)) = pts[i];
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.translation() = Eigen::Vector3d(0.81, 0.0, 0.17);
  core::Expected<WholeBodyConfiguration> c = core::MakeError(core::ErrorCode::kInternal, "none");
  for (double yaw : {1.5, -1.5, 3.0, 0.0}) {
    X_WE.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())).toRotationMatrix();
    c = SolveSupportConfiguration(arm, X_WE, core::Pose2d{0, 0, 0}, table);
    if (c) break;
  }
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(IsFootprintClear(c->base, table, 0.03));
  EXPECT_TRUE(CalcTcpPose(arm, c->base, c->q).isApprox(X_WE, 1e-6));
}

// Too high for a vertical tool (joint 4 bounds its TCP at about 0.22 m): the TCP 0.235 m high,
// 0.06 m inside the table's near edge, tilted 0.25 rad about the closing axis so that it points
// away from the robot. A stand is found with the chassis off the table, from which the arm also
// reaches the pose 0.05 m back towards the robot (the horizontal way in).
TEST(MotionPlanner, SupportConfigurationReachesATiltedPoseAboveAHighTable) {
  const ArmModel arm = MakeYoubotArmModel();
  std::vector<Eigen::Vector2d> pts;
  for (double x = 0.75; x <= 1.25; x += 0.02) {
    for (double y = -0.2; y <= 0.2; y += 0.02) pts.emplace_back(x, y);
  }
  Eigen::Matrix2Xd table(2, static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) table.col(static_cast<Eigen::Index>(i)) = pts[i];
  Eigen::Isometry3d vertical = Eigen::Isometry3d::Identity();
  vertical.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  vertical.translation() = Eigen::Vector3d(0.81, 0.0, 0.235);
  ASSERT_NEAR(vertical.linear().col(2).z(), -1, 1e-12);
  EXPECT_FALSE(SolveSupportConfiguration(arm, vertical, core::Pose2d{0, 0, 0}, table, 0.025, 0.02))
      << "the vertical tool reaches 0.235 m: the test no longer tests the tilt";
  Eigen::Isometry3d tilted = vertical;
  const Eigen::Vector3d closing = vertical.linear().col(1);
  tilted.linear() = Eigen::AngleAxisd(0.25, closing).toRotationMatrix() * vertical.linear();
  ASSERT_GT(tilted.linear().col(2).x(), 0.2) << "the tool points away from the robot";
  // The arm plane is fixed by the tilt, so joint 5 alone sets the roll about the approach, and
  // its range has a 0.8 rad gap: this roll falls into it, the gripper turned by a half turn
  // about its approach (the same grasp, fingers swapped) does not.
  auto in_of = [](Eigen::Isometry3d X) {
    X.translation() += Eigen::Vector3d(-0.05, 0, 0.01);
    return X;
  };
  EXPECT_FALSE(SolveSupportConfiguration(arm, tilted, core::Pose2d{0, 0, 0}, table, 0.025, 0.02,
                                         {in_of(tilted)}));
  const Eigen::Isometry3d swapped = tilted * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ());
  auto c = SolveSupportConfiguration(arm, swapped, core::Pose2d{0, 0, 0}, table, 0.025, 0.02,
                                     {in_of(swapped)});
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(IsFootprintClear(c->base, table, 0.025));
  EXPECT_TRUE(CalcTcpPose(arm, c->base, c->q).isApprox(swapped, 1e-6));
  EXPECT_TRUE(SolveArmSetpoint(arm, c->base, in_of(swapped), 0.02));
}

// A vertical 0.10 m lift the arm alone cannot follow (joint limits) from the stand it grasped
// at: the base shifts along, and the arm reaches every pose of the segment from the base's
// pose at the same fraction.
TEST(MotionPlanner, SegmentBaseShiftsTheBaseWhenTheArmAloneCannotFollow) {
  const ArmModel arm = MakeYoubotArmModel();
  const core::Pose2d X_WB{0.2, -0.1, 0.3};
  const Eigen::Matrix2Xd none(2, 0);
  auto vertical = [&](double reach, double z) {
    Eigen::Isometry3d X = core::ToIsometry(X_WB);
    X.translation() += X.linear() * Eigen::Vector3d(reach, 0, 0);
    X.translation().z() = z;
    X.linear() = X.linear() * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
    return X;
  };
  auto arm_alone = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, const core::Pose2d& b0,
                       const core::Pose2d& b1, int n) {
    for (int k = 0; k <= n; ++k) {
      const double f = static_cast<double>(k) / n;
      const core::Pose2d base{b0.x + f * (b1.x - b0.x), b0.y + f * (b1.y - b0.y), b0.yaw};
      if (!SolveArmSetpoint(arm, base, CalcLinePose(a, b, f), 0.005)) return false;
    }
    return true;
  };
  // The reach and height where the start is reachable but the lift is not, searched (the
  // limits decide where that is).
  std::optional<std::pair<Eigen::Isometry3d, Eigen::Isometry3d>> segment;
  for (double z = 0.02; z <= 0.2 && !segment; z += 0.01) {
    for (double reach = 0.25; reach <= 0.65 && !segment; reach += 0.005) {
      const Eigen::Isometry3d a = vertical(reach, z);
      Eigen::Isometry3d b = a;
      b.translation().z() += 0.10;
      if (SolveArmSetpoint(arm, X_WB, a, 0.005) && !arm_alone(a, b, X_WB, X_WB, 10)) segment = {a, b};
    }
  }
  ASSERT_TRUE(segment.has_value());
  const auto& [from, to] = *segment;
  auto end = SolveSegmentBase(arm, X_WB, from, to, none, 0.005);
  ASSERT_TRUE(end) << end.error().message;
  EXPECT_GT(std::hypot(end->x - X_WB.x, end->y - X_WB.y), 0.005);
  EXPECT_LE(std::hypot(end->x - X_WB.x, end->y - X_WB.y), 0.15 + 1e-9);
  EXPECT_DOUBLE_EQ(end->yaw, X_WB.yaw);
  EXPECT_TRUE(arm_alone(from, to, X_WB, *end, 50));  // also between the planner's samples

  // A point just inside the clearance of that base's footprint, on the side it shifted to, is
  // kept off: another shift, clear of it (the footprint is 0.57 × 0.357 m, so a point at the
  // base's own centre would rule out every shift within 0.15 m).
  const Eigen::Vector2d shift = Eigen::Vector2d(end->x - X_WB.x, end->y - X_WB.y).normalized();
  Eigen::Matrix2Xd wall(2, 1);
  wall.col(0) = Eigen::Vector2d(end->x, end->y) + 0.29 * shift;
  ASSERT_FALSE(IsFootprintClear(*end, wall, 0.01));
  auto other = SolveSegmentBase(arm, X_WB, from, to, wall, 0.005);
  ASSERT_TRUE(other) << other.error().message;
  EXPECT_TRUE(IsFootprintClear(*other, wall, 0.01));
  EXPECT_TRUE(arm_alone(from, to, X_WB, *other, 50));
  EXPECT_GT(std::hypot(other->x - end->x, other->y - end->y), 0.01) << "not where the wall is";
  // Walls all round every shift it could make: refused, not driven into.
  Eigen::Matrix2Xd ring(2, 64);
  for (int k = 0; k < 64; ++k) {
    const double a = 2 * M_PI * k / 64;
    ring.col(k) = Eigen::Vector2d(X_WB.x, X_WB.y) + 0.05 * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  const auto boxed = SolveSegmentBase(arm, X_WB, from, to, ring, 0.005);
  ASSERT_FALSE(boxed);
  EXPECT_EQ(boxed.error().code, core::ErrorCode::kUnreachable);

  // A segment the arm follows alone keeps the base where it is.
  Eigen::Isometry3d low = vertical(0.4, 0.05), high = low;
  high.translation().z() += 0.05;
  ASSERT_TRUE(arm_alone(low, high, X_WB, X_WB, 10));
  auto same = SolveSegmentBase(arm, X_WB, low, high, none, 0.005);
  ASSERT_TRUE(same);
  EXPECT_DOUBLE_EQ(same->x, X_WB.x);
  EXPECT_DOUBLE_EQ(same->y, X_WB.y);
}

}  // namespace
}  // namespace youbot::engine
