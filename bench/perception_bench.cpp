// Perception benchmarks: the ray-cast camera, and each grasp-synthesis stage on every seed test
// case (counters seed_s / seed_grasps give the seed's figures for the same case, from
// youbot-reference.md; admissible = grasps left after selection).
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "support/perception_scenes.hpp"
#include "youbot/perception/cloud/registration.hpp"

namespace youbot::perception {
namespace {

struct Fixture {
  core::Scene scene;
  std::vector<core::Pose2d> poses;
  std::vector<core::RgbdFrame> frames;
  SegmentedClouds clouds;
  OrientedCloud target;
  std::vector<GraspCandidate> candidates[2];
  engine::ArmModel model = engine::MakeYoubotArmModel();
};

const Fixture& GetFixture(const std::string& name) {
  static std::map<std::string, Fixture> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  Fixture f;
  f.scene = test::LoadTestScene(name);
  f.poses = test::ViewPoses(f.scene, test::FindObject(f.scene, "target").X_WO.translation(), 4);
  hw::RaycastCameraConfig config;
  config.seed = 42;
  hw::RaycastCamera camera(f.scene, config);
  for (const auto& pose : f.poses) f.frames.push_back(camera.Render(hw::CalcCameraPose(pose)));
  const test::PipelineRun run = test::RunGraspPipeline(f.scene, GraspAlgorithm::kApproximated);
  f.clouds = run.clouds;
  f.target = run.target;
  for (int a = 0; a < 2; ++a) {
    GenerationParams gen;
    gen.algorithm = a == 0 ? GraspAlgorithm::kApproximated : GraspAlgorithm::kExact;
    gen.gripper = test::GripperFor(f.scene);
    f.candidates[a] = GenerateGrasps(f.target, gen);
  }
  return cache.emplace(name, std::move(f)).first->second;
}

void SetSeed(benchmark::State& state, const std::string& name) {
  const test::SeedFigure seed = test::SeedFigureFor(name);
  state.counters["seed_s"] = seed.seconds;
  state.counters["seed_grasps"] = seed.grasps;
}

SegmentedClouds Acquire(const Fixture& f) {
  const ColourFilter green = MakeDefaultColourFilters().at("green");
  SegmentedClouds merged;
  for (std::size_t k = 0; k < f.frames.size(); ++k) {
    auto c = AcquireClouds(f.frames[k], green);
    if (k == 0) {
      merged = std::move(*c);
    } else {
      AppendCloud(c->target, &merged.target);
      AppendCloud(c->obstacles, &merged.obstacles);
    }
  }
  return merged;
}

SelectionParams Selection(const Fixture& f) {
  SelectionParams sel;
  sel.gripper = test::GripperFor(f.scene);
  sel.X_WB_now = f.poses.front();
  return sel;
}

GenerationParams Generation(const Fixture& f, GraspAlgorithm algorithm) {
  GenerationParams gen;
  gen.algorithm = algorithm;
  gen.gripper = test::GripperFor(f.scene);
  return gen;
}

void BM_RaycastCamera320x240(benchmark::State& state) {
  const core::Scene scene = test::LoadTestScene("grasp_cluttered");
  hw::RaycastCamera camera(scene);
  const Eigen::Isometry3d X_WC = hw::CalcCameraPose(scene.robot);
  for (auto _ : state) benchmark::DoNotOptimize(camera.Render(X_WC));
}
BENCHMARK(BM_RaycastCamera320x240)->Unit(benchmark::kMillisecond);

void BM_RaycastCameraIdeal320x240(benchmark::State& state) {
  const core::Scene scene = test::LoadTestScene("grasp_cluttered");
  hw::RaycastCameraConfig config;
  config.noise.enabled = false;
  hw::RaycastCamera camera(scene, config);
  const Eigen::Isometry3d X_WC = hw::CalcCameraPose(scene.robot);
  for (auto _ : state) benchmark::DoNotOptimize(camera.Render(X_WC));
}
BENCHMARK(BM_RaycastCameraIdeal320x240)->Unit(benchmark::kMillisecond);

void BM_GraspAcquisition(benchmark::State& state, const std::string& name) {
  const Fixture& f = GetFixture(name);
  for (auto _ : state) benchmark::DoNotOptimize(Acquire(f));
  state.counters["views"] = f.frames.size();
}

void BM_GraspPreprocessing(benchmark::State& state, const std::string& name) {
  const Fixture& f = GetFixture(name);
  for (auto _ : state) benchmark::DoNotOptimize(PreprocessCloud(f.clouds.target));
  state.counters["points_in"] = f.clouds.target.size();
  state.counters["points_out"] = f.target.size();
}

void BM_GraspGeneration(benchmark::State& state, const std::string& name, GraspAlgorithm algorithm,
                        bool use_index) {
  const Fixture& f = GetFixture(name);
  GenerationParams gen = Generation(f, algorithm);
  gen.use_spatial_index = use_index;
  std::size_t n = 0;
  for (auto _ : state) n = GenerateGrasps(f.target, gen).size();
  state.counters["candidates"] = n;
}

void BM_GraspSelection(benchmark::State& state, const std::string& name, GraspAlgorithm algorithm) {
  const Fixture& f = GetFixture(name);
  const auto& candidates = f.candidates[algorithm == GraspAlgorithm::kExact ? 1 : 0];
  const SelectionParams sel = Selection(f);
  std::size_t n = 0;
  for (auto _ : state) {
    auto r = SelectGrasps(f.model, candidates, f.target, f.clouds.obstacles.points, sel);
    n = r ? r->size() : 0;
  }
  state.counters["candidates"] = candidates.size();
  state.counters["admissible"] = n;
}

// All four stages (the seed's "computation time"): acquisition of 4 views → selection.
void BM_GraspPipeline(benchmark::State& state, const std::string& name, GraspAlgorithm algorithm) {
  const Fixture& f = GetFixture(name);
  const GenerationParams gen = Generation(f, algorithm);
  const SelectionParams sel = Selection(f);
  std::size_t n = 0;
  for (auto _ : state) {
    const SegmentedClouds clouds = Acquire(f);
    const auto target = PreprocessCloud(clouds.target);
    const auto candidates = GenerateGrasps(*target, gen);
    auto r = SelectGrasps(f.model, candidates, *target, clouds.obstacles.points, sel);
    n = r ? r->size() : 0;
  }
  state.counters["admissible"] = n;
  SetSeed(state, name);
}

void BM_IcpObjectMotion(benchmark::State& state) {
  const Fixture& f = GetFixture("grasp_concave");
  const Eigen::Isometry3d T = Eigen::Translation3d(0.015, -0.01, 0) *
                              Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ());
  const Eigen::Matrix3Xd moved = T * f.clouds.target.points;
  RegistrationParams params;
  params.planar = true;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        RegisterClouds(f.clouds.target.points, moved, Eigen::Isometry3d::Identity(), params));
  }
  state.counters["points"] = f.clouds.target.size();
}
BENCHMARK(BM_IcpObjectMotion)->Unit(benchmark::kMillisecond);

[[maybe_unused]] const bool kRegistered = [] {
  for (const std::string& name : test::GraspSceneNames()) {
    for (GraspAlgorithm a : {GraspAlgorithm::kApproximated, GraspAlgorithm::kExact}) {
      const std::string tag = name + (a == GraspAlgorithm::kExact ? "/exact" : "/approximated");
      benchmark::RegisterBenchmark(("BM_GraspPipeline/" + tag).c_str(), BM_GraspPipeline, name, a)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("BM_GraspGeneration/" + tag).c_str(), BM_GraspGeneration,
                                   name, a, true)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("BM_GraspGenerationExhaustive/" + tag).c_str(),
                                   BM_GraspGeneration, name, a, false)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("BM_GraspSelection/" + tag).c_str(), BM_GraspSelection, name,
                                   a)
          ->Unit(benchmark::kMillisecond);
    }
    benchmark::RegisterBenchmark(("BM_GraspAcquisition/" + name).c_str(), BM_GraspAcquisition,
                                 name)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_GraspPreprocessing/" + name).c_str(),
                                 BM_GraspPreprocessing, name)
        ->Unit(benchmark::kMillisecond);
  }
  return true;
}();

}  // namespace
}  // namespace youbot::perception
