#include "contact_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "youbot/core/frames.hpp"

namespace youbot::hw::internal {
namespace {

using Eigen::Vector3d;

int Divisions(double extent, double spacing) {
  return std::clamp(static_cast<int>(std::ceil(extent / spacing)), 1, 6);
}

/// Surface points of a box grid (every grid point with one coordinate at an extreme).
std::vector<Vector3d> BoxSamples(const Vector3d& half, double spacing) {
  std::vector<Vector3d> out;
  const int nx = Divisions(2 * half.x(), spacing), ny = Divisions(2 * half.y(), spacing),
            nz = Divisions(2 * half.z(), spacing);
  for (int i = 0; i <= nx; ++i) {
    for (int j = 0; j <= ny; ++j) {
      for (int k = 0; k <= nz; ++k) {
        if (i != 0 && i != nx && j != 0 && j != ny && k != 0 && k != nz) continue;
        out.emplace_back(-half.x() + 2 * half.x() * i / nx, -half.y() + 2 * half.y() * j / ny,
                         -half.z() + 2 * half.z() * k / nz);
      }
    }
  }
  return out;
}

std::vector<Vector3d> CylinderSamples(double r, double hl, double spacing) {
  std::vector<Vector3d> out;
  const int n_ring = 16;
  const int n_z = Divisions(2 * hl, spacing);
  for (int k = 0; k <= n_z; ++k) {
    const double z = -hl + 2 * hl * k / n_z;
    for (int i = 0; i < n_ring; ++i) {
      const double a = 2 * core::kPi * i / n_ring;
      out.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  }
  for (double z : {-hl, hl}) {
    out.emplace_back(0, 0, z);
    for (int i = 0; i < 8; ++i) {
      const double a = 2 * core::kPi * (i + 0.5) / 8;
      out.emplace_back(0.5 * r * std::cos(a), 0.5 * r * std::sin(a), z);
    }
  }
  return out;
}

std::vector<Vector3d> PrismSamples(const Vector3d& h, double spacing) {
  // Cross-section triangle (x, z): (-hx, -hz), (hx, -hz), (0, hz); extruded along y.
  std::vector<Vector3d> out;
  const int ny = Divisions(2 * h.y(), spacing);
  const int nx = Divisions(2 * h.x(), spacing);
  const Eigen::Vector2d tri[3] = {{-h.x(), -h.z()}, {h.x(), -h.z()}, {0, h.z()}};
  for (int j = 0; j <= ny; ++j) {
    const double y = -h.y() + 2 * h.y() * j / ny;
    for (int e = 0; e < 3; ++e) {  // triangle edges
      const Eigen::Vector2d a = tri[e], b = tri[(e + 1) % 3];
      for (int i = 0; i < nx; ++i) {
        const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / nx);
        out.emplace_back(p.x(), y, p.y());
      }
    }
    if (j == 0 || j == ny) out.emplace_back(0, y, -h.z() / 3);  // end-cap centroid
  }
  return out;
}

}  // namespace

ContactShape MakeContactShape(const core::ShapePart& part, double spacing) {
  ContactShape s;
  s.kind = part.kind;
  s.X_BS = part.X_OS;
  switch (part.kind) {
    case core::ShapeKind::kBox:
      s.half = 0.5 * part.size;
      s.samples_S = BoxSamples(s.half, spacing);
      s.bound_radius = s.half.norm();
      break;
    case core::ShapeKind::kPrism:
      s.half = 0.5 * part.size;
      s.samples_S = PrismSamples(s.half, spacing);
      s.bound_radius = s.half.norm();
      break;
    case core::ShapeKind::kSphere:
      s.radius = part.radius;
      s.bound_radius = part.radius;
      break;
    case core::ShapeKind::kCylinder:
      s.radius = part.radius;
      s.half_length = 0.5 * part.length;
      s.samples_S = CylinderSamples(s.radius, s.half_length, spacing);
      s.bound_radius = std::hypot(s.radius, s.half_length);
      break;
    case core::ShapeKind::kCompound:
      break;
  }
  return s;
}

ContactShape MakeBoxShape(const Eigen::Vector3d& size, const Eigen::Isometry3d& X_BS,
                          double spacing) {
  core::ShapePart part;
  part.kind = core::ShapeKind::kBox;
  part.size = size;
  part.X_OS = X_BS;
  return MakeContactShape(part, spacing);
}

double CalcSignedDistance(const ContactShape& s, const Vector3d& p, Vector3d* n) {
  switch (s.kind) {
    case core::ShapeKind::kSphere: {
      const double d = p.norm();
      *n = d > 1e-12 ? Vector3d(p / d) : Vector3d::UnitZ();
      return d - s.radius;
    }
    case core::ShapeKind::kBox: {
      const Vector3d q = p.cwiseAbs() - s.half;
      const Vector3d outside = q.cwiseMax(0.0);
      const double out_norm = outside.norm();
      if (out_norm > 0) {
        *n = outside.cwiseProduct(p.cwiseSign()) / out_norm;
        return out_norm;
      }
      int axis = 0;
      q.maxCoeff(&axis);
      *n = Vector3d::Zero();
      (*n)[axis] = p[axis] >= 0 ? 1.0 : -1.0;
      return q[axis];
    }
    case core::ShapeKind::kCylinder: {
      const double rho = std::hypot(p.x(), p.y());
      const double dr = rho - s.radius;
      const double dz = std::abs(p.z()) - s.half_length;
      const Vector3d radial =
          rho > 1e-12 ? Vector3d(p.x() / rho, p.y() / rho, 0) : Vector3d::UnitX();
      const Vector3d axial(0, 0, p.z() >= 0 ? 1.0 : -1.0);
      if (dr > 0 && dz > 0) {
        const double d = std::hypot(dr, dz);
        *n = (dr * radial + dz * axial) / d;
        return d;
      }
      if (dr > dz) {
        *n = radial;
        return dr;
      }
      *n = axial;
      return dz;
    }
    case core::ShapeKind::kPrism: {
      const Vector3d& h = s.half;
      const double len = std::hypot(2 * h.z(), h.x());
      const Vector3d planes_n[5] = {{0, 0, -1},
                                    {2 * h.z() / len, 0, h.x() / len},
                                    {-2 * h.z() / len, 0, h.x() / len},
                                    {0, 1, 0},
                                    {0, -1, 0}};
      const double slant_d = (2 * h.z() * h.x() - h.x() * h.z()) / len;  // n·(hx, 0, -hz)
      const double planes_d[5] = {h.z(), slant_d, slant_d, h.y(), h.y()};
      double best = -std::numeric_limits<double>::infinity();
      for (int i = 0; i < 5; ++i) {
        const double d = planes_n[i].dot(p) - planes_d[i];
        if (d > best) {
          best = d;
          *n = planes_n[i];
        }
      }
      return best;
    }
    case core::ShapeKind::kCompound:
      break;
  }
  *n = Vector3d::UnitZ();
  return std::numeric_limits<double>::infinity();
}

void CalcContacts(const ContactShape& a, const Eigen::Isometry3d& X_WA, const ContactShape& b,
                  const Eigen::Isometry3d& X_WB, std::vector<ContactPoint>* out) {
  const bool a_sphere = a.kind == core::ShapeKind::kSphere;
  const bool b_sphere = b.kind == core::ShapeKind::kSphere;
  Vector3d n_S;
  if (a_sphere || b_sphere) {
    // Sphere centre against the other shape's exact distance.
    const ContactShape& sphere = a_sphere ? a : b;
    const ContactShape& other = a_sphere ? b : a;
    const Eigen::Isometry3d& X_WSph = a_sphere ? X_WA : X_WB;
    const Eigen::Isometry3d& X_WO = a_sphere ? X_WB : X_WA;
    const Vector3d c_W = X_WSph.translation();
    const Vector3d c_O = X_WO.inverse() * c_W;
    const double d = CalcSignedDistance(other, c_O, &n_S);
    if (d < sphere.radius) {
      const Vector3d n_W = X_WO.linear() * n_S;  // pushes the sphere out of `other`
      ContactPoint c{c_W - sphere.radius * n_W, a_sphere ? n_W : Vector3d(-n_W), sphere.radius - d};
      out->push_back(c);
    }
    return;
  }
  const Eigen::Isometry3d X_BA = X_WB.inverse() * X_WA;
  for (const Vector3d& p_A : a.samples_S) {
    const Vector3d p_B = X_BA * p_A;
    if (p_B.squaredNorm() > b.bound_radius * b.bound_radius) continue;
    const double d = CalcSignedDistance(b, p_B, &n_S);
    if (d < 0) out->push_back({X_WA * p_A, X_WB.linear() * n_S, -d});
  }
  const Eigen::Isometry3d X_AB = X_BA.inverse();
  for (const Vector3d& p_B : b.samples_S) {
    const Vector3d p_A = X_AB * p_B;
    if (p_A.squaredNorm() > a.bound_radius * a.bound_radius) continue;
    const double d = CalcSignedDistance(a, p_A, &n_S);
    if (d < 0) out->push_back({X_WB * p_B, -(X_WA.linear() * n_S), -d});
  }
}

void CalcFloorContacts(const ContactShape& a, const Eigen::Isometry3d& X_WA,
                       std::vector<ContactPoint>* out) {
  if (X_WA.translation().z() > a.bound_radius) return;
  if (a.kind == core::ShapeKind::kSphere) {
    const double d = X_WA.translation().z() - a.radius;
    if (d < 0) {
      out->push_back({X_WA.translation() - a.radius * Vector3d::UnitZ(), Vector3d::UnitZ(), -d});
    }
    return;
  }
  for (const Vector3d& p_A : a.samples_S) {
    const Vector3d p_W = X_WA * p_A;
    if (p_W.z() < 0) out->push_back({p_W, Vector3d::UnitZ(), -p_W.z()});
  }
}

}  // namespace youbot::hw::internal
