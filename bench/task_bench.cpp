// The seed's redundancy experiments (chapter 7) as benchmarks; the figures are reported as
// counters (docs/autonomy.md):
//  - 7.3: base travel with and without ρ4 resolution (aligned with the final goal, or with the
//    current target) on the same vertical-tool trajectory;
//  - 7.2: manipulability along a task with ρ2 by gradient ascent vs a fixed ρ2;
//  - 7.1: internal motion with a fixed tool pose (TCP drift of the closed form over a ρ2 sweep).
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "youbot/core/frames.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/engine/redundancy/redundancy_resolution.hpp"
#include "youbot/engine/task/motion_planner.hpp"

namespace {

using namespace youbot;

// Gripper pointing down, its closing axis turned by `yaw` about the vertical: q5 ≈ yaw − 0.22 − ρ4
// here, so 2.6 rad keeps joint 5 (0.11–5.64 rad) inside its range for arm-plane headings ρ4 of
// about −3.2..2.2 rad (with yaw 0 every pose of the path needs q5 < 0 at ρ4 = 0).
Eigen::Isometry3d VerticalTool(const Eigen::Vector3d& p, double yaw = 2.6) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())).toRotationMatrix();
  X.translation() = p;
  return X;
}

// A pick-and-place-like vertical-tool path: from in front of the robot, over a quarter circle
// to its left, 1.2 m away (TCP 0.1 m above the floor), sampled every 5 mm.
std::vector<Eigen::Isometry3d> VerticalPath() {
  std::vector<Eigen::Isometry3d> path;
  const Eigen::Vector3d a(0.55, 0, 0.1), b(0.3, 1.2, 0.1);
  const int n = static_cast<int>((b - a).norm() / 0.005);
  for (int i = 0; i <= n; ++i) path.push_back(VerticalTool(a + (b - a) * i / n));
  return path;
}

enum class Rho4Mode { kFixed, kFinalGoal, kCurrentTarget };

// Base travel [m] along the path: ρ4 fixed at the start heading, or aligned (3.15) with the
// path's final point, or with the current TCP target (the goal of each control cycle).
double BaseTravel(const engine::ArmModel& model, const std::vector<Eigen::Isometry3d>& path,
                  Rho4Mode mode, int* failures) {
  engine::Redundancy r;
  r.rho2 = 0.2;  // inside the admissible range (−0.28..0.29 m at this height)
  r.rho4 = 0;
  core::Pose2d X_WB{0, 0, 0};
  double travel = 0;
  bool first = true;
  for (const Eigen::Isometry3d& X_WE : path) {
    if (mode == Rho4Mode::kFinalGoal) r.rho4 = engine::CalcRho4Aligned(model, X_WB, path.back().translation());
    if (mode == Rho4Mode::kCurrentTarget) r.rho4 = engine::CalcRho4Aligned(model, X_WB, X_WE.translation());
    auto c = engine::SolveWholeBodyIk(model, X_WE, r);
    if (!c) {
      ++*failures;
      continue;
    }
    if (!first) travel += std::hypot(c->base.x - X_WB.x, c->base.y - X_WB.y);
    first = false;
    X_WB = c->base;
  }
  return travel;
}

// 7.3 (the seed does not give its one-minute trajectory; this is the quarter path above). A
// path whose ρ4 sweeps much further (a circle round the robot) runs joint 5 into its limits with
// a fixed gripper yaw, so it is not a like-for-like comparison and is left out.
void BM_Rho4BaseTravel(benchmark::State& state) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const auto path = VerticalPath();
  double fixed = 0, final_goal = 0, current = 0;
  int failures = 0;
  for (auto _ : state) {
    failures = 0;
    fixed = BaseTravel(model, path, Rho4Mode::kFixed, &failures);
    final_goal = BaseTravel(model, path, Rho4Mode::kFinalGoal, &failures);
    current = BaseTravel(model, path, Rho4Mode::kCurrentTarget, &failures);
    benchmark::DoNotOptimize(current);
  }
  state.counters["travel_fixed_m"] = fixed;
  state.counters["travel_final_goal_m"] = final_goal;
  state.counters["travel_current_target_m"] = current;
  state.counters["reduction_final_goal_pct"] = 100.0 * (fixed - final_goal) / fixed;
  state.counters["reduction_current_target_pct"] = 100.0 * (fixed - current) / fixed;
  state.counters["ik_failures"] = failures;
}
BENCHMARK(BM_Rho4BaseTravel)->Unit(benchmark::kMillisecond);

// 7.2: mean manipulability U_m over the same path with ρ2 by on-line ascent vs ρ2 fixed at 0.2.
void BM_Rho2Manipulability(benchmark::State& state) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const auto path = VerticalPath();
  engine::RedundancyParams params;
  double mean_fixed = 0, mean_ascent = 0;
  for (auto _ : state) {
    double sum_fixed = 0, sum_ascent = 0;
    int n = 0;
    engine::Redundancy fixed, ascent;
    fixed.rho2 = ascent.rho2 = 0.2;
    for (const Eigen::Isometry3d& X_WE : path) {
      auto step = engine::CalcRho2AscentStep(model, X_WE, ascent, params);
      if (step) ascent.rho2 = *step;
      auto cf = engine::SolveWholeBodyIk(model, X_WE, fixed);
      auto ca = engine::SolveWholeBodyIk(model, X_WE, ascent);
      if (!cf || !ca) continue;
      sum_fixed += engine::CalcManipulability(engine::CalcWholeBodyJacobian(model, cf->base, cf->q));
      sum_ascent += engine::CalcManipulability(engine::CalcWholeBodyJacobian(model, ca->base, ca->q));
      ++n;
    }
    mean_fixed = n ? sum_fixed / n : 0;
    mean_ascent = n ? sum_ascent / n : 0;
  }
  state.counters["Um_fixed"] = mean_fixed;
  state.counters["Um_ascent"] = mean_ascent;
  state.counters["gain_pct"] = mean_fixed > 0 ? 100.0 * (mean_ascent - mean_fixed) / mean_fixed : 0;
}
BENCHMARK(BM_Rho2Manipulability)->Unit(benchmark::kMillisecond);

// 7.1: internal motion — sweep ρ2 over its range with the tool pose fixed; the TCP of the
// forward kinematics must not move (closed form: error at rounding level), base travel shown.
void BM_InternalMotionTcpError(benchmark::State& state) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const Eigen::Isometry3d X_WE = VerticalTool(Eigen::Vector3d(0.6, 0.1, 0.15));
  double worst = 0, travel = 0;
  for (auto _ : state) {
    engine::Redundancy r;
    auto range = engine::CalcRho2Range(model, X_WE, r);
    if (!range) {
      state.SkipWithError("no rho2 range");
      return;
    }
    worst = 0;
    travel = 0;
    core::Pose2d last;
    bool first = true;
    for (int i = 0; i <= 200; ++i) {
      r.rho2 = range->lo + (range->hi - range->lo) * i / 200.0;
      auto c = engine::SolveWholeBodyIk(model, X_WE, r);
      if (!c) continue;
      const Eigen::Isometry3d X = engine::CalcTcpPose(model, c->base, c->q);
      worst = std::max(worst, (X.translation() - X_WE.translation()).norm());
      if (!first) travel += std::hypot(c->base.x - last.x, c->base.y - last.y);
      first = false;
      last = c->base;
    }
  }
  state.counters["tcp_error_max_m"] = worst;
  state.counters["base_internal_travel_m"] = travel;
}
BENCHMARK(BM_InternalMotionTcpError)->Unit(benchmark::kMillisecond);

}  // namespace
