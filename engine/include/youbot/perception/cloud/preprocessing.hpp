#pragma once
#include "youbot/core/error.hpp"
#include "youbot/perception/cloud/point_cloud.hpp"

namespace youbot::perception {

/// Tuning of the pre-processing stage (seed 5.3, errata 8–10).
struct PreprocessParams {
  int density_k = 10;            ///< K of the density filter (5.1)
  double density_std_mul = 3.0;  ///< keep d_i < d_avg + mul·d_std (erratum 8)
  double min_spacing = 0.004;    ///< uniformity filter: no two kept points closer [m] (erratum 9)
  int normal_k = 12;             ///< neighbours of the PCA normal (erratum 10)
  bool smooth_normals = false;   ///< average normals over smooth_k neighbours (5.7)
  int smooth_k = 6;
};

/// Density filter (5.4 corrected, PCL StatisticalOutlierRemoval): indices of the points kept.
std::vector<int> CalcDensityFilter(const Eigen::Matrix3Xd& points, int k, double std_mul);

/// Radius filter (PCL RadiusOutlierRemoval): indices of the points with at least
/// `min_neighbours` others within `radius` [m]. Obstacle points: a lone floor pixel that depth
/// noise lifted above the floor fit's threshold goes, surfaces stay.
std::vector<int> CalcRadiusFilter(const Eigen::Matrix3Xd& points, double radius, int min_neighbours);

/// Uniformity filter (5.5 corrected): a greedy Poisson-disk subset in which no two points are
/// closer than min_spacing, visiting points in index order (k-d tree radius queries).
std::vector<int> CalcUniformityFilter(const Eigen::Matrix3Xd& points, double min_spacing);

/// Unit PCA normals (PCL NormalEstimation over k neighbours of `surface`) at `points`, each
/// flipped to face viewpoint[view[i]]. @pre view.size() == points.cols()
Eigen::Matrix3Xd CalcNormals(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& surface,
                             const std::vector<int>& view,
                             const std::vector<Eigen::Vector3d>& viewpoints, int k);

/// Normal smoothing (5.7): mean of the k nearest normals, renormalised.
Eigen::Matrix3Xd SmoothNormals(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& normals,
                               int k);

/// Symmetric completion of an object seen from few sides (after Bohg et al., "Mind the gap",
/// ICRA 2011, who mirror the cloud about a vertical plane through the object's centre): the
/// cloud turned half a turn about the vertical axis through the centre of its top: the area
/// centroid of the convex hull of the points within top_band of its 98th-percentile z (the
/// centre of a box's, a can's or a lying block's top, seen whole from above). The copy is appended, each point with its
/// view's viewpoint turned likewise, so that its normals face outwards. A box seen on two
/// adjacent faces gets the two opposite ones; a ball, a can, a lying block the side never seen.
/// @returns the cloud unchanged when it has fewer than 20 points, no viewpoints, or fewer than
///          min_top points in the top band.
PointCloud CompleteByHalfTurn(const PointCloud& cloud, double top_band = 0.003, int min_top = 10);

/// The whole stage: density filter → uniformity filter → normals (estimated on the
/// density-filtered cloud, so spacing does not degrade them) → optional smoothing.
/// @returns kInvalidArgument when the cloud has no viewpoints for its points; kNotFound when
///          fewer than normal_k + 1 points survive.
core::Expected<OrientedCloud> PreprocessCloud(const PointCloud& cloud,
                                              const PreprocessParams& params = {});

}  // namespace youbot::perception
