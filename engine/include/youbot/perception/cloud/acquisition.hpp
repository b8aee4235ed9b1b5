#pragma once
#include <optional>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/perception/cloud/colour_filter.hpp"
#include "youbot/perception/cloud/point_cloud.hpp"

namespace youbot::perception {

/// Tuning of the acquisition stage (seed 5.2).
struct AcquisitionParams {
  double floor_distance = 0.008;   ///< RANSAC inlier distance of the floor plane [m]
  double floor_max_tilt = 0.17;    ///< the floor plane's normal is within this of +z [rad]
  double floor_max_height = 0.05;  ///< the fitted plane passes within this of z = 0 [m]
  double obstacle_voxel = 0.01;    ///< obstacle cloud down-sampled to this voxel edge [m]
                                   ///< (0 = keep every point)
  int min_target_points = 20;      ///< fewer target pixels → kNotFound
  int stride = 1;                  ///< use every stride-th pixel in u and v
  int obstacle_stride = 2;         ///< of those, every n-th in u and v for P_obst (its voxel
                                   ///< grid is coarser than the pixels anyway)
};

/// The two clouds of seed 5.2: the target P (pixels passing the colour filter) and the
/// obstacles P_obst (every other valid pixel, the floor removed by a plane fit), in W.
struct SegmentedClouds {
  PointCloud target;
  PointCloud obstacles;
  Eigen::Vector4d floor_plane = {0, 0, 1, 0};  ///< n·p + d = 0 of the fitted floor, n up
  bool floor_found = false;
};

/// Back-projects an organised RGB-D frame through its intrinsics and pose X_WC and splits it
/// by colour. Depth 0 = no reading.
/// @returns kInvalidArgument for inconsistent image sizes or a bad filter; kNotFound when fewer
///          than min_target_points pixels pass the filter.
core::Expected<SegmentedClouds> AcquireClouds(const core::RgbdFrame& frame,
                                              const ColourFilter& filter,
                                              const AcquisitionParams& params = {});

/// Removes the floor from `cloud` by a RANSAC plane fit (PCL) constrained to near-horizontal
/// planes near z = 0; falls back to z > floor_distance when no such plane is found.
/// @returns the plane (n·p + d = 0) when found.
std::optional<Eigen::Vector4d> RemoveFloor(PointCloud* cloud, const AcquisitionParams& params);

/// Voxel-grid down-sampling (PCL VoxelGrid), keeping view indices (nearest point per voxel).
PointCloud DownsampleCloud(const PointCloud& cloud, double voxel);

}  // namespace youbot::perception
