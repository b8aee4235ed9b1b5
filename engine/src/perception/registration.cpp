#include "youbot/perception/cloud/registration.hpp"

#include <string>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_2D.h>

#include "youbot/perception/cloud/acquisition.hpp"
#include "youbot/perception/cloud/preprocessing.hpp"

#include "pcl_conversions.hpp"

namespace youbot::perception {
namespace {

using internal::ToPcl;

Eigen::Matrix3Xd Downsample(const Eigen::Matrix3Xd& input, double voxel, int outlier_k) {
  Eigen::Matrix3Xd points = input;
  if (outlier_k > 0) points = input(Eigen::all, CalcDensityFilter(input, outlier_k, 3.0));
  if (voxel <= 0) return points;
  PointCloud c;
  c.points = points;
  c.view.assign(points.cols(), 0);
  c.viewpoints = {Eigen::Vector3d::Zero()};
  return DownsampleCloud(c, voxel).points;
}

}  // namespace

core::Expected<Registration> RegisterClouds(const Eigen::Matrix3Xd& reference,
                                            const Eigen::Matrix3Xd& source,
                                            const Eigen::Isometry3d& initial,
                                            const RegistrationParams& params) {
  if (reference.cols() < 10 || source.cols() < 10) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "registration needs at least 10 points in each cloud");
  }
  // Centre both clouds on the reference centroid: PCL registers in float, and world
  // coordinates of a few metres would cost ~0.5 µm of resolution per step otherwise.
  const Eigen::Vector3d c = reference.rowwise().mean();
  Eigen::Isometry3d T_c = Eigen::Isometry3d::Identity();
  T_c.translation() = -c;
  const Eigen::Matrix3Xd ref = Downsample(reference, params.voxel, params.outlier_k).colwise() - c;
  const Eigen::Matrix3Xd src = Downsample(source, params.voxel, params.outlier_k).colwise() - c;
  const Eigen::Isometry3d initial_c = T_c * initial * T_c.inverse();
  pcl::PointCloud<pcl::PointXYZ> aligned;
  Eigen::Matrix4f T = initial_c.matrix().cast<float>();
  bool converged = false;
  double fitness = 0;
  const auto ref_pcl = ToPcl(ref);
  const auto src_pcl = ToPcl(src);
  // Coarse pass (wide correspondences: odometry errors of centimetres), then a fine one.
  auto run = [&](auto& reg, double max_correspondence) {
    reg.setInputSource(src_pcl);
    reg.setInputTarget(ref_pcl);
    reg.setMaxCorrespondenceDistance(max_correspondence);
    reg.setMaximumIterations(params.max_iterations);
    reg.setTransformationEpsilon(params.transformation_epsilon);
    reg.setEuclideanFitnessEpsilon(1e-12);
    reg.align(aligned, T);
    converged = reg.hasConverged();
    fitness = reg.getFitnessScore(max_correspondence);
    if (converged) T = reg.getFinalTransformation();
  };
  for (int pass = 0; pass < 2; ++pass) {
    const double corr = pass == 0 ? params.max_correspondence : params.fine_correspondence;
    if (params.planar) {
      pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
      icp.setTransformationEstimation(
          pcl::make_shared<pcl::registration::TransformationEstimation2D<pcl::PointXYZ,
                                                                         pcl::PointXYZ>>());
      run(icp, corr);
    } else if (pass == 0 ? params.generalized : params.fine_generalized) {
      pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
      run(gicp, corr);
    } else {
      pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
      run(icp, corr);
    }
    if (!converged) break;
  }
  if (!converged || fitness > params.max_fitness) {
    return core::MakeError(core::ErrorCode::kNotFound,
                           std::string("registration ") +
                               (converged ? "fitness too poor" : "did not converge") + " (" +
                               std::to_string(fitness) + " m^2)",
                           "registration");
  }
  Eigen::Isometry3d T_centred = Eigen::Isometry3d::Identity();
  T_centred.matrix() = T.cast<double>();
  // Re-orthonormalise the float rotation.
  const Eigen::Quaterniond q(T_centred.linear());
  T_centred.linear() = q.normalized().toRotationMatrix();
  Registration out;
  out.T = T_c.inverse() * T_centred * T_c;
  out.fitness = fitness;
  return out;
}

core::Expected<MergedCloud> MergeViews(const std::vector<PointCloud>& views,
                                       const RegistrationParams& params, bool keep_unregistered) {
  if (views.empty()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "no views to merge");
  }
  MergedCloud out;
  out.cloud = views[0];
  out.corrections.push_back(Eigen::Isometry3d::Identity());
  for (std::size_t k = 1; k < views.size(); ++k) {
    const auto reg = RegisterClouds(out.cloud.points, views[k].points,
                                    Eigen::Isometry3d::Identity(), params);
    PointCloud view = views[k];
    bool plausible = false;
    if (reg) {
      const Eigen::Vector3d c = view.points.rowwise().mean();
      plausible = (reg->T * c - c).norm() <= params.max_correction_translation &&
                  Eigen::AngleAxisd(reg->T.linear()).angle() <= params.max_correction_rotation;
    }
    if (plausible) {
      view.points = reg->T * view.points;
      // Sensor origins move with their points.
      for (auto& p : view.viewpoints) p = reg->T * p;
      out.corrections.push_back(reg->T);
    } else if (keep_unregistered) {
      out.corrections.push_back(Eigen::Isometry3d::Identity());
    } else {
      out.corrections.push_back(Eigen::Isometry3d::Identity());
      continue;
    }
    AppendCloud(view, &out.cloud);
  }
  return out;
}

Eigen::Isometry3d UpdateGraspPose(const std::vector<Eigen::Isometry3d>& steps,
                                  const Eigen::Isometry3d& X_WG) {
  Eigen::Isometry3d product = Eigen::Isometry3d::Identity();
  for (const Eigen::Isometry3d& T : steps) product = product * T;
  return product.inverse() * X_WG;
}

}  // namespace youbot::perception
