#include "youbot/perception/grasp/grasp_generation.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "youbot/core/error.hpp"

namespace youbot::perception {
namespace {

using Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

// A unit vector ⊥ u, preferring the direction closest to `prefer` (projected).
Vector3d Perpendicular(const Vector3d& u, const Vector3d& prefer) {
  Vector3d p = prefer - prefer.dot(u) * u;
  if (p.norm() < 1e-6) {
    const Vector3d other = std::abs(u.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
    p = other - other.dot(u) * u;
  }
  return p.normalized();
}

Vector3d Rotate(const Vector3d& v, const Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis) * v;
}

// Snaps a near-vertical approach to exactly (0, 0, −1), re-orthogonalising the sliding axis.
bool Snap(double tolerance, Vector3d* a, Vector3d* s) {
  const double angle = std::acos(std::clamp(-a->z(), -1.0, 1.0));
  if (angle > tolerance) return false;
  Vector3d s_h(s->x(), s->y(), 0);
  if (s_h.norm() < 1e-6) return false;
  *a = -Vector3d::UnitZ();
  *s = s_h.normalized();
  return true;
}

struct Generator {
  const OrientedCloud& cloud;
  const GenerationParams& params;
  PointIndex index;
  std::vector<double> openings;
  std::vector<GraspCandidate> out;

  Eigen::Matrix3d axes;  // principal axes of the whole object, largest variance first

  Generator(const OrientedCloud& c, const GenerationParams& p)
      : cloud(c), params(p), index(c.points, p.use_spatial_index) {
    const Eigen::Matrix3Xd centred = c.points.colwise() - c.points.rowwise().mean();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(centred * centred.transpose());
    axes = eig.eigenvectors().rowwise().reverse();
    const GripperParams& g = params.gripper;
    const int steps = static_cast<int>(std::floor((g.max_opening() - g.min_opening()) /
                                                  g.opening_step + 1e-9));
    for (int k = 0; k <= steps; ++k) openings.push_back(g.min_opening() + k * g.opening_step);
  }

  bool Clp(const Vector3d& p, const Vector3d& n, double d) const {
    return CheckLocalPlane(index, p, n, d, params.plane_tolerance);
  }

  // One finger (side sign: +1 = +y) of a grasp frame: the algorithm's own test (its pad plane,
  // or its cuboid), its path back along −a, and the contact test.
  bool FingerOk(const Eigen::Isometry3d& X_WG, double l1, double sign) const {
    const GripperParams& g = params.gripper;
    const Vector3d a = X_WG.linear().col(2), s = X_WG.linear().col(1);
    const GripperCuboids cub = MakeGripperCuboids(g, X_WG, l1);
    const Cuboid& finger = sign > 0 ? cub.finger_pos : cub.finger_neg;
    if (params.algorithm == GraspAlgorithm::kApproximated) {
      // The pads and the palm are hard plates: no tolerance in front of them (5.10 as printed;
      // phase I keeps contact_clearance between its pad and p_i's face instead).
      const Vector3d pad = X_WG * Vector3d(0, sign * 0.5 * l1, g.pad_centre());
      if (!CheckLocalPlane(index, pad, sign * s, 0.5 * g.finger_length, 0.0)) return false;
    } else if (!CheckCuboid(index, finger)) {
      return false;
    }
    if (params.approach_clearance > 0 &&
        !CheckCuboid(index, SweepBack(finger, a, params.approach_clearance))) {
      return false;
    }
    return Contacts(X_WG, l1, sign);
  }

  bool PalmOk(const Eigen::Isometry3d& X_WG, double l1) const {
    const GripperParams& g = params.gripper;
    if (params.algorithm == GraspAlgorithm::kApproximated) {
      const Vector3d palm = X_WG * Vector3d(0, 0, g.finger_root());
      return CheckLocalPlane(index, palm, -X_WG.linear().col(2), 0.5 * g.max_opening(), 0.0);
    }
    return CheckCuboid(index, MakeGripperCuboids(g, X_WG, l1).palm);
  }

  // The pad on side `sign` (+1 = +y) faces object points whose mean normal is ≈ sign·s.
  bool Contacts(const Eigen::Isometry3d& X_WG, double l1, double sign) const {
    const GripperParams& g = params.gripper;
    Cuboid zone;
    zone.X_WK = X_WG;
    zone.X_WK.translation() =
        X_WG * Vector3d(0, sign * (0.5 * l1 - 0.5 * params.contact_depth), g.pad_centre());
    zone.half = Vector3d(0.5 * g.finger_width, 0.5 * params.contact_depth, 0.5 * g.finger_length);
    Vector3d sum = Vector3d::Zero();
    for (int j : index.FindInside(zone)) sum += cloud.normals.col(j);
    if (sum.norm() < 1e-9) return false;
    return sum.normalized().dot(sign * X_WG.linear().col(1)) >= std::cos(params.friction_angle);
  }

