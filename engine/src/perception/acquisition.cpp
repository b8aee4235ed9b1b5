#include "youbot/perception/cloud/acquisition.hpp"

#include <cmath>
#include <string>
#include <unordered_map>

#include <pcl/ModelCoefficients.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "pcl_conversions.hpp"

namespace youbot::perception {
namespace {

using internal::ToPcl;

PointCloud Select(const PointCloud& cloud, const std::vector<int>& keep) {
  PointCloud out;
  out.viewpoints = cloud.viewpoints;
  out.points.resize(3, static_cast<int>(keep.size()));
  for (std::size_t j = 0; j < keep.size(); ++j) {
    out.points.col(static_cast<int>(j)) = cloud.points.col(keep[j]);
    out.view.push_back(cloud.view[keep[j]]);
    if (!cloud.rgb.empty()) out.rgb.push_back(cloud.rgb[keep[j]]);
  }
  return out;
}

}  // namespace

PointCloud DownsampleCloud(const PointCloud& cloud, double voxel) {
  if (voxel <= 0 || cloud.empty()) return cloud;
  // One real point per occupied voxel (the first seen), so view indices and colours stay valid;
  // a hash of the voxel key is O(n), where PCL's VoxelGrid would give synthetic centroids.
  std::unordered_map<std::uint64_t, int> first;
  first.reserve(cloud.points.cols());
  std::vector<int> keep;
  const double inv = 1.0 / voxel;
  for (int i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.points.col(i) * inv;
    const auto key = [](double x) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(x)) + (1 << 20)) &
             0x1FFFFF;
    };
    const std::uint64_t k = key(p.x()) | (key(p.y()) << 21) | (key(p.z()) << 42);
    if (first.emplace(k, i).second) keep.push_back(i);
  }
  return Select(cloud, keep);
}

std::optional<Eigen::Vector4d> RemoveFloor(PointCloud* cloud, const AcquisitionParams& params) {
  std::optional<Eigen::Vector4d> plane;
  if (cloud->size() >= 3) {
    pcl::SACSegmentation<pcl::PointXYZ> seg;
    seg.setOptimizeCoefficients(true);
    seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    seg.setMethodType(pcl::SAC_RANSAC);
    seg.setAxis(Eigen::Vector3f::UnitZ());
    seg.setEpsAngle(params.floor_max_tilt);
    seg.setDistanceThreshold(params.floor_distance);
    seg.setMaxIterations(100);
    // The floor dominates the view: fit on an evenly strided subset of at most ~3000 points,
    // then classify every point by the plane.
    const int stride = std::max(1, cloud->size() / 3000);
    Eigen::Matrix3Xd sample(3, (cloud->size() + stride - 1) / stride);
    for (int i = 0, j = 0; i < cloud->size(); i += stride, ++j) sample.col(j) = cloud->points.col(i);
    seg.setInputCloud(ToPcl(sample));
    pcl::ModelCoefficients coefficients;
    pcl::PointIndices inliers;
    seg.segment(inliers, coefficients);
    if (coefficients.values.size() == 4 && !inliers.indices.empty()) {
      Eigen::Vector4d c(coefficients.values[0], coefficients.values[1], coefficients.values[2],
                        coefficients.values[3]);
      const double norm = c.head<3>().norm();
      if (norm > 0) c /= (c.z() < 0 ? -norm : norm);
      if (std::abs(c[3]) < params.floor_max_height) plane = c;
    }
  }
  std::vector<int> keep;
  for (int i = 0; i < cloud->size(); ++i) {
    const Eigen::Vector3d p = cloud->points.col(i);
    const double h = plane ? plane->head<3>().dot(p) + (*plane)[3] : p.z();
    if (h > params.floor_distance) keep.push_back(i);
  }
  *cloud = Select(*cloud, keep);
  return plane;
}

core::Expected<SegmentedClouds> AcquireClouds(const core::RgbdFrame& frame,
                                              const ColourFilter& filter,
                                              const AcquisitionParams& params) {
  const core::CameraIntrinsics& K = frame.intrinsics;
  const std::size_t n = static_cast<std::size_t>(std::max(0, K.width)) * std::max(0, K.height);
  if (n == 0 || frame.depth.size() != n || frame.rgb.size() != 3 * n || !(K.fx > 0) ||
      !(K.fy > 0)) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "RGB-D frame: image sizes do not match the intrinsics");
  }
  if (auto ok = ValidateColourFilter(filter); !ok) return tl::unexpected(ok.error());
  const std::vector<std::uint8_t> mask = CalcColourMask(frame.rgb, K.width, K.height, filter);
  const int stride = std::max(1, params.stride);
  std::vector<Eigen::Vector3d> target, other;
  std::vector<std::uint32_t> target_rgb, other_rgb;
  const int obstacle_stride = std::max(1, params.obstacle_stride);
  other.reserve(n / (stride * stride * obstacle_stride * obstacle_stride) + 1);
  other_rgb.reserve(other.capacity());
  for (int v = 0; v < K.height; v += stride) {
    for (int u = 0; u < K.width; u += stride) {
      const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
      const double z = frame.depth[i];
      if (!(z > 0) || !std::isfinite(z)) continue;
      if (!mask[i] && ((u / stride) % obstacle_stride || (v / stride) % obstacle_stride)) continue;
      const Eigen::Vector3d p_W =
          frame.X_WC * Eigen::Vector3d((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
      const std::uint32_t rgb = (std::uint32_t{frame.rgb[3 * i]} << 16) |
                                (std::uint32_t{frame.rgb[3 * i + 1]} << 8) | frame.rgb[3 * i + 2];
      if (mask[i]) {
        target.push_back(p_W);
        target_rgb.push_back(rgb);
      } else {
        other.push_back(p_W);
        other_rgb.push_back(rgb);
      }
    }
  }
  if (static_cast<int>(target.size()) < params.min_target_points) {
    return core::MakeError(core::ErrorCode::kNotFound,
                           "only " + std::to_string(target.size()) +
                               " pixels with depth pass the colour filter (need " +
                               std::to_string(params.min_target_points) + ")",
                           "target_not_visible");
  }
  auto to_cloud = [&](const std::vector<Eigen::Vector3d>& pts, std::vector<std::uint32_t> rgb) {
    PointCloud c;
    c.points.resize(3, static_cast<int>(pts.size()));
    for (std::size_t j = 0; j < pts.size(); ++j) c.points.col(static_cast<int>(j)) = pts[j];
    c.view.assign(pts.size(), 0);
    c.viewpoints = {frame.X_WC.translation()};
    c.rgb = std::move(rgb);
    return c;
  };
  SegmentedClouds out;
  out.target = to_cloud(target, std::move(target_rgb));
  out.obstacles = to_cloud(other, std::move(other_rgb));
  // Fit the floor on a coarse sample (fast, and the plane does not need every point).
  out.obstacles = DownsampleCloud(out.obstacles, params.obstacle_voxel);
  if (auto plane = RemoveFloor(&out.obstacles, params)) {
    out.floor_plane = *plane;
    out.floor_found = true;
  }
  return out;
}

}  // namespace youbot::perception
