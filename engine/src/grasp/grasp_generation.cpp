#include "youbot/perception/grasp/grasp_generation.hpp"

#include <algorithm>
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

// A neighbour of the generating point in the frame F of one direction (axes of G, origin O).
struct Local {
  double x, y, z;  // [m]
  Vector3d n;      // normal in F
};

// All tests of one grasp, written in the grasp frame G (x = s × a, y = s, z = a, origin p_G):
// the same regions as MakeGripperCuboids / SweepBack / CheckLocalPlane, so that one k-d tree
// query per direction serves every opening (y_G = y_F + shift).
class Tester {
 public:
  Tester(const GenerationParams& params) : p_(params), g_(params.gripper) {}

  enum Side { kPos = 1, kNeg = 2, kPalm = 4 };

  // True when the tests of `sides` pass for opening l1 over the neighbours.
  bool Pass(const std::vector<Local>& nb, double shift, double l1, int sides) const {
    const double hl = 0.5 * l1;
    const double r_pad2 = 0.25 * g_.finger_length * g_.finger_length;
    const double r_palm2 = 0.25 * g_.max_opening() * g_.max_opening();
    const double root = g_.finger_root(), tip = g_.tip_ahead, pad = g_.pad_centre();
    const double z_back = p_.approach_clearance > 0 ? root - p_.approach_clearance : root;
    const double hw = 0.5 * g_.finger_width, L4 = g_.finger_thickness;
    const bool approx = p_.algorithm == GraspAlgorithm::kApproximated;
    Vector3d contact_pos = Vector3d::Zero(), contact_neg = Vector3d::Zero();
    for (const Local& q : nb) {
      const double x = q.x, y = q.y + shift, z = q.z;
      const bool in_width = std::abs(x) < hw;
      for (int side = 0; side < 2; ++side) {
        if (!(sides & (side == 0 ? kPos : kNeg))) continue;
        const double ys = side == 0 ? y : -y;  // mirrored: the finger at +hl
        if (approx) {  // CheckLocalPlane on the pad, no tolerance: (q − pad)·(±s) ≥ 0 fails
          const double dy = ys - hl, dz = z - pad;
          if (x * x + dy * dy + dz * dz < r_pad2 && dy >= 0) return false;
        }
        // Finger cuboid swept back along −a (the exact algorithm's C1/C2 is part of it).
        const double z_lo = approx ? z_back : std::min(z_back, root);
        if (in_width && ys > hl && ys < hl + L4 && z > z_lo && z < tip &&
            (approx ? p_.approach_clearance > 0 : true)) {
          return false;
        }
        if (InContactBand(x, ys, z, hl)) {
          (side == 0 ? contact_pos : contact_neg) += q.n;
        }
      }
      if (sides & kPalm) {
        if (approx) {
          const double dz = z - root;
          if (x * x + y * y + dz * dz < r_palm2 && root - z >= 0) return false;
        } else if (std::abs(x) < 0.5 * g_.palm_width && std::abs(y) < hl + L4 &&
                   z > root - g_.palm_thickness && z < root) {
          return false;
        }
      }
    }
    const double c = std::cos(p_.friction_angle);
    if ((sides & kPos) && !(contact_pos.norm() > 1e-9 && contact_pos.y() >= c * contact_pos.norm())) {
      return false;
    }
    if ((sides & kNeg) && !(contact_neg.norm() > 1e-9 && -contact_neg.y() >= c * contact_neg.norm())) {
      return false;
    }
    return true;
  }

  // True when the object's faces under the pads are at least L_min + min_squeeze apart: closed
  // fingers stop on the part instead of closing past it (a 1.5 cm wall in a gripper that closes
  // to 2 cm is not held). Each face is the mean y_G of the contact test's points whose normal
  // faces that pad, so that sensor noise, which widens a wall's extremes, averages out.
  bool Squeezes(const std::vector<Local>& nb, double shift, double l1) const {
    const double hl = 0.5 * l1;
    const double c = std::cos(p_.friction_angle);
    double sum[2] = {0, 0};
    int count[2] = {0, 0};
    for (const Local& q : nb) {
      const double y = q.y + shift;
      if (!InContactBand(q.x, std::abs(y), q.z, hl)) continue;
      const int side = y > 0 ? 0 : 1;
      if ((side == 0 ? q.n.y() : -q.n.y()) < c * q.n.norm()) continue;
      sum[side] += y;
      ++count[side];
    }
    if (count[0] == 0 || count[1] == 0) return false;
    return sum[0] / count[0] - sum[1] / count[1] >= g_.min_opening() + p_.min_squeeze;
  }

