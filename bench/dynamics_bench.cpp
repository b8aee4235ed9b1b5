// Gravity compensation (appendix D). Run: build-nav/bin/youbot-bench --benchmark_filter=Dynamics
#include <benchmark/benchmark.h>

#include <random>

#include "youbot/engine/dynamics/arm_dynamics.hpp"

namespace youbot {
namespace {

void BM_DynamicsGravityTorques(benchmark::State& st) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const engine::ArmDynamicsModel dyn = engine::MakeYoubotArmDynamics();
  const core::ArmVector q = 0.5 * (model.q_min + model.q_max);
  for (auto _ : st) {
    core::ArmVector g = engine::CalcGravityTorques(model, dyn, q);
    benchmark::DoNotOptimize(g);
  }
}
BENCHMARK(BM_DynamicsGravityTorques);

void BM_DynamicsInverseDynamics(benchmark::State& st) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  const engine::ArmDynamicsModel dyn = engine::MakeYoubotArmDynamics();
  const core::ArmVector q = 0.5 * (model.q_min + model.q_max);
  const core::ArmVector v = core::ArmVector::Constant(0.5), a = core::ArmVector::Constant(1.0);
  for (auto _ : st) {
    core::ArmVector tau = engine::CalcInverseDynamics(model, dyn, q, v, a, 0.1);
    benchmark::DoNotOptimize(tau);
  }
}
BENCHMARK(BM_DynamicsInverseDynamics);

}  // namespace
}  // namespace youbot
