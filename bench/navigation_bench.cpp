// Navigation benchmarks: one control step with 1,000 remembered perceptions (aim < 50 µs), an
// A* fallback plan, and the 2-D harness (tests/support/nav_worlds.hpp) side by side for the
// three avoidance methods. Run: build-nav/bin/youbot-bench --benchmark_filter=Nav
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <random>

#include "support/nav_worlds.hpp"
#include "youbot/engine/navigation/navigator.hpp"

namespace youbot {
namespace {

using engine::AvoidanceMethod;

// 1,000 remembered points: walls and boxes within 3 m of the robot at the origin.
Eigen::Matrix2Xd ThousandPoints() {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-3, 3);
  Eigen::Matrix2Xd p(2, 1000);
  for (int i = 0; i < 1000; ++i) {
    Eigen::Vector2d q;
    do q = Eigen::Vector2d(u(rng), u(rng));
    while (q.norm() < 0.6);
    p.col(i) = q;
  }
  return p;
}

void BM_NavStep1000Perceptions(benchmark::State& st) {
  const auto method = static_cast<AvoidanceMethod>(st.range(0));
  engine::NavigatorParams params = test::MakeNavParams(method);
  engine::NavigationGoal goal;
  goal.X_WGoal = {5, 0.5, 0};
  engine::NavigationState state;
  engine::UpdatePerceptions(params, goal, 0.0, ThousandPoints(), &state);
  if (state.memory.points.size() < 900) st.SkipWithError("memory lost points");
  double t = 0;
  for (auto _ : st) {
    t += 1e-6;  // stays within the time-to-live, no stall
    auto step = engine::SolveNavigationStep(params, goal, {0, 0, 0}, t, &state);
    benchmark::DoNotOptimize(step);
  }
  st.counters["points"] = static_cast<double>(state.memory.points.size());
}
BENCHMARK(BM_NavStep1000Perceptions)
    ->ArgName("method")
    ->Arg(static_cast<int>(AvoidanceMethod::kKhatib))
    ->Arg(static_cast<int>(AvoidanceMethod::kRotational))
    ->Arg(static_cast<int>(AvoidanceMethod::kRotationalWithFallback))
    ->Unit(benchmark::kMicrosecond);

void BM_NavGridPlan1000Perceptions(benchmark::State& st) {
  const Eigen::Matrix2Xd p = ThousandPoints();
  engine::OccupancyGridParams params;
  for (auto _ : st) {
    const engine::OccupancyGrid grid = engine::MakeOccupancyGrid(params, p, {0, 0}, {5, 0.5});
    auto path = engine::SolveGridPath(grid, {0, 0}, {5, 0.5});
    benchmark::DoNotOptimize(path);
  }
}
BENCHMARK(BM_NavGridPlan1000Perceptions)->Unit(benchmark::kMillisecond);

// The harness: scenario worlds + 20 seeded random worlds, per method.
void BM_NavHarness(benchmark::State& st) {
  const auto method = static_cast<AvoidanceMethod>(st.range(0));
  std::vector<test::NavWorld> worlds = test::MakeScenarioWorlds();
  std::mt19937 rng(42);
  for (int i = 0; i < 20; ++i) worlds.push_back(test::MakeRandomWorld(&rng, i));
  const engine::NavigatorParams params = test::MakeNavParams(method);
  test::RaySensorConfig sensors;
  sensors.rays_per_sensor = static_cast<int>(st.range(1));  // 1 = the seed's six thin rays
  int arrived = 0, collisions = 0, solvable = 0;
  double ratio = 0, time = 0, clearance = std::numeric_limits<double>::infinity();
  for (auto _ : st) {
    arrived = collisions = solvable = 0;
    ratio = time = 0;
    for (const test::NavWorld& w : worlds) {
      solvable += test::HasDiscPath(w, params.field.robot_radius + params.field.safety_margin);
      const test::NavRunResult r = test::RunNavigation(w, params, sensors);
      collisions += r.collisions;
      clearance = std::min(clearance, r.min_clearance);
      if (r.arrived) {
        ++arrived;
        ratio += r.path_length / r.straight;
        time += r.time;
      }
    }
  }
  st.counters["worlds"] = static_cast<double>(worlds.size());
  st.counters["solvable"] = solvable;
  st.counters["success_rate"] = static_cast<double>(arrived) / worlds.size();
  st.counters["collisions"] = collisions;
  st.counters["path_ratio"] = arrived ? ratio / arrived : 0;
  st.counters["min_clearance_m"] = clearance;
  st.counters["mean_time_s"] = arrived ? time / arrived : 0;
}
BENCHMARK(BM_NavHarness)
    ->ArgsProduct({{0, 1, 2}, {7, 1}})
    ->ArgNames({"method", "rays_per_sensor"})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// Per scenario world (for the table in docs/navigation.md).
void BM_NavHarnessWorld(benchmark::State& st) {
  const auto method = static_cast<AvoidanceMethod>(st.range(0));
  const test::NavWorld w = test::MakeScenarioWorlds()[static_cast<size_t>(st.range(1))];
  test::NavRunResult r;
  for (auto _ : st) r = test::RunNavigation(w, test::MakeNavParams(method));
  st.SetLabel(w.name);
  st.counters["arrived"] = r.arrived;
  st.counters["collisions"] = r.collisions;
  st.counters["path_ratio"] = r.path_length / r.straight;
  st.counters["min_clearance_m"] = r.min_clearance;
  st.counters["time_s"] = r.time;
  st.counters["plans"] = r.plans;
}
BENCHMARK(BM_NavHarnessWorld)
    ->ArgsProduct({{0, 1, 2}, {0, 1, 2, 3, 4, 5}})
    ->ArgNames({"method", "world"})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace youbot
