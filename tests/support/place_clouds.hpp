#pragma once
// Synthetic clouds of boxes for the placing tests and benchmarks.
#include <Eigen/Geometry>
#include <random>
#include <vector>

namespace youbot::test {

/// A box on the floor plan: centre in W [m], size [m], yaw about z [rad].
struct Box {
  Eigen::Vector3d centre;
  Eigen::Vector3d size;
  double yaw = 0;
};

// Points on the top and the four sides of a box every `spacing` m, with seeded 1 mm noise:
// what a few camera views of it give.
inline void SampleBox(const Box& box, double spacing, std::mt19937* rng,
                      std::vector<Eigen::Vector3d>* out, bool sides = true) {
  std::normal_distribution<double> noise(0, 0.001);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(box.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d h = box.size / 2;
  auto add = [&](const Eigen::Vector3d& local) {
    out->push_back(box.centre + R * local + Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng)));
  };
  for (double x = -h.x(); x <= h.x() + 1e-9; x += spacing) {
    for (double y = -h.y(); y <= h.y() + 1e-9; y += spacing) add({x, y, h.z()});
  }
  if (!sides) return;
  for (double z = -h.z(); z < h.z(); z += spacing) {
    for (double x = -h.x(); x <= h.x() + 1e-9; x += spacing) {
      add({x, -h.y(), z});
      add({x, h.y(), z});
    }
    for (double y = -h.y(); y <= h.y() + 1e-9; y += spacing) {
      add({-h.x(), y, z});
      add({h.x(), y, z});
    }
  }
}

inline Eigen::Matrix3Xd ToMatrix(const std::vector<Eigen::Vector3d>& v) {
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = v[i];
  return m;
}

inline Eigen::Matrix3Xd SampleBoxes(const std::vector<Box>& boxes, double spacing,
                                    unsigned seed = 42) {
  std::mt19937 rng(seed);
  std::vector<Eigen::Vector3d> pts;
  for (const Box& b : boxes) SampleBox(b, spacing, &rng, &pts);
  return ToMatrix(pts);
}

}  // namespace youbot::test
