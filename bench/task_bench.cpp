// The seed's redundancy experiments (chapter 7) as benchmarks; the figures are reported as
// counters (docs/autonomy.md):
//  - 7.3: base travel with and without ρ4 resolution on the same vertical-tool trajectory;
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

Eigen::Isometry3d VerticalTool(const Eigen::Vector3d& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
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

// Base travel [m] along the path: ρ4 fixed at the start heading, or aligned with the goal (3.15).
double BaseTravel(const engine::ArmModel& model, const std::vector<Eigen::Isometry3d>& path,
                  bool aligned, int* failures) {
  engine::Redundancy r;
  r.rho2 = 0.3;
  r.rho4 = 0;
  core::Pose2d X_WB{0, 0, 0};
  double travel = 0;
  const Eigen::Vector3d p_WG = path.back().translation();
  bool first = true;
  for (const Eigen::Isometry3d& X_WE : path) {
    if (aligned) r.rho4 = engine::CalcRho4Aligned(model, X_WB, p_WG);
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

void BM_Rho4BaseTravel(benchmark::State& state) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const auto path = VerticalPath();
  double fixed = 0, aligned = 0;
  int failures = 0;
  for (auto _ : state) {
    fixed = BaseTravel(model, path, false, &failures);
    aligned = BaseTravel(model, path, true, &failures);
    benchmark::DoNotOptimize(aligned);
  }
  state.counters["travel_fixed_m"] = fixed;
  state.counters["travel_aligned_m"] = aligned;
  state.counters["reduction_pct"] = 100.0 * (fixed - aligned) / fixed;
  state.counters["ik_failures"] = failures;
}
BENCHMARK(BM_Rho4BaseTravel)->Unit(benchmark::kMillisecond);

// 7.2: mean manipulability U_m over the same path with ρ2 by on-line ascent vs ρ2 fixed at 0.3.
void BM_Rho2Manipulability(benchmark::State& state) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const auto path = VerticalPath();
  engine::RedundancyParams params;
  double mean_fixed = 0, mean_ascent = 0;
  for (auto _ : state) {
    double sum_fixed = 0, sum_ascent = 0;
    int n = 0;
    engine::Redundancy fixed, ascent;
    fixed.rho2 = ascent.rho2 = 0.3;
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
