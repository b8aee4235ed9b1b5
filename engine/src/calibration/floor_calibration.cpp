#include "youbot/engine/calibration/floor_calibration.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace youbot::engine {
namespace {

using Eigen::Vector3d;

// Floor normal (up) in C for a mount with this pitch and roll (see CalcCameraPose).
Vector3d NormalInCamera(double pitch, double roll) {
  return {-std::sin(roll) * std::cos(pitch), -std::cos(roll) * std::cos(pitch), -std::sin(pitch)};
}

struct Plane {
  Vector3d n = Vector3d::UnitZ();  // unit, pointing to the camera's side
  double d = 0;                    // n·p + d = 0; d = height of the camera above the plane
};

// Least-squares plane (PCA) through the points whose indices are given, oriented like `like`.
Plane FitPlane(const Eigen::Matrix3Xd& p, const std::vector<int>& idx, const Vector3d& like) {
  Vector3d mean = Vector3d::Zero();
  for (int i : idx) mean += p.col(i);
  mean /= static_cast<double>(idx.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : idx) {
    const Vector3d q = p.col(i) - mean;
    cov += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Plane plane;
  plane.n = eig.eigenvectors().col(0);  // smallest eigenvalue
  if (plane.n.dot(like) < 0) plane.n = -plane.n;
  plane.d = -plane.n.dot(mean);
  return plane;
}

}  // namespace

Eigen::Matrix3d CalcOpticalToBodyRotation() {
  Eigen::Matrix3d R;
  // Columns: x_C = −y_B (right), y_C = −z_B (down), z_C = x_B (forward).
  R << 0, 0, 1,  //
      -1, 0, 0,  //
      0, -1, 0;
  return R;
}

Eigen::Isometry3d CalcCameraPose(const FloorCalibration& c, double x, double y, double yaw) {
  Eigen::Isometry3d X_BC = Eigen::Isometry3d::Identity();
  X_BC.linear() =
      (Eigen::AngleAxisd(yaw, Vector3d::UnitZ()) * Eigen::AngleAxisd(c.pitch, Vector3d::UnitY()) *
       Eigen::AngleAxisd(c.roll, Vector3d::UnitX()))
          .toRotationMatrix() *
      CalcOpticalToBodyRotation();
  X_BC.translation() = Vector3d(x, y, c.height);
  return X_BC;
}

core::Expected<FloorCalibration> SolveFloorCalibration(const FloorCalibrationParams& params,
                                                       const Eigen::Matrix3Xd& p_C) {
  // Valid readings only: finite and in front of the camera (depth 0 = no reading).
  std::vector<int> valid;
  valid.reserve(p_C.cols());
  for (int i = 0; i < p_C.cols(); ++i) {
    if (p_C.col(i).allFinite() && p_C(2, i) > 0) valid.push_back(i);
  }
  if (valid.size() < 3) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "floor scan has " + std::to_string(valid.size()) + " valid points");
  }
  const Vector3d n_prior = NormalInCamera(params.nominal_pitch, 0);
  const double cos_max = std::cos(params.max_deviation);
  std::mt19937 rng(params.seed);
  std::uniform_int_distribution<size_t> pick(0, valid.size() - 1);
  const int n_valid = static_cast<int>(valid.size());

  // RANSAC over candidate floors (normal near the prior, camera above the plane).
  Plane best;
  int best_count = 0;
  int iterations = params.max_iterations;
  for (int it = 0; it < iterations; ++it) {
    const Vector3d a = p_C.col(valid[pick(rng)]);
    const Vector3d b = p_C.col(valid[pick(rng)]);
    const Vector3d c = p_C.col(valid[pick(rng)]);
    Vector3d n = (b - a).cross(c - a);
    const double norm = n.norm();
    if (norm < 1e-9) continue;
    n /= norm;
    if (n.dot(n_prior) < 0) n = -n;
    if (n.dot(n_prior) < cos_max) continue;
    const double d = -n.dot(a);
    if (d <= 0) continue;  // the camera must be above its floor
    int count = 0;
    for (int i : valid) count += std::abs(n.dot(p_C.col(i)) + d) < params.inlier_distance;
    if (count > best_count) {
      best_count = count;
      best = {n, d};
      // Adaptive number of samples for the wanted confidence.
      const double w = static_cast<double>(count) / n_valid;
      const double k = std::log(1 - params.confidence) / std::log(1 - w * w * w + 1e-12);
      iterations = std::min(params.max_iterations, static_cast<int>(std::ceil(k)) + 1);
    }
  }
  if (best_count < params.min_inliers) {
    return core::MakeError(core::ErrorCode::kNotFound,
                           "no floor plane with " + std::to_string(params.min_inliers) +
                               " points near the mount prior (best: " + std::to_string(best_count) +
                               ")",
                           "no_floor");
  }
  // Refine: least squares on the inliers, then on points within refine_sigmas RMS.
  Plane plane = best;
  double band = params.inlier_distance;
  std::vector<int> inliers;
  double rms = 0;
  for (int round = 0; round <= params.refine_rounds; ++round) {
    inliers.clear();
    for (int i : valid) {
      if (std::abs(plane.n.dot(p_C.col(i)) + plane.d) < band) inliers.push_back(i);
    }
    if (static_cast<int>(inliers.size()) < params.min_inliers) break;
    plane = FitPlane(p_C, inliers, n_prior);
    double sum2 = 0;
    for (int i : inliers) sum2 += std::pow(plane.n.dot(p_C.col(i)) + plane.d, 2);
    rms = std::sqrt(sum2 / inliers.size());
    band = std::min(params.inlier_distance, std::max(params.refine_sigmas * rms, 1e-3));
  }
  FloorCalibration out;
  out.n_C = plane.n;
  out.height = plane.d;
  out.pitch = std::atan2(-plane.n.z(), std::hypot(plane.n.x(), plane.n.y()));
  out.roll = std::atan2(-plane.n.x(), -plane.n.y());
  out.inliers = static_cast<int>(inliers.size());
  out.rms = rms;
  return out;
}

}  // namespace youbot::engine
