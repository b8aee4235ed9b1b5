// Real-time factor of the simulated youBot and the cost of one camera frame.
//   build-sim/bin/youbot-bench --benchmark_filter=Sim
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot::hw {
namespace {

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

SimConfig DemoConfig() {
  SimConfig config;
  config.scene = MakeDemoScene();
  config.speed = 0;  // as fast as possible
  config.seed = 42;
  config.camera_rate = 10;
  if (const char* a = std::getenv("YOUBOT_SIM_ACCURACY")) config.accuracy = std::atof(a);
  if (const char* h = std::getenv("YOUBOT_SIM_MAX_STEP")) config.max_step = std::atof(h);
  return config;
}

/// Runs `seconds` of simulated time in 10 ms control cycles, reading the state every cycle and
/// the camera every cycle (it renders at camera_rate); `moving` drives base and arm.
void RunCycles(SimBackend* sim, double seconds, bool moving, double t0, bool camera) {
  const int n = static_cast<int>(seconds / 0.01 + 0.5);
  const core::ArmVector q_home = (core::ArmVector() << 2.95, 1.0, -2.0, 1.7, 2.9).finished();
  for (int i = 0; i < n; ++i) {
    const double t = t0 + i * 0.01;
    if (moving) {
      core::RobotCommand c;
      c.has_base = true;
      c.base = {0.2 * std::sin(0.5 * t), 0.1 * std::cos(0.4 * t), 0.2 * std::sin(0.3 * t)};
      c.arm_mode = core::ArmMode::kPosition;
      c.arm = q_home;
      c.arm[0] += 0.8 * std::sin(0.7 * t);
      c.arm[1] += 0.3 * std::sin(0.9 * t);
      c.arm[2] += 0.4 * std::sin(0.6 * t);
      c.has_gripper = true;
      c.gripper_opening = 0.03 + 0.01 * std::sin(t);
      sim->Send(c);
    }
    sim->Spin(0.01);
    benchmark::DoNotOptimize(sim->ReadState());
    if (camera) benchmark::DoNotOptimize(sim->ReadCamera());
  }
}

void RealTimeFactor(benchmark::State& state, bool moving, bool camera = true) {
  SimBackend sim(DemoConfig());
  RunCycles(&sim, 1.0, moving, 0.0, camera);  // settle (rest locks engage)
  double simulated = 0, wall = 0, cpu = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = ThreadCpuSeconds();
    RunCycles(&sim, 1.0, moving, sim.time(), camera);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    cpu += ThreadCpuSeconds() - cpu_start;
    simulated += 1.0;
  }
  // Wall-clock factor, and the factor on one core's CPU time (meaningful on a shared machine).
  state.counters["real_time_factor"] = simulated / wall;
  state.counters["real_time_factor_cpu"] = simulated / cpu;
  state.counters["steps_per_sim_s"] =
      static_cast<double>(sim.stats().steps) / std::max(sim.time(), 1e-9);
  state.counters["locked_objects"] = sim.stats().locked_objects;
}

/// Demo scene, robot idle, camera at 10 Hz: 1 s of simulated time per iteration.
void BM_SimRealTimeFactorIdle(benchmark::State& state) { RealTimeFactor(state, false); }
BENCHMARK(BM_SimRealTimeFactorIdle)->Unit(benchmark::kMillisecond)->Iterations(5);

/// Demo scene, base and arm moving (gripper too), camera at 10 Hz.
void BM_SimRealTimeFactorMoving(benchmark::State& state) { RealTimeFactor(state, true); }
BENCHMARK(BM_SimRealTimeFactorMoving)->Unit(benchmark::kMillisecond)->Iterations(5);

/// The same without the camera: physics alone.
void BM_SimRealTimeFactorIdleNoCamera(benchmark::State& state) {
  RealTimeFactor(state, false, false);
}
BENCHMARK(BM_SimRealTimeFactorIdleNoCamera)->Unit(benchmark::kMillisecond)->Iterations(5);
void BM_SimRealTimeFactorMovingNoCamera(benchmark::State& state) {
  RealTimeFactor(state, true, false);
}
BENCHMARK(BM_SimRealTimeFactorMovingNoCamera)->Unit(benchmark::kMillisecond)->Iterations(5);

/// A pick and place as the task machine would drive it (camera at 10 Hz throughout): arm over
/// a 3 cm cube, down, close, lift 10 cm, drive 1 m, put it down, open, lift. ~17 s simulated.
void BM_SimRealTimeFactorPickAndPlace(benchmark::State& state) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const auto solve = [&](const Eigen::Vector3d& p_W) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() << -1, 0, 0, 0, 1, 0, 0, 0, -1;  // pointing down, fingers along y
    X.translation() = p_W;
    engine::Redundancy r;
    r.rho2 = 0.24;
    return *engine::SolveWholeBodyIk(model, X, r);
  };
  const engine::WholeBodyConfiguration grasp = solve({0.5, 0, 0.035});
  const engine::WholeBodyConfiguration pre = solve({0.5, 0, 0.135});
  core::Scene scene = MakeDemoScene();
  scene.robot = grasp.base;
  for (core::SceneObject& o : scene.objects) {
    if (o.id == "cube") o.X_WO = Eigen::Isometry3d(Eigen::Translation3d(0.5, 0, 0.015));
  }
  SimConfig config = DemoConfig();
  config.scene = scene;
  double simulated = 0, cpu = 0, wall = 0;
  for (auto _ : state) {
    SimBackend sim(config);
    const auto start = std::chrono::steady_clock::now();
    const double cpu_start = ThreadCpuSeconds();
    const auto cycle = [&](const core::RobotCommand& c) {
      sim.Send(c);
      sim.Spin(0.01);
      benchmark::DoNotOptimize(sim.ReadState());
      benchmark::DoNotOptimize(sim.ReadCamera());
    };
    const auto move = [&](const core::ArmVector& q, double T) {
      const core::ArmVector q0 = sim.ReadState()->q;
      const int n = static_cast<int>(T / 0.01);
      for (int k = 1; k <= n + 30; ++k) {
        core::RobotCommand c;
        c.arm_mode = core::ArmMode::kPosition;
        c.arm = q0 + (0.5 - 0.5 * std::cos(3.14159265358979 * std::min(k, n) / n)) * (q - q0);
        cycle(c);
      }
    };
    const auto gripper = [&](double opening) {
      core::RobotCommand c;
      c.has_gripper = true;
      c.gripper_opening = opening;
      for (int k = 0; k < 150; ++k) cycle(c);
    };
    move(pre.q, 3.0);
    move(grasp.q, 2.0);
    gripper(0.0);
    move(pre.q, 2.0);
    core::RobotCommand drive;
    drive.has_base = true;
    drive.base = {0.3, 0, 0};
    for (int k = 0; k < 330; ++k) cycle(drive);
    drive.base = {0, 0, 0};
    for (int k = 0; k < 100; ++k) cycle(drive);
    move(grasp.q, 2.0);
    gripper(1.0);
    move(pre.q, 2.0);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    cpu += ThreadCpuSeconds() - cpu_start;
    simulated += sim.time();
  }
  state.counters["real_time_factor"] = simulated / wall;
  state.counters["real_time_factor_cpu"] = simulated / cpu;
}
BENCHMARK(BM_SimRealTimeFactorPickAndPlace)->Unit(benchmark::kMillisecond)->Iterations(1);

/// One rendered RGB-D frame of the demo scene (with noise), width × height from the args.
void BM_SimCameraFrame(benchmark::State& state) {
  SimConfig config = DemoConfig();
  config.camera_width = static_cast<int>(state.range(0));
  config.camera_height = static_cast<int>(state.range(1));
  config.camera_rate = 1e12;  // render on every call
  SimBackend sim(config);
  for (auto _ : state) benchmark::DoNotOptimize(sim.ReadCamera());
}
BENCHMARK(BM_SimCameraFrame)->Args({320, 240})->Args({640, 480})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace youbot::hw
