// Camera calibration from a floor scan (appendix C). Run:
// build-nav/bin/youbot-bench --benchmark_filter=Calibration
#include <benchmark/benchmark.h>

#include <random>

#include "support/calibration_scans.hpp"
#include "youbot/engine/calibration/floor_calibration.hpp"

namespace youbot {
namespace {

void BM_CalibrationFloorScan(benchmark::State& st) {
  std::mt19937 rng(42);
  const int stride = static_cast<int>(st.range(0));
  const Eigen::Matrix3Xd scan = test::MakeFloorScan(
      0.5, 35 * M_PI / 180, 0.02,
      {{{1.0, -0.3, 0}, {1.3, 0.1, 0.2}}, {{1.5, 0.2, 0}, {1.8, 0.5, 0.1}}}, &rng, stride);
  for (auto _ : st) {
    auto c = engine::SolveFloorCalibration({}, scan);
    benchmark::DoNotOptimize(c);
  }
  st.counters["points"] = static_cast<double>(scan.cols());
}
BENCHMARK(BM_CalibrationFloorScan)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace youbot
