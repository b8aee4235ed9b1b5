#include "youbot/perception/cloud/preprocessing.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <pcl/features/normal_3d.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include "youbot/perception/cloud/point_index.hpp"
#include "youbot/perception/place/place_planner.hpp"

#include "pcl_conversions.hpp"

namespace youbot::perception {
namespace {

using internal::ToPcl;

Eigen::Matrix3Xd Columns(const Eigen::Matrix3Xd& m, const std::vector<int>& idx) {
  Eigen::Matrix3Xd out(3, static_cast<int>(idx.size()));
  for (std::size_t j = 0; j < idx.size(); ++j) out.col(static_cast<int>(j)) = m.col(idx[j]);
  return out;
}

}  // namespace

PointCloud CompleteByHalfTurn(const PointCloud& cloud, double top_band, int min_top) {
  const Eigen::Index n = cloud.points.cols();
  if (n < 20 || cloud.viewpoints.empty() || cloud.view.size() != static_cast<std::size_t>(n)) {
    return cloud;
  }
  std::vector<double> z(cloud.points.row(2).begin(), cloud.points.row(2).end());
  const auto k = static_cast<std::ptrdiff_t>(z.size() - 1 - z.size() / 50);
  std::nth_element(z.begin(), z.begin() + k, z.end());
  const double top = z[static_cast<std::size_t>(k)];
  std::vector<Eigen::Index> band;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (cloud.points(2, i) >= top - top_band) band.push_back(i);
  }
  if (static_cast<int>(band.size()) < min_top) return cloud;
  // The area centroid of the band's convex hull (PCL): the top rows of the seen sides, also in
  // the band, lie on its outline and do not pull it their way as they would a mean.
  const std::vector<Eigen::Vector2d> hull = CalcHull2d(cloud.points(Eigen::all, band), false, 0.0);
  if (hull.size() < 3) return cloud;
  double area = 0;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    const double cross = a.x() * b.y() - b.x() * a.y();
    area += cross;
    c += cross * (a + b);
  }
  if (std::abs(area) < 1e-8) return cloud;
  c /= 3.0 * area;
  const auto turn = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(2 * c.x() - p.x(), 2 * c.y() - p.y(), p.z());
  };
  PointCloud out = cloud;
  const int views = static_cast<int>(cloud.viewpoints.size());
  for (const Eigen::Vector3d& v : cloud.viewpoints) out.viewpoints.push_back(turn(v));
  out.points.conservativeResize(3, 2 * n);
  out.view.resize(static_cast<std::size_t>(2 * n));
  for (Eigen::Index i = 0; i < n; ++i) {
    out.points.col(n + i) = turn(cloud.points.col(i));
    out.view[static_cast<std::size_t>(n + i)] = cloud.view[static_cast<std::size_t>(i)] + views;
  }
  if (cloud.rgb.size() == static_cast<std::size_t>(n)) {
    out.rgb.insert(out.rgb.end(), cloud.rgb.begin(), cloud.rgb.end());
  }
  return out;
}

std::vector<int> CalcDensityFilter(const Eigen::Matrix3Xd& points, int k, double std_mul) {
  if (points.cols() <= k) {
    std::vector<int> all(points.cols());
    for (int i = 0; i < points.cols(); ++i) all[i] = i;
    return all;
  }
  // PCL's filter is erratum 8's inequality: it keeps d_i ≤ d_avg + std_mul·d_std.
  pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
  sor.setInputCloud(ToPcl(points));
  sor.setMeanK(k);
  sor.setStddevMulThresh(std_mul);
  pcl::Indices kept;
  sor.filter(kept);
  return std::vector<int>(kept.begin(), kept.end());
}