  void Add(const Eigen::Isometry3d& X_WG, double l1, int phase, int point, bool vertical) {
    GraspCandidate c;
    c.position = X_WG.translation();
    c.approach = X_WG.linear().col(2);
    c.closing = X_WG.linear().col(1);
    c.opening = l1;
    c.phase = phase;
    c.point = point;
    c.vertical = vertical;
    out.push_back(c);
  }

  // Phase I: a finger pad on p_i, sliding axis = n_i; approach directions around n_i.
  void PhaseOne(int i) {
    const GripperParams& g = params.gripper;
    const Vector3d p = cloud.points.col(i);
    const Vector3d n = cloud.normals.col(i);
    if (params.algorithm == GraspAlgorithm::kApproximated && !Clp(p, n, 0.5 * g.finger_length)) {
      return;
    }
    const Vector3d a0 = Perpendicular(n, -Vector3d::UnitZ());
    const int samples = std::max(1, params.approach_samples);
    for (int k = 0; k < samples; ++k) {
      Vector3d a = Rotate(a0, n, 2 * kPi * k / samples);
      Vector3d s = n;
      const bool vertical = Snap(params.vertical_snap, &a, &s);
      // Finger +y faces p_i with its pad centre, contact_clearance off the surface:
      // p_G = p_i − (l1/2 − c)·s − pad_centre·a. That finger does not depend on l1.
      auto frame = [&](double l1) {
        return MakeGraspFrame(p - (0.5 * l1 - params.contact_clearance) * s - g.pad_centre() * a,
                              a, s);
      };
      if (!FingerOk(frame(openings.front()), openings.front(), 1.0)) continue;
      for (double l1 : openings) {
        if (0.5 * l1 <= params.contact_clearance) continue;
        const Eigen::Isometry3d X_WG = frame(l1);
        if (PalmOk(X_WG, l1) && FingerOk(X_WG, l1, -1.0)) Add(X_WG, l1, 1, i, vertical);
      }
    }
  }

  // Phase II: the palm faces p_i (a = −n_i); sliding directions ⊥ a, several depths.
  void PhaseTwo(int i) {
    const GripperParams& g = params.gripper;
    const Vector3d p = cloud.points.col(i);
    const Vector3d n = cloud.normals.col(i);
    if (params.algorithm == GraspAlgorithm::kApproximated && !Clp(p, n, 0.5 * g.max_opening())) {
      return;
    }
    const Vector3d a_raw = -n;
    // The sliding samples start from the object's principal axis (projected ⊥ a), so that a
    // box's face normals are among them whatever its yaw.
    Vector3d s0 = axes.col(0) - axes.col(0).dot(a_raw) * a_raw;
    if (s0.norm() < 0.3) s0 = axes.col(1) - axes.col(1).dot(a_raw) * a_raw;
    s0 = Perpendicular(a_raw, s0);
    const int samples = std::max(1, params.sliding_samples);
    for (int k = 0; k < samples; ++k) {
      Vector3d a = a_raw;
      Vector3d s = Rotate(s0, a_raw, kPi * k / samples);
      const bool vertical = Snap(params.vertical_snap, &a, &s);
      for (double f : params.palm_depths) {
        const double z_s = g.finger_root() + f * g.finger_length;  // z_G of p_i
        const Vector3d p_G = p - z_s * a;
        const Eigen::Isometry3d X_WG = MakeGraspFrame(p_G, a, s);
        // The approximated palm test does not depend on l1 here.
        if (params.algorithm == GraspAlgorithm::kApproximated && !PalmOk(X_WG, 0)) continue;
        for (double l1 : openings) {
          if (FingerOk(X_WG, l1, 1.0) && FingerOk(X_WG, l1, -1.0) && PalmOk(X_WG, l1)) {
            Add(X_WG, l1, 2, i, vertical);
          }
        }
      }
    }
  }
};

}  // namespace

bool CheckLocalPlane(const PointIndex& index, const Vector3d& p, const Vector3d& n, double d,
                     double tolerance) {
  for (int j : index.FindWithin(p, d)) {
    if ((index.points().col(j) - p).dot(n) >= tolerance) return false;
  }
  return true;
}

bool CheckCuboid(const PointIndex& index, const Cuboid& cuboid) { return !index.AnyInside(cuboid); }

std::vector<GraspCandidate> GenerateGrasps(const OrientedCloud& cloud,
                                           const GenerationParams& params) {
  YOUBOT_THROW_UNLESS(cloud.points.cols() == cloud.normals.cols());
  if (cloud.empty()) return {};
  Generator gen(cloud, params);
  for (int i = 0; i < cloud.size(); ++i) gen.PhaseOne(i);
  for (int i = 0; i < cloud.size(); ++i) gen.PhaseTwo(i);
  return std::move(gen.out);
}

}  // namespace youbot::perception
