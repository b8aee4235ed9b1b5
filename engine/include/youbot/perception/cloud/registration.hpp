#pragma once
#include <vector>

#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/perception/cloud/point_cloud.hpp"

namespace youbot::perception {

/// Tuning of the point-cloud registration of seed 6.3 (PCL ICP / GICP).
struct RegistrationParams {
  bool generalized = false;           ///< GICP instead of point-to-point ICP in the coarse pass
  bool fine_generalized = true;       ///< GICP (plane-to-plane) in the fine pass
  /// Planar motion only (x, y, yaw: odometry errors, objects sliding on a support), PCL's
  /// TransformationEstimation2D; overrides `generalized` for both passes.
  bool planar = false;
  double max_correspondence = 0.05;   ///< first (coarse) pass [m]
  double fine_correspondence = 0.008; ///< second pass, from the first's result [m]
  int max_iterations = 80;            ///< per pass
  double transformation_epsilon = 1e-10;
  double voxel = 0.0;                 ///< down-sample both clouds first [m] (0 = no)
  int outlier_k = 10;                 ///< density filter (5.4) on both clouds first (0 = no):
                                      ///< flying pixels at edges bias the fit
  double max_fitness = 1e-4;          ///< mean squared correspondence distance accepted [m²]
  /// Plausibility (MergeViews): a correction that moves the source centroid farther than this,
  /// or rotates by more, is an ICP mismatch (symmetric objects, little overlap) [m], [rad].
  double max_correction_translation = 0.05;
  double max_correction_rotation = 0.2;
  /// MergeViews only: > 0 searches correspondences in (x, y, z, w·n) with each view's PCA
  /// normals (oriented to its sensor), so a point only matches points of like surface
  /// orientation. Partial views of a small symmetric object (a cube seen from two sides) are
  /// otherwise pulled round its corners: point-to-point ICP finds the 90° turn that lays one
  /// view's two faces onto the other's. [m per unit of normal difference]
  double normal_weight = 0.0;
  int normal_k = 10;                  ///< neighbours of those normals
  /// Oriented mode: the coarse pass is a maximum-consensus search over planar motions within
  /// ±search_translation and ±search_rotation of the odometry (0 = ICP at max_correspondence
  /// instead), at search_step / search_yaw_step and then half of them; ICP at
  /// fine_correspondence refines it. [m], [rad]
  double search_translation = 0.0;
  double search_rotation = 0.07;
  double search_step = 0.004;
  double search_yaw_step = 0.0175;
  double min_overlap = 0.2;           ///< oriented mode: share of the source points that must
                                      ///< find a partner within fine_correspondence
};

struct Registration {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  ///< maps source points onto reference
  double fitness = 0;   ///< mean squared distance of the matched points [m²]
};

/// Finds T with reference ≈ T·source (6.1), starting from `initial` (odometry).
/// @returns kInvalidArgument for fewer than 10 points in either cloud; kNotFound when ICP does
///          not converge or its fitness exceeds max_fitness.
core::Expected<Registration> RegisterClouds(const Eigen::Matrix3Xd& reference,
                                            const Eigen::Matrix3Xd& source,
                                            const Eigen::Isometry3d& initial,
                                            const RegistrationParams& params = {});

/// Merges views of one object taken from several poses (step 3 of the task chart): every view
/// is registered to the merge so far (its points are already in W through odometry, so the
/// initial guess is the identity) and appended. A view whose registration fails or is
/// implausible (RegistrationParams::max_correction_*) is appended unregistered when
/// `keep_unregistered`, else skipped.
/// @returns the merged cloud and the correction applied to each view (identity for view 0).
struct MergedCloud {
  PointCloud cloud;
  std::vector<Eigen::Isometry3d> corrections;
};
core::Expected<MergedCloud> MergeViews(const std::vector<PointCloud>& views,
                                       const RegistrationParams& params = {},
                                       bool keep_unregistered = true);

/// The grasp update of seed 6.3 (6.3): `steps[i]` is the registration of cloud i+1 (source)
/// onto cloud i (reference), P_i ≈ steps[i]·P_{i+1}. A grasp X_WG chosen on cloud 0 follows the
/// object to cloud n as (steps[0]·…·steps[n−1])⁻¹·X_WG. (The seed prints the product without
/// the inverse; that moves the grasp the wrong way when the clouds are registered as in (6.1).)
Eigen::Isometry3d UpdateGraspPose(const std::vector<Eigen::Isometry3d>& steps,
                                  const Eigen::Isometry3d& X_WG);

}  // namespace youbot::perception
