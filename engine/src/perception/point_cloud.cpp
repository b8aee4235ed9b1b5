#include "youbot/perception/cloud/point_cloud.hpp"

#include "youbot/core/error.hpp"

namespace youbot::perception {

void AppendCloud(const PointCloud& b, PointCloud* a) {
  const int n_a = a->size();
  const int shift = static_cast<int>(a->viewpoints.size());
  const bool colours = (a->empty() || !a->rgb.empty()) && !b.rgb.empty();
  Eigen::Matrix3Xd points(3, n_a + b.size());
  points << a->points, b.points;
  a->points = std::move(points);
  for (int v : b.view) a->view.push_back(v + shift);
  a->viewpoints.insert(a->viewpoints.end(), b.viewpoints.begin(), b.viewpoints.end());
  if (colours) {
    a->rgb.insert(a->rgb.end(), b.rgb.begin(), b.rgb.end());
  } else {
    a->rgb.clear();
  }
}

Eigen::Vector3d CalcCentroid(const Eigen::Matrix3Xd& points) {
  YOUBOT_THROW_UNLESS(points.cols() > 0);
  return points.rowwise().mean();
}

Eigen::Vector3d CalcBoundingBoxCentre(const Eigen::Matrix3Xd& points) {
  YOUBOT_THROW_UNLESS(points.cols() > 0);
  return 0.5 * (points.rowwise().minCoeff() + points.rowwise().maxCoeff());
}

}  // namespace youbot::perception
