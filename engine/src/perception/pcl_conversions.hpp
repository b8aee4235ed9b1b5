#pragma once
// Private to youbot::perception: Eigen point sets ↔ PCL clouds.
#include <Eigen/Core>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace youbot::perception::internal {

/// Columns of `points` [m] as a PCL cloud (float).
inline pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const Eigen::Matrix3Xd& points) {
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->resize(points.cols());
  for (int i = 0; i < points.cols(); ++i) (*cloud)[i].getVector3fMap() = points.col(i).cast<float>();
  return cloud;
}

}  // namespace youbot::perception::internal
