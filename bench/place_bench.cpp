// Placing (seed 6.4): aim < 5 ms on every surface shape (box, L, round table). Run:
//   build/bin/youbot-bench --benchmark_filter=Place
#include <cmath>
#include <vector>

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

// Times SolvePlacingPose of `object` held top-down at p onto `support`.
void TimePlacing(benchmark::State& st, const Eigen::Matrix3Xd& object, const Eigen::Vector3d& p,
                 const Eigen::Matrix3Xd& support) {
  for (auto _ : st) {
    auto pose = perception::SolvePlacingPose({}, object, TopDown(p), support);
    if (!pose) st.SkipWithError(pose.error().message.c_str());
    benchmark::DoNotOptimize(pose);
  }
  st.counters["object_pts"] = static_cast<double>(object.cols());
  st.counters["support_pts"] = static_cast<double>(support.cols());
}

void BM_PlaceCubeOnBox(benchmark::State& st) {
  const Eigen::Matrix3Xd object =
      test::SampleBoxes({{{1.0, 0.0, 0.02}, {0.04, 0.04, 0.04}, 0.2}}, 0.005);
  const Eigen::Matrix3Xd support =
      test::SampleBoxes({{{2.0, 1.0, 0.06}, {0.30, 0.20, 0.12}, 0.3}}, 0.01);
  TimePlacing(st, object, {1, 0, 0.025}, support);
}
BENCHMARK(BM_PlaceCubeOnBox)->Unit(benchmark::kMillisecond);

void BM_PlaceCubeOnLShape(benchmark::State& st) {
  const Eigen::Matrix3Xd object =
      test::SampleBoxes({{{-1.0, 0.0, 0.03}, {0.06, 0.06, 0.06}, 0.4}}, 0.005);
  const Eigen::Matrix3Xd support = test::SampleBoxes(
      {{{0.3, 0.1, 0.05}, {0.6, 0.2, 0.10}, 0.0}, {{0.1, 0.4, 0.05}, {0.2, 0.4, 0.10}, 0.0}}, 0.01);
  TimePlacing(st, object, {-1, 0, 0.04}, support);
}
BENCHMARK(BM_PlaceCubeOnLShape)->Unit(benchmark::kMillisecond);

// What a camera sees of an upright cylinder (radius r, height h, base centre c): its top disk
// and its side, on a grid of about `spacing`.
Eigen::Matrix3Xd SampleCylinder(const Eigen::Vector3d& c, double r, double h, double spacing) {
  std::vector<Eigen::Vector3d> pts;
  for (double x = -r; x <= r; x += spacing) {
    for (double y = -r; y <= r; y += spacing) {
      if (x * x + y * y <= r * r) pts.push_back(c + Eigen::Vector3d(x, y, h));
    }
  }
  const int around = static_cast<int>(std::ceil(2 * M_PI * r / spacing));
  for (int k = 0; k < around; ++k) {
    const double a = 2 * M_PI * k / around;
    for (double z = 0; z < h; z += spacing) pts.push_back(c + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z));
  }
  return test::ToMatrix(pts);
}

// An upright can (r 2.5 cm, 8 cm high) held from above, onto a round table (r 0.2 m, 0.3 m high).
void BM_PlaceCanOnRoundTable(benchmark::State& st) {
  const Eigen::Matrix3Xd object = SampleCylinder({0.5, 0.0, 0.0}, 0.025, 0.08, 0.005);
  const Eigen::Matrix3Xd support = SampleCylinder({1.5, 0.5, 0.0}, 0.2, 0.3, 0.01);
  TimePlacing(st, object, {0.5, 0, 0.06}, support);
}
BENCHMARK(BM_PlaceCanOnRoundTable)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace youbot
