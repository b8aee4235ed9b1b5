#pragma once
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "youbot/perception/grasp/gripper.hpp"

namespace youbot::perception {

/// Radius and oriented-box queries over a fixed point set: a PCL k-d tree (O(log n + k) per
/// query), or a linear scan (the exhaustive reference the tests compare against).
class PointIndex {
 public:
  /// @param points 3 × N [m]; copied. @param use_tree false = linear scans.
  explicit PointIndex(const Eigen::Matrix3Xd& points, bool use_tree = true);
  ~PointIndex();
  PointIndex(PointIndex&&) noexcept;
  PointIndex& operator=(PointIndex&&) noexcept;

  const Eigen::Matrix3Xd& points() const { return points_; }
  int size() const { return static_cast<int>(points_.cols()); }

  /// Indices of the points with ‖p − centre‖ < radius, ascending.
  std::vector<int> FindWithin(const Eigen::Vector3d& centre, double radius) const;

  /// True when some point lies within `box` (by margin inside every face): CheckCuboid (5.11)
  /// returns the negation.
  bool AnyInside(const Cuboid& box, double margin = 0) const;

  /// Indices of the points inside `box`, ascending.
  std::vector<int> FindInside(const Cuboid& box, double margin = 0) const;

  /// Number of points inside `box` (S_CONTACT, 5.16–5.17).
  int CountInside(const Cuboid& box, double margin = 0) const;

  /// The (up to) k points nearest to p, nearest first.
  std::vector<int> FindNearest(const Eigen::Vector3d& p, int k) const;

 private:
  struct Tree;
  Eigen::Matrix3Xd points_;
  std::unique_ptr<Tree> tree_;  // null = linear scans
};

}  // namespace youbot::perception
