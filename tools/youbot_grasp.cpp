// youbot-grasp: the grasp-synthesis stages on a PCD file (contracts: docs/contracts.md).
//   youbot-grasp CLOUD.pcd [--obstacles OBST.pcd] [--colour NAME] [--algorithm approximated|exact]
//                [--gripper-offset M] [--robot X,Y,YAW] [--json]
// Points are in `world` [m]. The PCD's VIEWPOINT (sensor origin) orients the normals; without
// one (views merged from around the object) normals point away from the target's centroid.
// Exit 0 with grasps, 3 with none (also when too few target points are left, e.g. no point of
// --colour), 2 on bad input (with --json also {"error":{"code","message","details"}} on stdout).
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/perception/cloud/acquisition.hpp"
#include "youbot/perception/cloud/colour_filter.hpp"
#include "youbot/perception/cloud/pcd_format.hpp"
#include "youbot/perception/cloud/preprocessing.hpp"
#include "youbot/perception/grasp/grasp_generation.hpp"
#include "youbot/perception/grasp/grasp_selection.hpp"

namespace {

using namespace youbot;
using Clock = std::chrono::steady_clock;

constexpr int kExitOk = 0, kExitUsage = 2, kExitNoGrasp = 3;

bool g_json = false;  // --json: failures are also a JSON error object on stdout

// Bad input: the reason on stderr (and, with --json, {"error":{"code","message","details"}} on
// stdout), exit 2. `usage` adds the usage text.
int Fail(const core::Error& error, const nlohmann::json& details, bool usage) {
  std::cerr << "youbot-grasp: " << error.message << "\n";
  if (usage) {
    std::cerr << "usage: youbot-grasp CLOUD.pcd [--obstacles OBST.pcd] [--colour NAME]\n"
                 "                    [--algorithm approximated|exact] [--gripper-offset M]\n"
                 "                    [--robot X,Y,YAW] [--json]\n";
  }
  if (g_json) {
    nlohmann::json d = details;
    if (!error.condition.empty()) d["condition"] = error.condition;
    const nlohmann::json out = {{"error", {{"code", std::string(core::to_string(error.code))},
                                           {"message", error.message},
                                           {"details", d}}}};
    // Replace, not throw, on invalid UTF-8 (a file name, say).
    std::cout << out.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << std::endl;
  }
  return kExitUsage;
}

int Usage(const std::string& why) {
  return Fail(core::Error{core::ErrorCode::kInvalidArgument, why, ""}, nlohmann::json::object(),
              true);
}

int BadFile(const std::string& path, const core::Error& error) {
  return Fail(error, {{"file", path}}, false);
}

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// Reads and parses a PCD file. perception::ParsePcd validates the header before it reads any
// data (PCL 1.13's reader crashed on an empty file or random bytes): XYZ or XYZRGB(A), ascii,
// binary or binary_compressed; NaN points (organised clouds) are dropped.
core::Expected<perception::PcdCloud> ReadPcd(const std::string& path) {
  constexpr std::uintmax_t kMaxFileBytes = std::uintmax_t{2} << 30;  // 2 GiB: ~100 M XYZRGB points
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return core::MakeError(core::ErrorCode::kNotFound,
                           "cannot read " + path + ": " +
                               (std::filesystem::exists(path, ec) ? "not a regular file"
                                                                  : "no such file"));
  }
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxFileBytes) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           path + ": " + (ec ? ec.message() : "larger than 2 GiB"), "file_size");
  }
  std::ifstream in(path, std::ios::binary);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (!in || !in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) {
    return core::MakeError(core::ErrorCode::kNotFound, "cannot read " + path);
  }
  auto cloud = perception::ParsePcd(bytes);
  if (!cloud) cloud.error().message = path + ": " + cloud.error().message;
  return cloud;
}

// Without a VIEWPOINT in the file (merged views from around the object), each normal is
// oriented away from the target's centroid: right for convex objects.
void OrientOutwards(perception::PointCloud* c) {
  if (c->empty()) return;
  const Eigen::Vector3d centre = c->points.rowwise().mean();
  c->viewpoints.clear();
  c->view.clear();
  for (int i = 0; i < c->size(); ++i) {
    c->viewpoints.push_back(2 * c->points.col(i) - centre);
    c->view.push_back(i);
  }
}

