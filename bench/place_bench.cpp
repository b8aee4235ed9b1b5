// Placing (seed 6.4): aim < 5 ms. Run: build-nav/bin/youbot-bench --benchmark_filter=Place
#include <benchmark/benchmark.h>

#include "support/place_clouds.hpp"
#include "youbot/perception/place/place_planner.hpp"

namespace youbot {
namespace {

Eigen::Isometry3d TopDown(const Eigen::Vector3d& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X.translation() = p;
  return X;
}

void BM_PlaceCubeOnBox(benchmark::State& st) {
  const Eigen::Matrix3Xd object =
      test::SampleBoxes({{{1.0, 0.0, 0.02}, {0.04, 0.04, 0.04}, 0.2}}, 0.005);
  const Eigen::Matrix3Xd support =
      test::SampleBoxes({{{2.0, 1.0, 0.06}, {0.30, 0.20, 0.12}, 0.3}}, 0.01);
  for (auto _ : st) {
    auto pose = perception::SolvePlacingPose({}, object, TopDown({1, 0, 0.025}), support);
    if (!pose) st.SkipWithError(pose.error().message.c_str());
    benchmark::DoNotOptimize(pose);
  }
  st.counters["object_pts"] = static_cast<double>(object.cols());
  st.counters["support_pts"] = static_cast<double>(support.cols());
}
BENCHMARK(BM_PlaceCubeOnBox)->Unit(benchmark::kMillisecond);

void BM_PlaceCubeOnLShape(benchmark::State& st) {
  const Eigen::Matrix3Xd object =
      test::SampleBoxes({{{-1.0, 0.0, 0.03}, {0.06, 0.06, 0.06}, 0.4}}, 0.005);
  const Eigen::Matrix3Xd support = test::SampleBoxes(
      {{{0.3, 0.1, 0.05}, {0.6, 0.2, 0.10}, 0.0}, {{0.1, 0.4, 0.05}, {0.2, 0.4, 0.10}, 0.0}}, 0.01);
  for (auto _ : st) {
    auto pose = perception::SolvePlacingPose({}, object, TopDown({-1, 0, 0.04}), support);
    if (!pose) st.SkipWithError(pose.error().message.c_str());
    benchmark::DoNotOptimize(pose);
  }
}
BENCHMARK(BM_PlaceCubeOnLShape)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace youbot
