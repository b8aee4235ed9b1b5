#include "youbot/perception/cloud/registration.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <optional>
#include <string>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/common/transforms.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_2D.h>
#include <pcl/point_representation.h>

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

/// (x, y, z, w·nx, w·ny, w·nz): the k-d tree of the correspondence search then measures
/// distance in position and orientation together.
class PositionAndNormal : public pcl::PointRepresentation<pcl::PointNormal> {
 public:
  explicit PositionAndNormal(float weight) : weight_(weight) { nr_dimensions_ = 6; }
  void copyToFloatArray(const pcl::PointNormal& p, float* out) const override {
    out[0] = p.x;
    out[1] = p.y;
    out[2] = p.z;
    out[3] = weight_ * p.normal_x;
    out[4] = weight_ * p.normal_y;
    out[5] = weight_ * p.normal_z;
  }

 private:
  float weight_;
};

/// The settings both registrations share: clouds, correspondence distance, stopping rules.
template <typename Reg, typename CloudPtr>
void SetUp(Reg& reg, const CloudPtr& source, const CloudPtr& reference,
           double max_correspondence, const RegistrationParams& params) {
  reg.setInputSource(source);
  reg.setInputTarget(reference);
  reg.setMaxCorrespondenceDistance(max_correspondence);
  reg.setMaximumIterations(params.max_iterations);
  reg.setTransformationEpsilon(params.transformation_epsilon);
  reg.setEuclideanFitnessEpsilon(1e-12);
}

/// A view's points with finite sensor-oriented normals, centred on c, for the oriented ICP.
/// Flying pixels (density filter, 5.4) are left out first.
pcl::PointCloud<pcl::PointNormal>::Ptr ToOrientedPcl(const PointCloud& view,
                                                     const RegistrationParams& params,
                                                     const Eigen::Vector3d& c) {
  auto out = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  const int k = params.normal_k;
  if (view.size() <= std::max(k, params.outlier_k)) return out;
  std::vector<int> keep(static_cast<std::size_t>(view.size()));
  std::iota(keep.begin(), keep.end(), 0);
  if (params.outlier_k > 0) keep = CalcDensityFilter(view.points, params.outlier_k, 3.0);
  const Eigen::Matrix3Xd points = view.points(Eigen::all, keep);
  std::vector<int> index;
  for (int i : keep) index.push_back(view.view[static_cast<std::size_t>(i)]);
  if (points.cols() <= k) return out;
  const Eigen::Matrix3Xd n = CalcNormals(points, points, index, view.viewpoints, k);
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (!n.col(i).allFinite()) continue;
    pcl::PointNormal p;
    p.getVector3fMap() = (points.col(i) - c).cast<float>();
    p.getNormalVector3fMap() = n.col(i).cast<float>();
    out->push_back(p);
  }
  return out;
}

