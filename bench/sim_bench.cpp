// Real-time factor of the simulated youBot and the cost of one camera frame.
//   build-sim/bin/youbot-bench --benchmark_filter=Sim
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>

#include "youbot/core/frames.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/engine/redundancy/redundancy_resolution.hpp"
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

/// Seed 7.1 on the simulated arm: internal motion with the tool pose fixed. A vertical tool at
/// (0.6, 0.1, 0.15) m; ρ2 swept over its admissible range in `sweep` seconds while the base
/// follows the whole-body IK's base pose (feed-forward + P on the simulation's ground truth)
/// and the arm its joint set-points (position mode). The TCP is the forward kinematics of the
/// simulated joints on the true base pose; its distance from the fixed pose is the error of
/// the simulated robot (Simbody dynamics, drive lag), not of the closed form (that is
/// BM_InternalMotionTcpError, at rounding level).
void BM_SimInternalMotionTcpError(benchmark::State& state) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();
  X_WE.linear() = (Eigen::AngleAxisd(2.6, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())).toRotationMatrix();
  X_WE.translation() = Eigen::Vector3d(0.6, 0.1, 0.15);
  engine::Redundancy r;
  const auto range = engine::CalcRho2Range(model, X_WE, r);
  if (!range) {
    state.SkipWithError("no rho2 range");
    return;
  }
  // The longest run of ρ2 over which the whole-body IK solves (the range may have holes).
  double lo = 0, hi = 0;
  {
    double run_lo = 0;
    bool in_run = false;
    for (int i = 0; i <= 400; ++i) {
      engine::Redundancy k = r;
      k.rho2 = range->lo + (range->hi - range->lo) * i / 400.0;
      const bool ok = range->Contains(k.rho2) && engine::SolveWholeBodyIk(model, X_WE, k).has_value();
      if (ok && !in_run) run_lo = k.rho2;
      if (ok && k.rho2 - run_lo > hi - lo) {
        lo = run_lo;
        hi = k.rho2;
      }
      in_run = ok;
    }
  }
  if (hi - lo < 0.05) {
    state.SkipWithError("no rho2 interval to sweep");
    return;
  }
  const double sweep = static_cast<double>(state.range(0));
  auto at = [&](double f) {
    engine::Redundancy k = r;
    k.rho2 = lo + (hi - lo) * std::clamp(f, 0.0, 1.0);
    return engine::SolveWholeBodyIk(model, X_WE, k);
  };
  double worst = 0, sum2 = 0, travel = 0, settled_error = 0;
  int samples = 0;
  for (auto _ : state) {
    SimConfig config = DemoConfig();
    config.scene->objects.clear();  // nothing to touch
    SimBackend sim(config);
    auto start = at(0);
    if (!start) {
      state.SkipWithError("no configuration at the start");
      return;
    }
    // Drive there and settle (5 s), then sweep.
    auto track = [&](const engine::WholeBodyConfiguration& c, const core::Pose2d& v_W) {
      const core::RobotState now = *sim.ReadState();
      const core::Pose2d& b = now.ground_truth;
      const double ex = c.base.x - b.x, ey = c.base.y - b.y;
      const double vx = v_W.x + 2.0 * ex, vy = v_W.y + 2.0 * ey;
      core::RobotCommand cmd;
      cmd.has_base = true;
      cmd.base.vx = std::cos(b.yaw) * vx + std::sin(b.yaw) * vy;
      cmd.base.vy = -std::sin(b.yaw) * vx + std::cos(b.yaw) * vy;
      cmd.base.wz = v_W.yaw + 2.0 * core::WrapAngle(c.base.yaw - b.yaw);
      cmd.arm_mode = core::ArmMode::kPosition;
      cmd.arm = c.q;
      sim.Send(cmd);
      sim.Spin(0.01);
      return *sim.ReadState();
    };
    core::RobotState s;
    for (int i = 0; i < 500; ++i) s = track(*start, core::Pose2d{0, 0, 0});
    settled_error = (engine::CalcTcpPose(model, s.ground_truth, s.q).translation() -
                     X_WE.translation()).norm();
    worst = sum2 = travel = 0;
    samples = 0;
    core::Pose2d last = s.ground_truth;
    const int n = static_cast<int>(sweep / 0.01);
    for (int i = 1; i <= n; ++i) {
      auto c = at(static_cast<double>(i) / n);
      auto next = at(static_cast<double>(i + 1) / n);
      if (!c || !next) continue;
      const core::Pose2d v{(next->base.x - c->base.x) / 0.01, (next->base.y - c->base.y) / 0.01,
                           core::WrapAngle(next->base.yaw - c->base.yaw) / 0.01};
      s = track(*c, v);
      const double e = (engine::CalcTcpPose(model, s.ground_truth, s.q).translation() -
                        X_WE.translation()).norm();
      worst = std::max(worst, e);
      sum2 += e * e;
      ++samples;
      travel += std::hypot(s.ground_truth.x - last.x, s.ground_truth.y - last.y);
      last = s.ground_truth;
    }
  }
  state.counters["tcp_error_settled_m"] = settled_error;
  state.counters["tcp_error_max_m"] = worst;
  state.counters["tcp_error_rms_m"] = samples ? std::sqrt(sum2 / samples) : 0.0;
  state.counters["base_internal_travel_m"] = travel;
  state.counters["rho2_span_m"] = hi - lo;
}
BENCHMARK(BM_SimInternalMotionTcpError)->Arg(10)->Arg(40)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace youbot::hw