perception::PointCloud Subset(const perception::PointCloud& c, const std::vector<int>& idx) {
  perception::PointCloud out;
  out.viewpoints = c.viewpoints;
  out.points.resize(3, static_cast<int>(idx.size()));
  for (std::size_t j = 0; j < idx.size(); ++j) {
    out.points.col(static_cast<int>(j)) = c.points.col(idx[j]);
    out.view.push_back(c.view[idx[j]]);
    if (!c.rgb.empty()) out.rgb.push_back(c.rgb[idx[j]]);
  }
  return out;
}

nlohmann::json ToJson(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json ToJson(const perception::ScoredGrasp& g) {
  nlohmann::json j = {{"position", ToJson(g.grasp.position)},
                      {"approach", ToJson(g.grasp.approach)},
                      {"closing", ToJson(g.grasp.closing)},
                      {"opening", g.grasp.opening},
                      {"score", g.score},
                      {"vertical", g.grasp.vertical},
                      {"phase", g.grasp.phase},
                      {"s_com", g.s_com},
                      {"s_ecom", g.s_ecom},
                      {"s_contact", g.s_contact},
                      {"s_rm", g.s_rm},
                      {"pregrasp_position", ToJson(g.X_WE_pregrasp.translation())}};
  const auto& q = g.configuration.q;
  j["configuration"] = {{"base", {{"x", g.configuration.base.x},
                                  {"y", g.configuration.base.y},
                                  {"yaw", g.configuration.base.yaw}}},
                        {"joints", {q[0], q[1], q[2], q[3], q[4]}}};
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cloud_path, obstacles_path, colour, algorithm = "approximated";
  double gripper_offset = 0.02;
  core::Pose2d robot;
  bool json = false;
  // --json anywhere: a usage error found before it is reached is reported as JSON too.
  for (int i = 1; i < argc; ++i) g_json = g_json || std::string(argv[i]) == "--json";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (arg == "--json") {
      json = true;
    } else if (arg == "--obstacles") {
      if (!value(&obstacles_path)) return Usage("--obstacles needs a file");
    } else if (arg == "--colour" || arg == "--color") {
      if (!value(&colour)) return Usage("--colour needs a name");
    } else if (arg == "--algorithm") {
      if (!value(&algorithm) || (algorithm != "approximated" && algorithm != "exact")) {
        return Usage("--algorithm must be approximated or exact");
      }
    } else if (arg == "--gripper-offset") {
      if (!value(&v)) return Usage("--gripper-offset needs a value");
      try {
        gripper_offset = std::stod(v);
      } catch (...) {
        return Usage("--gripper-offset: not a number: " + v);
      }
      if (!(gripper_offset >= 0 && gripper_offset <= 0.1)) {
        return Usage("--gripper-offset must be within [0, 0.1] m");
      }
    } else if (arg == "--robot") {
      if (!value(&v)) return Usage("--robot needs X,Y,YAW");
      if (std::sscanf(v.c_str(), "%lf,%lf,%lf", &robot.x, &robot.y, &robot.yaw) != 3) {
        return Usage("--robot must be X,Y,YAW");
      }
    } else if (arg == "-h" || arg == "--help") {
      Usage("grasp synthesis on a point cloud");
      return kExitOk;
    } else if (!arg.empty() && arg[0] == '-') {
      return Usage("unknown option " + arg);
    } else if (cloud_path.empty()) {
      cloud_path = arg;
    } else {
      return Usage("more than one cloud file");
    }
  }
  if (cloud_path.empty()) return Usage("missing CLOUD.pcd");

  // Stage 1: acquisition (read, colour segmentation, floor removal).
  const auto t0 = Clock::now();
  const core::Expected<perception::PcdCloud> loaded = ReadPcd(cloud_path);
  if (!loaded) return BadFile(cloud_path, loaded.error());
  perception::PointCloud target = loaded->cloud;
  perception::PointCloud obstacles;
  obstacles.viewpoints = loaded->cloud.viewpoints;
  obstacles.points.resize(3, 0);
  if (!colour.empty()) {
    const auto filters = perception::MakeDefaultColourFilters();
    const auto it = filters.find(colour);
    if (it == filters.end()) return Usage("unknown colour " + colour);
    if (!loaded->has_rgb) return Usage("--colour needs an XYZRGB cloud");
    // One N × 1 image: the colour conversion runs once over all points.
    std::vector<std::uint8_t> rgb;
    rgb.reserve(3 * loaded->cloud.rgb.size());
    for (std::uint32_t c : loaded->cloud.rgb) {
      rgb.insert(rgb.end(), {std::uint8_t(c >> 16), std::uint8_t((c >> 8) & 0xFF),
                             std::uint8_t(c & 0xFF)});
    }
    const std::vector<std::uint8_t> mask =
        loaded->cloud.empty()
            ? std::vector<std::uint8_t>{}
            : perception::CalcColourMask(rgb, loaded->cloud.size(), 1, it->second);
    std::vector<int> in, out;
    for (int i = 0; i < loaded->cloud.size(); ++i) (mask[i] ? in : out).push_back(i);
    target = Subset(loaded->cloud, in);
    obstacles = Subset(loaded->cloud, out);
  }
  if (!obstacles_path.empty()) {
    const core::Expected<perception::PcdCloud> more = ReadPcd(obstacles_path);
    if (!more) return BadFile(obstacles_path, more.error());
    perception::AppendCloud(more->cloud, &obstacles);
  }
  const perception::AcquisitionParams acquisition;
  obstacles = perception::DownsampleCloud(obstacles, acquisition.obstacle_voxel);
  perception::RemoveFloor(&obstacles, acquisition);
  const auto t1 = Clock::now();

  if (!loaded->has_viewpoint) OrientOutwards(&target);

  // Stage 2: pre-processing.
  const auto oriented = perception::PreprocessCloud(target);
  const auto t2 = Clock::now();

  // Stages 3 and 4.
  perception::GenerationParams gen;
  gen.algorithm = algorithm == "exact" ? perception::GraspAlgorithm::kExact
                                       : perception::GraspAlgorithm::kApproximated;
  gen.gripper.finger_offset = gripper_offset;
  // Too few target points (e.g. no pixel of --colour) is a cloud without a grasp (exit 3), not
  // bad input: the stages after pre-processing are skipped and report its error.
  std::vector<perception::GraspCandidate> candidates;
  if (oriented) candidates = perception::GenerateGrasps(*oriented, gen);
  const auto t3 = Clock::now();
  perception::SelectionParams sel;
  sel.gripper = gen.gripper;
  sel.X_WB_now = robot;
  core::Expected<std::vector<perception::ScoredGrasp>> grasps;
  if (oriented) {
    grasps = perception::SelectGrasps(engine::MakeYoubotArmModel(), candidates, *oriented,
                                      obstacles.points, sel);
  } else {
    const core::Error& e = oriented.error();
    grasps = tl::unexpected(core::Error{e.code, "target cloud: " + e.message, e.condition});
  }
  const auto t4 = Clock::now();

  const std::size_t n = grasps ? grasps->size() : 0;
  if (json) {
    nlohmann::json out;
    out["admissible"] = n;
    out["best"] = n ? ToJson(grasps->front()) : nlohmann::json(nullptr);
    out["grasps"] = nlohmann::json::array();
    for (std::size_t i = 0; i < n; ++i) out["grasps"].push_back(ToJson((*grasps)[i]));
    out["candidates"] = candidates.size();
    out["timings_ms"] = {{"acquisition", Ms(t0, t1)},
                         {"preprocessing", Ms(t1, t2)},
                         {"generation", Ms(t2, t3)},
                         {"selection", Ms(t3, t4)}};
    if (!grasps) {
      out["error"] = {{"code", std::string(core::to_string(grasps.error().code))},
                      {"message", grasps.error().message}};
    }
    std::cout << out.dump() << std::endl;
  } else {
    std::cout << "target points: " << target.size() << " (" << (oriented ? oriented->size() : 0)
              << " after pre-processing), obstacle points: " << obstacles.size() << "\n"
              << "candidates (" << algorithm << "): " << candidates.size() << "\n"
              << "admissible: " << n << "\n";
    if (n) {
      const auto& b = grasps->front();
      const Eigen::IOFormat f(5, 0, ", ", ", ", "", "", "[", "]");
      std::cout << "best: position " << b.grasp.position.transpose().format(f) << " approach "
                << b.grasp.approach.transpose().format(f) << " closing "
                << b.grasp.closing.transpose().format(f) << " opening " << b.grasp.opening
                << " m score " << b.score << (b.grasp.vertical ? " (vertical)" : "") << "\n";
    } else {
      std::cout << "no grasp: " << grasps.error().message << "\n";
    }
    std::cout << "timings_ms: acquisition " << Ms(t0, t1) << ", preprocessing " << Ms(t1, t2)
              << ", generation " << Ms(t2, t3) << ", selection " << Ms(t3, t4) << "\n";
  }
  return n ? kExitOk : kExitNoGrasp;
}