/// Planar point-to-point ICP of the oriented clouds (already centred), coarse then fine.
core::Expected<Eigen::Isometry3d> RegisterOriented(
    const pcl::PointCloud<pcl::PointNormal>::Ptr& reference,
    const pcl::PointCloud<pcl::PointNormal>::Ptr& source, const RegistrationParams& params) {
  if (reference->size() < 10 || source->size() < 10) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "registration needs at least 10 oriented points in each cloud");
  }
  const auto representation =
      pcl::make_shared<PositionAndNormal>(static_cast<float>(params.normal_weight));
  pcl::KdTreeFLANN<pcl::PointNormal> tree;
  tree.setPointRepresentation(representation);
  tree.setInputCloud(reference);
  Eigen::Matrix4f T = Eigen::Matrix4f::Identity();
  // Coarse: maximum consensus over planar motions (x, y, yaw about the source centroid) within
  // the odometry's error. Each hypothesis scores Σ (1 − d²/τ²) over the source points with a
  // like-oriented partner within τ = fine_correspondence: partial views agree where they
  // overlap (the top face every view sees, the side they share) and the parts only one view
  // sees neither help nor pull, which is what biases ICP on small symmetric objects.
  if (params.search_translation > 0) {
    Eigen::Vector4f c = Eigen::Vector4f::Zero();
    for (const auto& p : *source) c.head<3>() += p.getVector3fMap();
    c /= static_cast<float>(source->size());
    float tau2 = static_cast<float>(params.fine_correspondence * params.fine_correspondence);
    std::vector<int> nn(1);
    std::vector<float> d2(1);
    auto score = [&](const Eigen::Matrix4f& H) {
      double sum = 0;
      pcl::PointNormal q;
      for (const auto& p : *source) {
        q.getVector3fMap() = H.topLeftCorner<3, 3>() * p.getVector3fMap() + H.topRightCorner<3, 1>();
        q.getNormalVector3fMap() = H.topLeftCorner<3, 3>() * p.getNormalVector3fMap();
        if (tree.nearestKSearch(q, 1, nn, d2) == 1 && d2[0] < tau2) sum += 1.0 - d2[0] / tau2;
      }
      return sum;
    };
    auto motion = [&](double x, double y, double yaw) {
      Eigen::Affine3f H = Eigen::Translation3f(static_cast<float>(x), static_cast<float>(y), 0) *
                          Eigen::Translation3f(c.head<3>()) *
                          Eigen::AngleAxisf(static_cast<float>(yaw), Eigen::Vector3f::UnitZ()) *
                          Eigen::Translation3f(-c.head<3>());
      return H.matrix();
    };
    double best = -1, bx = 0, by = 0, byaw = 0;
    // The whole window at step, then ±step around the best at step / 2. A window wider than
    // six steps each way is first searched coarser (step and τ doubled per level, so the grid
    // stays about 13 × 13), and each finer level looks only around the best of the one before.
    int coarse = 0;
    while (params.search_translation > 12 * params.search_step * (1 << coarse)) ++coarse;
    double step = params.search_step * (1 << coarse), yaw_step = params.search_yaw_step;
    double cx = 0, cy = 0, cyaw = 0, rx = params.search_translation, ryaw = params.search_rotation;
    for (int level = 0; level < coarse + 2; ++level) {
      const double tau = params.fine_correspondence * (1 << std::max(0, coarse - level));
      tau2 = static_cast<float>(tau * tau);
      best = -1;  // scores at different τ do not compare
      for (double yaw = cyaw - ryaw; yaw <= cyaw + ryaw + 1e-9; yaw += yaw_step) {
        for (double x = cx - rx; x <= cx + rx + 1e-9; x += step) {
          for (double y = cy - rx; y <= cy + rx + 1e-9; y += step) {
            const double v = score(motion(x, y, yaw));
            if (v > best) best = v, bx = x, by = y, byaw = yaw;
          }
        }
      }
      cx = bx, cy = by, cyaw = byaw, rx = step, ryaw = yaw_step;
      step /= 2;
      if (level >= coarse) yaw_step /= 2;
    }
    T = motion(bx, by, byaw);
  }
  double fitness = 0;
  for (int pass = params.search_translation > 0 ? 1 : 0; pass < 2; ++pass) {
    const double corr = pass == 0 ? params.max_correspondence : params.fine_correspondence;
    pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal> icp;
    if (params.planar) {
      icp.setTransformationEstimation(
          pcl::make_shared<pcl::registration::TransformationEstimation2D<pcl::PointNormal,
                                                                         pcl::PointNormal>>());
    }
    icp.setPointRepresentation(representation);
    SetUp(icp, source, reference, corr, params);
    pcl::PointCloud<pcl::PointNormal> aligned;
    icp.align(aligned, T);
    if (!icp.hasConverged()) {
      return core::MakeError(core::ErrorCode::kNotFound, "registration did not converge",
                             "registration");
    }
    T = icp.getFinalTransformation();
  }
  // Fitness over the overlap only: the mean squared distance (position) of the source points
  // that have a like-oriented reference point within fine_correspondence. Parts one view sees
  // and the other does not have no partner and do not count; too small an overlap fails.
  pcl::PointCloud<pcl::PointNormal> aligned;
  pcl::transformPointCloudWithNormals(*source, aligned, T);
  const double limit = params.fine_correspondence * params.fine_correspondence;
  std::vector<int> nn(1);
  std::vector<float> d2(1);
  int inliers = 0;
  double sum = 0;
  for (const auto& p : aligned) {
    if (tree.nearestKSearch(p, 1, nn, d2) == 1 && d2[0] <= limit) {
      sum += ((*reference)[nn[0]].getVector3fMap() - p.getVector3fMap()).squaredNorm();
      ++inliers;
    }
  }
  const double overlap = static_cast<double>(inliers) / static_cast<double>(aligned.size());
  fitness = inliers > 0 ? sum / inliers : std::numeric_limits<double>::infinity();
  if (overlap < params.min_overlap || fitness > params.max_fitness) {
    return core::MakeError(core::ErrorCode::kNotFound,
                           "registration too poor (overlap " + std::to_string(overlap) +
                               ", fitness " + std::to_string(fitness) + " m^2)",
                           "registration");
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.matrix() = T.cast<double>();
  out.linear() = Eigen::Quaterniond(out.linear()).normalized().toRotationMatrix();
  return out;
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
    SetUp(reg, src_pcl, ref_pcl, max_correspondence, params);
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
  // Oriented mode: every cloud centred on view 0's centroid (PCL works in float), the merge so
  // far kept as oriented points (each view's normals from its own neighbourhood and sensor).
  const bool oriented = params.normal_weight > 0;
  const Eigen::Vector3d c0 = views[0].empty() ? Eigen::Vector3d::Zero()
                                              : Eigen::Vector3d(views[0].points.rowwise().mean());
  Eigen::Isometry3d T_c = Eigen::Isometry3d::Identity();
  T_c.translation() = -c0;
  auto merged_oriented = oriented ? ToOrientedPcl(views[0], params, c0) : nullptr;
  for (std::size_t k = 1; k < views.size(); ++k) {
    PointCloud view = views[k];
    std::optional<Eigen::Isometry3d> T;
    pcl::PointCloud<pcl::PointNormal>::Ptr source;
    if (oriented) {
      source = ToOrientedPcl(view, params, c0);
      if (auto reg = RegisterOriented(merged_oriented, source, params)) {
        T = T_c.inverse() * *reg * T_c;
      }
    } else if (auto reg = RegisterClouds(out.cloud.points, view.points,
                                         Eigen::Isometry3d::Identity(), params)) {
      T = reg->T;
    }
    bool plausible = false;
    if (T && !view.empty()) {
      const Eigen::Vector3d c = view.points.rowwise().mean();
      plausible = (*T * c - c).norm() <= params.max_correction_translation &&
                  Eigen::AngleAxisd(T->linear()).angle() <= params.max_correction_rotation;
    }
    if (plausible && oriented) {
      const Eigen::Isometry3d T_centred = T_c * *T * T_c.inverse();
      pcl::PointCloud<pcl::PointNormal> moved;
      pcl::transformPointCloudWithNormals(*source, moved, T_centred.matrix().cast<float>());
      *merged_oriented += moved;
    } else if (oriented && keep_unregistered && source) {
      *merged_oriented += *source;
    }
    if (plausible) {
      view.points = *T * view.points;
      // Sensor origins move with their points.
      for (auto& p : view.viewpoints) p = *T * p;
      out.corrections.push_back(*T);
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