  // The contact test's region of the finger at +hl (ys: y_G mirrored onto that side): within
  // contact_depth in front of the pad, across its width, between the finger root and the tip.
  bool InContactBand(double x, double ys, double z, double hl) const {
    return std::abs(x) < 0.5 * g_.finger_width && ys > hl - p_.contact_depth && ys < hl &&
           z > g_.finger_root() && z < g_.tip_ahead;
  }

  // Box in F (lo, hi) that holds every region for every opening.
  void Bounds(bool phase_one, Vector3d* lo, Vector3d* hi) const {
    const double ym = std::max({g_.finger_thickness, 0.5 * g_.finger_length, p_.contact_depth});
    const double xm = std::max({0.5 * g_.finger_width, 0.5 * g_.palm_width,
                                0.5 * g_.finger_length, 0.5 * g_.max_opening()});
    const double root = g_.finger_root();
    const double z_lo = std::min({root - g_.palm_thickness, root - p_.approach_clearance,
                                  g_.pad_centre() - 0.5 * g_.finger_length,
                                  root - 0.5 * g_.max_opening()});
    const double z_hi = std::max({g_.tip_ahead, g_.pad_centre() + 0.5 * g_.finger_length,
                                  root + 0.5 * g_.max_opening()});
    const double half_open = 0.5 * g_.max_opening();
    const double y_lo = phase_one ? -(g_.max_opening() + ym) : -(half_open + ym);
    const double y_hi = phase_one ? ym : half_open + ym;
    *lo = Vector3d(-xm, y_lo, z_lo) - Vector3d::Constant(1e-6);
    *hi = Vector3d(xm, y_hi, z_hi) + Vector3d::Constant(1e-6);
  }

 private:
  const GenerationParams& p_;
  const GripperParams& g_;
};

struct Generator {
  const OrientedCloud& cloud;
  const GenerationParams& params;
  PointIndex index;
  std::vector<double> openings;
  std::vector<GraspCandidate> out;
  Eigen::Matrix3d axes;  // principal axes of the whole object, largest variance first
  Tester tester;
  std::vector<Local> nb;  // scratch

  Generator(const OrientedCloud& c, const GenerationParams& p)
      : cloud(c), params(p), index(c.points, p.use_spatial_index), tester(p) {
    const GripperParams& g = params.gripper;
    const int steps = static_cast<int>(std::floor((g.max_opening() - g.min_opening()) /
                                                  g.opening_step + 1e-9));
    for (int k = 0; k <= steps; ++k) openings.push_back(g.min_opening() + k * g.opening_step);
    const Eigen::Matrix3Xd centred = c.points.colwise() - c.points.rowwise().mean();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(centred * centred.transpose());
    axes = eig.eigenvectors().rowwise().reverse();
    tester.Bounds(true, &box_lo[0], &box_hi[0]);
    tester.Bounds(false, &box_lo[1], &box_hi[1]);
  }

  // The points any direction of generating point i can test: one k-d tree query, a sphere
  // about p_i holding the F box of every direction (F's origin is within `offset` of p_i).
  std::vector<int> local;
  Vector3d box_lo[2], box_hi[2];  // [phase one, phase two]

  void GatherPoint(int i, bool phase_one, double offset) {
    const Vector3d& lo = box_lo[phase_one ? 0 : 1];
    const Vector3d& hi = box_hi[phase_one ? 0 : 1];
    const double reach = lo.cwiseAbs().cwiseMax(hi.cwiseAbs()).norm() + offset + 1e-6;
    local = index.FindWithin(cloud.points.col(i), reach);
  }

  // Neighbours of a direction's frame F (axes R = [s×a, s, a], origin O) in F coordinates,
  // only those inside the F box.
  void Gather(const Eigen::Matrix3d& R, const Vector3d& O, bool phase_one) {
    const Vector3d& lo = box_lo[phase_one ? 0 : 1];
    const Vector3d& hi = box_hi[phase_one ? 0 : 1];
    const Eigen::Matrix3d Rt = R.transpose();
    nb.clear();
    for (int j : local) {
      const Vector3d q = Rt * (cloud.points.col(j) - O);
      if ((q.array() < lo.array()).any() || (q.array() > hi.array()).any()) continue;
      nb.push_back({q.x(), q.y(), q.z(), Rt * cloud.normals.col(j)});
    }
  }

