// Seed 7.3 on the same pick-and-place: base travel of the whole demo task (green cube onto the
// blue table, the simulation at --speed 0, as the server runs it) with ρ4 resolved (aligned with
// the grasp and the place, 3.15) and without (ρ4 kept at the base's heading), on the same seeds.
// Counters: travel of each per seed, their ratio, and how many of the runs succeeded
// (docs/autonomy.md). About 10 s wall per task.
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/sim_backend.hpp"
#include "youbot/server/api/colour_registry.hpp"
#include "youbot/server/runtime/control_loop.hpp"
#include "youbot/server/runtime/store.hpp"
#include "youbot/server/runtime/task_runner.hpp"

namespace {

using namespace youbot;

struct Run {
  bool succeeded = false;
  double travel = 0;  // [m]
};

// The server's runtime in process (as server/src/main.cpp wires it) on the demo scene.
Run RunDemoTask(std::uint64_t seed, bool align_rho4) {
  const engine::ArmModel arm = engine::MakeYoubotArmModel();
  hw::SimConfig config;
  config.scene = hw::MakeDemoScene();
  config.speed = 0;
  config.seed = seed;
  hw::SimBackend sim(config);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("youbot-bench-rho4-" + std::to_string(seed) + (align_rho4 ? "a" : "f"));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  Run run;
  {
    auto store = server::Store::Open((dir / "youbot.db").string());
    if (!store) return run;
    server::ColourRegistry colours(**store);
    if (!colours.Load()) return run;
    const double g = config.scene->gripper_offset;
    server::ControlLoop loop(sim, arm, g, g + 0.023);
    server::TaskRunnerConfig rc;
    rc.task.arm = arm;
    rc.task.gripper_min = g;
    rc.task.gripper_max = g + 0.023;
    rc.answers.align_rho4 = align_rho4;
    server::TaskRunner runner(loop, **store, colours, rc);
    if (runner.Load()) {
      runner.Attach();
      loop.Start();
      auto task = runner.Submit("green", "blue");
      if (task) {
        auto done = runner.WaitFinished(task->at("id").get<long long>(), std::chrono::minutes(5));
        if (done) {
          run.succeeded = done->value("status", "") == "succeeded";
          run.travel = (*done)["result"].value("base_travel", 0.0);
        }
      }
      loop.Stop();
      runner.Shutdown();
    }
  }
  std::filesystem::remove_all(dir);
  return run;
}

// Range: the seed. One iteration (a whole task each way).
void BM_Rho4PickAndPlaceBaseTravel(benchmark::State& state) {
  const auto seed = static_cast<std::uint64_t>(state.range(0));
  Run aligned, fixed;
  for (auto _ : state) {
    aligned = RunDemoTask(seed, true);
    fixed = RunDemoTask(seed, false);
  }
  state.counters["travel_aligned_m"] = aligned.travel;
  state.counters["travel_fixed_m"] = fixed.travel;
  state.counters["aligned_over_fixed"] = fixed.travel > 0 ? aligned.travel / fixed.travel : 0;
  state.counters["succeeded"] = static_cast<double>(aligned.succeeded) + static_cast<double>(fixed.succeeded);
}
BENCHMARK(BM_Rho4PickAndPlaceBaseTravel)->Arg(1)->Arg(2)->Arg(3)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
