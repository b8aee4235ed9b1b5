#include "scene_overlap.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "youbot/core/frames.hpp"

namespace youbot::hw::internal {
namespace {

struct Obb {
  Eigen::Isometry3d X_WS;
  Eigen::Vector3d half;  // half extents [m]
};

Eigen::Vector3d HalfExtents(const core::ShapePart& p) {
  switch (p.kind) {
    case core::ShapeKind::kBox:
    case core::ShapeKind::kPrism:
      return 0.5 * p.size;
    case core::ShapeKind::kSphere:
      return Eigen::Vector3d::Constant(p.radius);
    case core::ShapeKind::kCylinder:
      return Eigen::Vector3d(p.radius, p.radius, 0.5 * p.length);
    case core::ShapeKind::kCompound:
      break;
  }
  return Eigen::Vector3d::Zero();
}

/// Separating-axis penetration depth of two OBBs (≤ 0 when separated).
double ObbPenetration(const Obb& a, const Obb& b) {
  const Eigen::Matrix3d Ra = a.X_WS.linear();
  const Eigen::Matrix3d Rb = b.X_WS.linear();
  const Eigen::Vector3d t = b.X_WS.translation() - a.X_WS.translation();
  double depth = std::numeric_limits<double>::infinity();
  const auto test = [&](const Eigen::Vector3d& axis_in) {
    const double n = axis_in.norm();
    if (n < 1e-9) return;
    const Eigen::Vector3d axis = axis_in / n;
    const double ra = (Ra.transpose() * axis).cwiseAbs().dot(a.half);
    const double rb = (Rb.transpose() * axis).cwiseAbs().dot(b.half);
    depth = std::min(depth, ra + rb - std::abs(t.dot(axis)));
  };
  for (int i = 0; i < 3; ++i) {
    test(Ra.col(i));
    test(Rb.col(i));
    for (int k = 0; k < 3; ++k) test(Ra.col(i).cross(Rb.col(k)));
  }
  return depth;
}

/// Penetration of a sphere (centre p_W, radius r) into an OBB.
double SphereObbPenetration(const Eigen::Vector3d& p_W, double r, const Obb& b) {
  const Eigen::Vector3d p_S = b.X_WS.inverse() * p_W;
  const Eigen::Vector3d closest = p_S.cwiseMax(-b.half).cwiseMin(b.half);
  const double d = (p_S - closest).norm();
  if (d > 0) return r - d;
  const double inside = (b.half - p_S.cwiseAbs()).minCoeff();  // centre inside the box
  return r + inside;
}

double PartPenetration(const core::ShapePart& pa, const Eigen::Isometry3d& X_WA,
                       const core::ShapePart& pb, const Eigen::Isometry3d& X_WB) {
  const bool sa = pa.kind == core::ShapeKind::kSphere;
  const bool sb = pb.kind == core::ShapeKind::kSphere;
  if (sa && sb) return pa.radius + pb.radius - (X_WA.translation() - X_WB.translation()).norm();
  if (sa) return SphereObbPenetration(X_WA.translation(), pa.radius, Obb{X_WB, HalfExtents(pb)});
  if (sb) return SphereObbPenetration(X_WB.translation(), pb.radius, Obb{X_WA, HalfExtents(pa)});
  return ObbPenetration(Obb{X_WA, HalfExtents(pa)}, Obb{X_WB, HalfExtents(pb)});
}

double LowestPointOfPart(const core::ShapePart& p, const Eigen::Isometry3d& X_WS) {
  const Eigen::Matrix3d R = X_WS.linear();
  const double z = X_WS.translation().z();
  switch (p.kind) {
    case core::ShapeKind::kSphere:
      return z - p.radius;
    case core::ShapeKind::kCylinder: {
      const Eigen::Vector3d a = R.col(2);  // axis in W
      const double radial = p.radius * std::sqrt(std::max(0.0, 1 - a.z() * a.z()));
      return z - 0.5 * p.length * std::abs(a.z()) - radial;
    }
    case core::ShapeKind::kPrism: {
      const Eigen::Vector3d h = 0.5 * p.size;  // vertices: base corners and apex ridge
      double lo = std::numeric_limits<double>::infinity();
      for (int sy : {-1, 1}) {
        for (int sx : {-1, 1}) {
          lo = std::min(lo, (X_WS * Eigen::Vector3d(sx * h.x(), sy * h.y(), -h.z())).z());
        }
        lo = std::min(lo, (X_WS * Eigen::Vector3d(0, sy * h.y(), h.z())).z());
      }
      return lo;
    }
    case core::ShapeKind::kBox:
    case core::ShapeKind::kCompound:
      break;
  }
  const Eigen::Vector3d h = 0.5 * p.size;
  return z - R.row(2).cwiseAbs().dot(h);
}

}  // namespace

double CalcLowestPoint(const core::SceneObject& object) {
  double lo = std::numeric_limits<double>::infinity();
  for (const core::ShapePart& p : object.parts) {
    lo = std::min(lo, LowestPointOfPart(p, object.X_WO * p.X_OS));
  }
  return lo;
}

bool ObjectsOverlap(const core::SceneObject& a, const core::SceneObject& b) {
  for (const core::ShapePart& pa : a.parts) {
    for (const core::ShapePart& pb : b.parts) {
      if (PartPenetration(pa, a.X_WO * pa.X_OS, pb, b.X_WO * pb.X_OS) > kOverlapTolerance) {
        return true;
      }
    }
  }
  return false;
}

core::SceneObject MakeChassisObject(const core::Pose2d& X_WB) {
  core::SceneObject chassis;
  chassis.id = "robot";
  chassis.fixed = true;
  core::ShapePart box;
  box.kind = core::ShapeKind::kBox;
  box.size = Eigen::Vector3d(0.570, 0.357, 0.122);
  box.X_OS.translation() = Eigen::Vector3d(0, 0, 0.015 + 0.061);
  chassis.parts.push_back(box);
  chassis.X_WO = core::ToIsometry(X_WB);
  return chassis;
}

}  // namespace youbot::hw::internal