  void Add(const Eigen::Matrix3d& R, const Vector3d& p_G, double l1, int phase, int point,
           bool vertical) {
    GraspCandidate c;
    c.position = p_G;
    c.approach = R.col(2);
    c.closing = R.col(1);
    c.opening = l1;
    c.phase = phase;
    c.point = point;
    c.vertical = vertical;
    out.push_back(c);
  }

  static Eigen::Matrix3d Axes(const Vector3d& a, const Vector3d& s) {
    Eigen::Matrix3d R;
    R.col(0) = s.cross(a);
    R.col(1) = s;
    R.col(2) = a;
    return R;
  }

  // Phase I: a finger pad faces p_i (contact_clearance off it), sliding axis = n_i; approach
  // directions around n_i. G(l1) = O − (l1/2)·s with O = p_i + c·s − pad_centre·a.
  void PhaseOne(int i) {
    const GripperParams& g = params.gripper;
    const Vector3d p = cloud.points.col(i);
    const Vector3d n = cloud.normals.col(i);
    if (params.algorithm == GraspAlgorithm::kApproximated &&
        !CheckLocalPlane(index, p, n, 0.5 * g.finger_length, params.plane_tolerance)) {
      return;
    }
    GatherPoint(i, true, params.contact_clearance + std::abs(g.pad_centre()));
    const Vector3d a0 = Perpendicular(n, -Vector3d::UnitZ());
    const int samples = std::max(1, params.approach_samples);
    for (int k = 0; k < samples; ++k) {
      Vector3d a = Rotate(a0, n, 2 * kPi * k / samples);
      Vector3d s = n;
      const bool vertical = Snap(params.vertical_snap, &a, &s);
      const Eigen::Matrix3d R = Axes(a, s);
      const Vector3d O = p + params.contact_clearance * s - g.pad_centre() * a;
      Gather(R, O, true);
      // The +y finger does not depend on l1 (y_G − l1/2 = y_F).
      if (!tester.Pass(nb, 0.5 * openings.front(), openings.front(), Tester::kPos)) continue;
      for (double l1 : openings) {
        if (0.5 * l1 <= params.contact_clearance) continue;
        if (tester.Pass(nb, 0.5 * l1, l1, Tester::kNeg | Tester::kPalm) &&
            tester.Squeezes(nb, 0.5 * l1, l1)) {
          Add(R, O - 0.5 * l1 * s, l1, 1, i, vertical);
        }
      }
    }
  }

  // Phase II: the palm faces p_i (a = −n_i); sliding directions ⊥ a, several depths.
  void PhaseTwo(int i) {
    const GripperParams& g = params.gripper;
    const Vector3d p = cloud.points.col(i);
    const Vector3d n = cloud.normals.col(i);
    if (params.algorithm == GraspAlgorithm::kApproximated &&
        !CheckLocalPlane(index, p, n, 0.5 * g.max_opening(), params.plane_tolerance)) {
      return;
    }
    double depth = 0;
    for (double f : params.palm_depths) {
      depth = std::max(depth, std::abs(g.finger_root() + f * g.finger_length));
    }
    GatherPoint(i, false, depth);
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
      const Eigen::Matrix3d R = Axes(a, s);
      for (double f : params.palm_depths) {
        const double z_s = g.finger_root() + f * g.finger_length;  // z_G of p_i
        const Vector3d p_G = p - z_s * a;
        Gather(R, p_G, false);
        int sides = Tester::kPos | Tester::kNeg | Tester::kPalm;
        if (params.algorithm == GraspAlgorithm::kApproximated) {
          // The approximated palm test does not depend on l1 here.
          if (!tester.Pass(nb, 0, 0, Tester::kPalm)) continue;
          sides &= ~Tester::kPalm;
        }
        for (double l1 : openings) {
          if (tester.Pass(nb, 0, l1, sides) && tester.Squeezes(nb, 0, l1)) {
            Add(R, p_G, l1, 2, i, vertical);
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
