#include "youbot/perception/cloud/point_index.hpp"

#include <algorithm>

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace youbot::perception {

// PCL works in float: queries are widened by kSlack and then decided exactly in double, so the
// tree and the linear scan give identical answers.
namespace {
constexpr double kSlack = 1e-4;
}

struct PointIndex::Tree {
  pcl::KdTreeFLANN<pcl::PointXYZ> kdtree;
  mutable pcl::Indices indices;
  mutable std::vector<float> distances;
  mutable std::vector<char> marks;  // FindWithin: one per point
};

PointIndex::PointIndex(const Eigen::Matrix3Xd& points, bool use_tree) : points_(points) {
  if (!use_tree || points_.cols() == 0) return;
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(points_.cols());
  for (int i = 0; i < points_.cols(); ++i) {
    (*cloud)[i].getVector3fMap() = points_.col(i).cast<float>();
  }
  tree_ = std::make_unique<Tree>();
  tree_->kdtree.setSortedResults(false);
  tree_->kdtree.setInputCloud(cloud);
}

PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

std::vector<int> PointIndex::FindWithin(const Eigen::Vector3d& centre, double radius) const {
  std::vector<int> out;
  const double r2 = radius * radius;
  if (tree_) {
    pcl::PointXYZ q;
    q.getVector3fMap() = centre.cast<float>();
    tree_->kdtree.radiusSearch(q, radius + kSlack, tree_->indices, tree_->distances);
    const int n = size();
    if (tree_->indices.size() * 8 < static_cast<std::size_t>(n)) {
      for (int i : tree_->indices) {
        if ((points_.col(i) - centre).squaredNorm() < r2) out.push_back(i);
      }
      std::sort(out.begin(), out.end());
    } else {  // a good part of the cloud (grasp generation's spheres): a sweep beats the sort
      tree_->marks.assign(n, 0);
      for (int i : tree_->indices) {
        if ((points_.col(i) - centre).squaredNorm() < r2) tree_->marks[i] = 1;
      }
      for (int i = 0; i < n; ++i) {
        if (tree_->marks[i]) out.push_back(i);
      }
    }
  } else {
    for (int i = 0; i < points_.cols(); ++i) {
      if ((points_.col(i) - centre).squaredNorm() < r2) out.push_back(i);
    }
  }
  return out;
}

int PointIndex::CountInside(const Cuboid& box, double margin) const {
  int count = 0;
  if (tree_) {
    pcl::PointXYZ q;
    q.getVector3fMap() = box.X_WK.translation().cast<float>();
    tree_->kdtree.radiusSearch(q, box.BoundingRadius() + kSlack, tree_->indices,
                               tree_->distances);
    for (int i : tree_->indices) count += box.Contains(points_.col(i), margin) ? 1 : 0;
  } else {
    for (int i = 0; i < points_.cols(); ++i) count += box.Contains(points_.col(i), margin) ? 1 : 0;
  }
  return count;
}

std::vector<int> PointIndex::FindInside(const Cuboid& box, double margin) const {
  std::vector<int> out;
  if (tree_) {
    pcl::PointXYZ q;
    q.getVector3fMap() = box.X_WK.translation().cast<float>();
    tree_->kdtree.radiusSearch(q, box.BoundingRadius() + kSlack, tree_->indices,
                               tree_->distances);
    for (int i : tree_->indices) {
      if (box.Contains(points_.col(i), margin)) out.push_back(i);
    }
    std::sort(out.begin(), out.end());
  } else {
    for (int i = 0; i < points_.cols(); ++i) {
      if (box.Contains(points_.col(i), margin)) out.push_back(i);
    }
  }
  return out;
}

bool PointIndex::AnyInside(const Cuboid& box, double margin) const {
  if (tree_) {
    pcl::PointXYZ q;
    q.getVector3fMap() = box.X_WK.translation().cast<float>();
    tree_->kdtree.radiusSearch(q, box.BoundingRadius() + kSlack, tree_->indices,
                               tree_->distances);
    for (int i : tree_->indices) {
      if (box.Contains(points_.col(i), margin)) return true;
    }
    return false;
  }
  for (int i = 0; i < points_.cols(); ++i) {
    if (box.Contains(points_.col(i), margin)) return true;
  }
  return false;
}

std::vector<int> PointIndex::FindNearest(const Eigen::Vector3d& p, int k) const {
  std::vector<std::pair<double, int>> d;
  if (tree_) {
    pcl::PointXYZ q;
    q.getVector3fMap() = p.cast<float>();
    tree_->kdtree.nearestKSearch(q, k, tree_->indices, tree_->distances);
    for (int i : tree_->indices) d.emplace_back((points_.col(i) - p).squaredNorm(), i);
  } else {
    for (int i = 0; i < points_.cols(); ++i) d.emplace_back((points_.col(i) - p).squaredNorm(), i);
  }
  std::sort(d.begin(), d.end());
  std::vector<int> out;
  for (int j = 0; j < std::min<int>(k, static_cast<int>(d.size())); ++j) out.push_back(d[j].second);
  return out;
}

}  // namespace youbot::perception
