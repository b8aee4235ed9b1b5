#pragma once
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace youbot::perception {

/// A set of points in `world` [m], each remembering which viewpoint saw it (for orienting
/// normals towards the sensor, seed 5.3.3 / erratum 10).
struct PointCloud {
  Eigen::Matrix3Xd points;               ///< 3 × N, in W [m]
  std::vector<int> view;                 ///< N entries: index into viewpoints
  std::vector<Eigen::Vector3d> viewpoints;  ///< camera optical centres p_WC [m]
  std::vector<std::uint32_t> rgb;        ///< optional, N entries 0xRRGGBB (empty = none)

  int size() const { return static_cast<int>(points.cols()); }
  bool empty() const { return points.cols() == 0; }
};

/// Points with unit outward surface normals (both in W), ready for grasp generation.
struct OrientedCloud {
  Eigen::Matrix3Xd points;   ///< 3 × N [m]
  Eigen::Matrix3Xd normals;  ///< 3 × N, unit, pointing towards the viewpoint(s)
  int size() const { return static_cast<int>(points.cols()); }
  bool empty() const { return points.cols() == 0; }
};

/// Appends b to a (viewpoints concatenated, view indices shifted).
void AppendCloud(const PointCloud& b, PointCloud* a);

/// Centroid p_COM (seed 5.13) and bounding-box centre p_ECOM (5.14) of a non-empty cloud.
Eigen::Vector3d CalcCentroid(const Eigen::Matrix3Xd& points);
Eigen::Vector3d CalcBoundingBoxCentre(const Eigen::Matrix3Xd& points);

}  // namespace youbot::perception
