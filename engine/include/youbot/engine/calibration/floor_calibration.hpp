#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "youbot/core/error.hpp"

namespace youbot::engine {

/// Tuning of the camera calibration from a floor scan (seed appendix C, with roll and RANSAC).
struct FloorCalibrationParams {
  double inlier_distance = 0.015;  ///< RANSAC inlier band around a candidate floor plane [m]
  double refine_sigmas = 3.0;      ///< refit on points within this many RMS of the plane
  int refine_rounds = 3;
  int max_iterations = 500;     ///< RANSAC samples (fewer when the inlier ratio is high)
  double confidence = 0.999;    ///< RANSAC stops when a better plane is this unlikely
  double nominal_pitch = 0.61;  ///< mount prior: pitch down [rad] (35°) …
  double max_deviation = 0.52;  ///< … candidate floors whose normal is further than this
                                ///< from the prior's are rejected (walls) [rad]
  int min_inliers = 200;
  unsigned seed = 42;
};

/// The camera's pose relative to the floor: what a floor scan can observe.
struct FloorCalibration {
  double height = 0;  ///< optical centre above the floor [m] (the seed's z_C)
  double pitch = 0;   ///< rotation about the base's +y: positive looks down [rad] (β_C)
  double roll = 0;    ///< rotation about the base's +x (the forward axis) [rad]
  Eigen::Vector3d n_C = -Eigen::Vector3d::UnitY();  ///< floor normal (up), in C
  int inliers = 0;                                  ///< floor points used
  double rms = 0;  ///< RMS distance of those points from the plane [m]
};

/// Height, pitch and roll of a depth camera from points of a scan in its optical frame C
/// (x right, y down, z forward), 3×N [m]: RANSAC plane (hand-written, seeded) over candidate
/// floors near the mount prior, then iterative least-squares refits (PCA). Objects in view are
/// outliers. R_BC = Rz(yaw)·Ry(pitch)·Rx(roll)·R_BC0, R_BC0 the optical-to-body rotation.
/// @returns kInvalidArgument for fewer than 3 finite points; kNotFound when no plane with
///          min_inliers lies within max_deviation of the prior.
core::Expected<FloorCalibration> SolveFloorCalibration(const FloorCalibrationParams& params,
                                                       const Eigen::Matrix3Xd& p_C);

/// Pose X_BC of the optical frame in base_footprint B from a calibration and the mount's
/// unobservable part: position (x, y) on the base [m] and yaw [rad].
Eigen::Isometry3d CalcCameraPose(const FloorCalibration& calibration, double x, double y,
                                 double yaw = 0);

/// The optical-to-body rotation R_BC0 (camera level, looking along +x of B).
Eigen::Matrix3d CalcOpticalToBodyRotation();

}  // namespace youbot::engine