std::vector<int> CalcRadiusFilter(const Eigen::Matrix3Xd& points, double radius, int min_neighbours) {
  if (points.cols() == 0) return {};
  pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
  ror.setInputCloud(ToPcl(points));
  ror.setRadiusSearch(radius);
  ror.setMinNeighborsInRadius(min_neighbours);
  pcl::Indices kept;
  ror.filter(kept);
  return std::vector<int>(kept.begin(), kept.end());
}

std::vector<int> CalcUniformityFilter(const Eigen::Matrix3Xd& points, double min_spacing) {
  const PointIndex index(points);
  std::vector<bool> removed(points.cols(), false);
  std::vector<int> keep;
  for (int i = 0; i < points.cols(); ++i) {
    if (removed[i]) continue;
    keep.push_back(i);
    for (int j : index.FindWithin(points.col(i), min_spacing)) removed[j] = true;
  }
  return keep;
}

Eigen::Matrix3Xd CalcNormals(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& surface,
                             const std::vector<int>& view,
                             const std::vector<Eigen::Vector3d>& viewpoints, int k) {
  YOUBOT_THROW_UNLESS(static_cast<int>(view.size()) == points.cols());
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(ToPcl(points));
  ne.setSearchSurface(ToPcl(surface));
  ne.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
  ne.setKSearch(k);
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);
  Eigen::Matrix3Xd out(3, points.cols());
  for (int i = 0; i < points.cols(); ++i) {
    Eigen::Vector3d n = normals[i].getNormalVector3fMap().cast<double>();
    if (!n.allFinite() || n.norm() < 0.5) {
      out.col(i).setConstant(std::nan(""));
      continue;
    }
    n.normalize();
    const int v = view[i];
    YOUBOT_THROW_UNLESS(v >= 0 && v < static_cast<int>(viewpoints.size()));
    if (n.dot(viewpoints[v] - points.col(i)) < 0) n = -n;  // erratum 10: towards the sensor
    out.col(i) = n;
  }
  return out;
}

Eigen::Matrix3Xd SmoothNormals(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& normals,
                               int k) {
  const PointIndex index(points);
  Eigen::Matrix3Xd out(3, points.cols());
  for (int i = 0; i < points.cols(); ++i) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int j : index.FindNearest(points.col(i), k)) sum += normals.col(j);
    out.col(i) = sum.norm() > 1e-9 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d(normals.col(i));
  }
  return out;
}

core::Expected<OrientedCloud> PreprocessCloud(const PointCloud& cloud,
                                              const PreprocessParams& params) {
  if (static_cast<int>(cloud.view.size()) != cloud.size() || cloud.viewpoints.empty()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "every point needs the index of the viewpoint that saw it");
  }
  const std::vector<int> dense = CalcDensityFilter(cloud.points, params.density_k,
                                                   params.density_std_mul);
  const Eigen::Matrix3Xd dense_points = Columns(cloud.points, dense);
  const std::vector<int> sparse = CalcUniformityFilter(dense_points, params.min_spacing);
  if (static_cast<int>(sparse.size()) < params.normal_k + 1) {
    return core::MakeError(core::ErrorCode::kNotFound,
                           "only " + std::to_string(sparse.size()) +
                               " object points left after filtering",
                           "too_few_points");
  }
  std::vector<int> view(sparse.size());
  for (std::size_t j = 0; j < sparse.size(); ++j) view[j] = cloud.view[dense[sparse[j]]];
  const Eigen::Matrix3Xd points = Columns(dense_points, sparse);
  Eigen::Matrix3Xd normals = CalcNormals(points, dense_points, view, cloud.viewpoints,
                                         params.normal_k);
  std::vector<int> valid;
  for (int i = 0; i < normals.cols(); ++i) {
    if (normals.col(i).allFinite()) valid.push_back(i);
  }
  OrientedCloud out;
  out.points = Columns(points, valid);
  out.normals = Columns(normals, valid);
  if (params.smooth_normals) out.normals = SmoothNormals(out.points, out.normals, params.smooth_k);
  return out;
}

}  // namespace youbot::perception
