#pragma once
// Synthetic depth scans of a floor with boxes on it, seen by a camera at a known pose, for the
// calibration tests and benchmark (appendix C). Noise: σ = 1.6e-3·z² m along the depth
// (youbot-reference.md), readings outside 0.5–3.5 m dropped.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "youbot/engine/calibration/floor_calibration.hpp"

namespace youbot::test {

struct FloorBox {
  Eigen::Vector3d lo, hi;  ///< axis-aligned in W [m], lo.z() = 0 on the floor
};

/// Depth points in C (3×N) of the floor z = 0 of W and the boxes, for a camera whose optical
/// centre is `height` above the floor with the given pitch and roll (CalcCameraPose at the
/// origin), 320 × 240 px, 58° × 45° field of view, every `stride`-th pixel.
inline Eigen::Matrix3Xd MakeFloorScan(double height, double pitch, double roll,
                                      const std::vector<FloorBox>& boxes, std::mt19937* rng,
                                      int stride = 2, double noise_scale = 1.6e-3) {
  engine::FloorCalibration pose;
  pose.height = height;
  pose.pitch = pitch;
  pose.roll = roll;
  const Eigen::Isometry3d X_WC = engine::CalcCameraPose(pose, 0, 0, 0);
  const int w = 320, h = 240;
  const double fx = (w / 2.0) / std::tan(58.0 / 2 * M_PI / 180);
  const double fy = (h / 2.0) / std::tan(45.0 / 2 * M_PI / 180);
  std::normal_distribution<double> unit(0, 1);
  std::vector<Eigen::Vector3d> pts;
  for (int v = 0; v < h; v += stride) {
    for (int u = 0; u < w; u += stride) {
      const Eigen::Vector3d d_C((u + 0.5 - w / 2.0) / fx, (v + 0.5 - h / 2.0) / fy, 1.0);
      const Eigen::Vector3d d_W = X_WC.linear() * d_C;
      const Eigen::Vector3d o = X_WC.translation();
      double t = std::numeric_limits<double>::infinity();
      if (d_W.z() < 0) t = -o.z() / d_W.z();
      for (const FloorBox& b : boxes) {  // slab test
        double t0 = 0, t1 = std::numeric_limits<double>::infinity();
        for (int k = 0; k < 3; ++k) {
          if (std::abs(d_W[k]) < 1e-12) {
            if (o[k] < b.lo[k] || o[k] > b.hi[k]) t1 = -1;
            continue;
          }
          double a = (b.lo[k] - o[k]) / d_W[k], c = (b.hi[k] - o[k]) / d_W[k];
          if (a > c) std::swap(a, c);
          t0 = std::max(t0, a);
          t1 = std::min(t1, c);
        }
        if (t0 <= t1 && t0 > 0) t = std::min(t, t0);
      }
      if (!std::isfinite(t) || t < 0.5 || t > 3.5) continue;  // depth z_C = t (d_C.z = 1)
      const double z = t + noise_scale * t * t * unit(*rng);
      pts.push_back(z * d_C);
    }
  }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = pts[i];
  return out;
}

}  // namespace youbot::test
