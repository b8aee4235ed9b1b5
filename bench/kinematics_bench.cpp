// Kinematics benchmarks: FK, Jacobians + manipulability, closed-form IK, one ρ2 ascent step, and
// Orocos KDL's numerical IK solvers on the same arm chain and the same poses, in the same run.
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>

#include "support/kdl_youbot_chain.hpp"
#include "support/kinematics_helpers.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/engine/redundancy/redundancy_resolution.hpp"

namespace youbot {
namespace {

using core::ArmVector;
using engine::ArmModel;

const ArmModel& Model() {
  static const ArmModel model = engine::MakeYoubotArmModel();
  return model;
}

// 1,000 reachable arm poses (TCP in base_footprint), from joints drawn within the limits.
struct PoseSet {
  std::vector<ArmVector> q;
  std::vector<Eigen::Isometry3d> X_BE;
};
const PoseSet& Poses() {
  static const PoseSet set = [] {
    PoseSet s;
    std::mt19937 rng(42);
    for (int i = 0; i < 1000; ++i) {
      s.q.push_back(test::RandomWithinLimits(Model(), rng, 1e-3));
      s.X_BE.push_back(engine::CalcTcpPose(Model(), {}, s.q.back()));
    }
    return s;
  }();
  return set;
}

bool Reached(const Eigen::Isometry3d& X, const Eigen::Isometry3d& target) {
  const auto [dp, dr] = test::PoseError(X, target);
  return dp < 1e-6 && dr < 1e-6;
}

void BM_Fk(benchmark::State& state) {
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(engine::CalcTcpPose(Model(), {}, Poses().q[i++ % 1000]));
  }
}
BENCHMARK(BM_Fk);

void BM_ArmJacobian(benchmark::State& state) {
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(engine::CalcArmJacobian(Model(), Poses().q[i++ % 1000]));
  }
}
BENCHMARK(BM_ArmJacobian);

void BM_WholeBodyJacobianAndManipulability(benchmark::State& state) {
  size_t i = 0;
  for (auto _ : state) {
    const core::WholeBodyJacobian J =
        engine::CalcWholeBodyJacobian(Model(), {0.3, -0.2, 0.5}, Poses().q[i++ % 1000]);
    benchmark::DoNotOptimize(engine::CalcManipulability(J));
  }
}
BENCHMARK(BM_WholeBodyJacobianAndManipulability);

// Whole-robot closed form with the redundancy parameters given (the control-loop case).
void BM_WholeBodyIk(benchmark::State& state) {
  std::vector<engine::Redundancy> rho;
  for (const ArmVector& q : Poses().q) rho.push_back(engine::CalcRedundancy(Model(), {}, q));
  size_t i = 0, ok = 0, n = 0;
  for (auto _ : state) {
    const size_t k = i++ % 1000;
    const auto s = engine::SolveWholeBodyIk(Model(), Poses().X_BE[k], rho[k]);
    ok += s.has_value();
    ++n;
    benchmark::DoNotOptimize(s);
  }
  state.counters["success"] = double(ok) / double(n);
}
BENCHMARK(BM_WholeBodyIk);

// Arm-only closed form, base still, as a user calls it: no branch known, so try elbow up/down ×
// forward/back until one is within the limits. The fair comparison with KDL below.
void BM_ClosedFormArmIk(benchmark::State& state) {
  size_t i = 0, ok = 0, n = 0;
  for (auto _ : state) {
    const size_t k = i++ % 1000;
    bool found = false;
    for (int branch = 0; branch < 4 && !found; ++branch) {
      const auto s = engine::SolveArmIk(Model(), Poses().X_BE[k], branch & 1 ? -1 : 1, branch & 2);
      found = s.has_value() && s->orientation_residual < 1e-6;
      benchmark::DoNotOptimize(s);
    }
    ok += found;
    ++n;
  }
  state.counters["success"] = double(ok) / double(n);
}
BENCHMARK(BM_ClosedFormArmIk);

KDL::JntArray MidRange() {
  KDL::JntArray q(5);
  for (int j = 0; j < 5; ++j) q(j) = 0.5 * (Model().q_min[j] + Model().q_max[j]);
  return q;
}

// Times `solver` on the shared poses from a mid-range seed and counts the solves that land within
// the limits on the pose (the same success test as the closed form's).
template <typename Solver>
void RunKdlSolver(benchmark::State& state, Solver& ik) {
  const KDL::JntArray seed = MidRange();
  size_t i = 0, ok = 0, n = 0;
  KDL::JntArray out(5);
  for (auto _ : state) {
    const size_t k = i++ % 1000;
    const int rc = ik.CartToJnt(seed, test::ToKdl(Poses().X_BE[k]), out);
    ArmVector q;
    for (int j = 0; j < 5; ++j) q[j] = out(j);
    ok += rc >= 0 && Reached(engine::CalcTcpPose(Model(), {}, q), Poses().X_BE[k]) &&
          engine::IsWithinLimits(Model(), q);
    ++n;
  }
  state.counters["success"] = double(ok) / double(n);
}

void BM_KdlIkLma(benchmark::State& state) {
  const KDL::Chain chain = test::MakeKdlYoubotChain();
  Eigen::Matrix<double, 6, 1> L;
  L << 1, 1, 1, 0.1, 0.1, 0.1;
  KDL::ChainIkSolverPos_LMA ik(chain, L, 1e-9, 500, 1e-15);
  RunKdlSolver(state, ik);
}
BENCHMARK(BM_KdlIkLma);

void BM_KdlIkNrJl(benchmark::State& state) {
  const KDL::Chain chain = test::MakeKdlYoubotChain();
  KDL::JntArray q_min(5), q_max(5);
  for (int j = 0; j < 5; ++j) {
    q_min(j) = Model().q_min[j];
    q_max(j) = Model().q_max[j];
  }
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainIkSolverVel_pinv vel(chain);
  KDL::ChainIkSolverPos_NR_JL ik(chain, q_min, q_max, fk, vel, 500, 1e-9);
  RunKdlSolver(state, ik);
}
BENCHMARK(BM_KdlIkNrJl);

void BM_Rho2AscentStep(benchmark::State& state) {
  std::vector<engine::Redundancy> rho;
  for (const ArmVector& q : Poses().q) rho.push_back(engine::CalcRedundancy(Model(), {}, q));
  const engine::RedundancyParams params;
  size_t i = 0;
  for (auto _ : state) {
    const size_t k = i++ % 1000;
    benchmark::DoNotOptimize(engine::CalcRho2AscentStep(Model(), Poses().X_BE[k], rho[k], params));
  }
}
BENCHMARK(BM_Rho2AscentStep);

}  // namespace
}  // namespace youbot
