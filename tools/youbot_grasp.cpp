// youbot-grasp: the grasp-synthesis stages on a PCD file (contracts: docs/contracts.md).
//   youbot-grasp CLOUD.pcd [--obstacles OBST.pcd] [--colour NAME] [--algorithm approximated|exact]
//                [--gripper-offset M] [--robot X,Y,YAW] [--json]
// Points are in `world` [m]. The PCD's VIEWPOINT (sensor origin) orients the normals; without
// one (views merged from around the object) normals point away from the target's centroid.
// Exit 0 with grasps, 3 with none, 2 on bad input.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/perception/cloud/acquisition.hpp"
#include "youbot/perception/cloud/colour_filter.hpp"
#include "youbot/perception/cloud/preprocessing.hpp"
#include "youbot/perception/grasp/grasp_generation.hpp"
#include "youbot/perception/grasp/grasp_selection.hpp"

namespace {

using namespace youbot;
using Clock = std::chrono::steady_clock;

constexpr int kExitOk = 0, kExitUsage = 2, kExitNoGrasp = 3;

int Usage(const std::string& why) {
  std::cerr << "youbot-grasp: " << why << "\n"
            << "usage: youbot-grasp CLOUD.pcd [--obstacles OBST.pcd] [--colour NAME]\n"
               "                    [--algorithm approximated|exact] [--gripper-offset M]\n"
               "                    [--robot X,Y,YAW] [--json]\n";
  return kExitUsage;
}

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Loaded {
  perception::PointCloud cloud;
  bool has_rgb = false;
  bool has_viewpoint = false;
};

// Reads XYZ or XYZRGB(A) points; NaN points (organised clouds) are dropped.
bool LoadPcd(const std::string& path, Loaded* out, std::string* error) {
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  pcl::PCDReader reader;
  int version = 0;
  if (reader.read(path, blob, origin, orientation, version) < 0) {
    *error = "cannot read PCD file " + path;
    return false;
  }
  bool has_x = false;
  for (const auto& f : blob.fields) {
    if (f.name == "x") has_x = true;
    if (f.name == "rgb" || f.name == "rgba") out->has_rgb = true;
  }
  if (!has_x) {
    *error = path + ": no x/y/z fields";
    return false;
  }
  std::vector<Eigen::Vector3d> pts;
  auto keep = [&](float x, float y, float z) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) return false;
    pts.emplace_back(x, y, z);
    return true;
  };
  if (out->has_rgb) {
    pcl::PointCloud<pcl::PointXYZRGB> cloud;
    pcl::fromPCLPointCloud2(blob, cloud);
    for (const auto& p : cloud) {
      if (keep(p.x, p.y, p.z)) {
        out->cloud.rgb.push_back((std::uint32_t{p.r} << 16) | (std::uint32_t{p.g} << 8) | p.b);
      }
    }
  } else {
    pcl::PointCloud<pcl::PointXYZ> cloud;
    pcl::fromPCLPointCloud2(blob, cloud);
    for (const auto& p : cloud) keep(p.x, p.y, p.z);
  }
  out->cloud.points.resize(3, static_cast<int>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) out->cloud.points.col(static_cast<int>(i)) = pts[i];
  out->cloud.view.assign(pts.size(), 0);
  out->cloud.viewpoints = {origin.head<3>().cast<double>()};
  out->has_viewpoint = origin.head<3>().norm() > 0 || !orientation.matrix().isIdentity();
  return true;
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
  Loaded loaded;
  std::string error;
  if (!LoadPcd(cloud_path, &loaded, &error)) return Usage(error);
  perception::PointCloud target = loaded.cloud;
  perception::PointCloud obstacles;
  obstacles.viewpoints = loaded.cloud.viewpoints;
  obstacles.points.resize(3, 0);
  if (!colour.empty()) {
    const auto filters = perception::MakeDefaultColourFilters();
    const auto it = filters.find(colour);
    if (it == filters.end()) return Usage("unknown colour " + colour);
    if (!loaded.has_rgb) return Usage("--colour needs an XYZRGB cloud");
    // One N × 1 image: the colour conversion runs once over all points.
    std::vector<std::uint8_t> rgb;
    rgb.reserve(3 * loaded.cloud.rgb.size());
    for (std::uint32_t c : loaded.cloud.rgb) {
      rgb.insert(rgb.end(), {std::uint8_t(c >> 16), std::uint8_t((c >> 8) & 0xFF),
                             std::uint8_t(c & 0xFF)});
    }
    const std::vector<std::uint8_t> mask =
        loaded.cloud.empty() ? std::vector<std::uint8_t>{}
                             : perception::CalcColourMask(rgb, loaded.cloud.size(), 1, it->second);
    std::vector<int> in, out;
    for (int i = 0; i < loaded.cloud.size(); ++i) (mask[i] ? in : out).push_back(i);
    target = Subset(loaded.cloud, in);
    obstacles = Subset(loaded.cloud, out);
  }
  if (!obstacles_path.empty()) {
    Loaded more;
    if (!LoadPcd(obstacles_path, &more, &error)) return Usage(error);
    perception::AppendCloud(more.cloud, &obstacles);
  }
  const perception::AcquisitionParams acquisition;
  obstacles = perception::DownsampleCloud(obstacles, acquisition.obstacle_voxel);
  perception::RemoveFloor(&obstacles, acquisition);
  const auto t1 = Clock::now();

  if (!loaded.has_viewpoint) OrientOutwards(&target);

  // Stage 2: pre-processing.
  const auto oriented = perception::PreprocessCloud(target);
  const auto t2 = Clock::now();
  if (!oriented) return Usage("target cloud: " + oriented.error().message);

  // Stages 3 and 4.
  perception::GenerationParams gen;
  gen.algorithm = algorithm == "exact" ? perception::GraspAlgorithm::kExact
                                       : perception::GraspAlgorithm::kApproximated;
  gen.gripper.finger_offset = gripper_offset;
  const std::vector<perception::GraspCandidate> candidates = perception::GenerateGrasps(*oriented, gen);
  const auto t3 = Clock::now();
  perception::SelectionParams sel;
  sel.gripper = gen.gripper;
  sel.X_WB_now = robot;
  const auto grasps = perception::SelectGrasps(engine::MakeYoubotArmModel(), candidates, *oriented,
                                               obstacles.points, sel);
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
    std::cout << "target points: " << target.size() << " (" << oriented->size()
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
