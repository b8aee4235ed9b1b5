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

  // passed[k]: the tests of `sides` pass for opening openings[k] over the neighbours, and with
  // `squeeze` also the squeeze test. shift = hl (phase I) or 0 (phase II). Every opening in one
  // pass over nb: the regions move with hl but their x and z extents do not, so a neighbour
  // outside those is skipped once instead of once per opening; an opening drops out when a
  // point blocks it, and the pass ends when none is left. Each opening's sums take its points
  // in nb's order, with the same expressions as one pass per opening: the same bits.
  void Pass(const std::vector<Local>& nb, bool phase_one, const std::vector<double>& openings,
            int sides, bool squeeze, std::vector<char>* passed) {
    const double r_pad2 = 0.25 * g_.finger_length * g_.finger_length;
    const double r_palm2 = 0.25 * g_.max_opening() * g_.max_opening();
    const double root = g_.finger_root(), tip = g_.tip_ahead, pad = g_.pad_centre();
    const double z_back = p_.approach_clearance > 0 ? root - p_.approach_clearance : root;
    const double hw = 0.5 * g_.finger_width, L4 = g_.finger_thickness;
    const bool approx = p_.algorithm == GraspAlgorithm::kApproximated;
    const double z_lo = approx ? z_back : std::min(z_back, root);
    const bool swept = approx ? p_.approach_clearance > 0 : true;
    const double c = std::cos(p_.friction_angle);
    const int min_hits = std::max(1, p_.finger_min_points);
    const int n_open = static_cast<int>(openings.size());
    state_.assign(n_open, Opening());
    alive_.clear();
    for (int k = 0; k < n_open; ++k) {
      state_[k].hl = 0.5 * openings[k];
      alive_.push_back(k);
    }
    for (const Local& q : nb) {
      if (alive_.empty()) break;
      const double x = q.x, z = q.z;
      const double xx = x * x, dz_pad = z - pad, dz_palm = z - root;
      const double dzz_pad = dz_pad * dz_pad, dzz_palm = dz_palm * dz_palm;
      // The l1-independent conjuncts of each test. The spheres' x² + dz² alone is a lower
      // bound of x² + dy² + dz² also in floating point (rounding is monotonic).
      const bool near_pad = approx && xx + dzz_pad < r_pad2;
      const bool in_finger = std::abs(x) < hw && z > z_lo && z < tip && swept;
      const bool in_band = std::abs(x) < hw && z > root && z < tip;
      const bool in_palm = (sides & kPalm) &&
                           (approx ? xx + dzz_palm < r_palm2 && root - z >= 0
                                   : std::abs(x) < 0.5 * g_.palm_width &&
                                         z > root - g_.palm_thickness && z < root);
      if (!near_pad && !in_finger && !in_band && !in_palm) continue;
      // The squeeze test's normals (the square root only for points it can count).
      bool faces[2] = {false, false};
      if (squeeze && in_band) {
        const double cn = c * q.n.norm();
        faces[0] = !(q.n.y() < cn);
        faces[1] = !(-q.n.y() < cn);
      }
      std::size_t kept = 0;
      for (const int k : alive_) {
        Opening& o = state_[k];
        const double hl = o.hl;
        const double y = q.y + (phase_one ? hl : 0.0);
        bool blocked = false;
        for (int side = 0; side < 2; ++side) {
          if (!(sides & (side == 0 ? kPos : kNeg))) continue;
          const double ys = side == 0 ? y : -y;  // mirrored: the finger at +hl
          bool hit = false;
          if (near_pad) {  // CheckLocalPlane on the pad, no tolerance: (q − pad)·(±s) ≥ 0 fails
            const double dy = ys - hl;
            if (xx + dy * dy + dzz_pad < r_pad2 && dy >= 0) hit = true;
          }
          // Finger cuboid swept back along −a (the exact algorithm's C1/C2 is part of it).
          if (in_finger && ys > hl && ys < hl + L4) hit = true;
          if (hit && ++o.hits[side] >= min_hits) blocked = true;
          if (in_band && InContactBand(x, ys, z, hl)) o.contact[side] += q.n;
        }
        if (in_palm && (approx ? xx + y * y + dzz_palm < r_palm2 : std::abs(y) < hl + L4)) {
          blocked = true;
        }
        // Squeeze: each face is the mean y_G of the contact band's points facing its pad.
        if (squeeze && in_band && InContactBand(x, std::abs(y), z, hl)) {
          const int side = y > 0 ? 0 : 1;
          if (faces[side]) {
            o.sum[side] += y;
            ++o.count[side];
          }
        }
        if (!blocked) alive_[kept++] = k;
      }
      alive_.resize(kept);
    }
    passed->assign(n_open, 0);
    for (const int k : alive_) {
      const Opening& o = state_[k];
      const Vector3d &pos = o.contact[0], &neg = o.contact[1];
      if ((sides & kPos) && !(pos.norm() > 1e-9 && pos.y() >= c * pos.norm())) continue;
      if ((sides & kNeg) && !(neg.norm() > 1e-9 && -neg.y() >= c * neg.norm())) continue;
      // True when the object's faces under the pads are at least L_min + min_squeeze apart:
      // closed fingers stop on the part instead of closing past it (a 1.5 cm wall in a gripper
      // that closes to 2 cm is not held). Means, so that sensor noise, which widens a wall's
      // extremes, averages out.
      if (squeeze && (o.count[0] == 0 || o.count[1] == 0 ||
                      !(o.sum[0] / o.count[0] - o.sum[1] / o.count[1] >=
                        g_.min_opening() + p_.min_squeeze))) {
        continue;
      }
      (*passed)[k] = 1;
    }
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
  // One opening's state in Pass: the sums of one pass per opening.
  struct Opening {
    double hl = 0;
    Vector3d contact[2] = {Vector3d::Zero(), Vector3d::Zero()};  // [+y pad, −y pad]
    double sum[2] = {0, 0};
    int count[2] = {0, 0};
    int hits[2] = {0, 0};  // points in each finger's regions so far
  };

  const GenerationParams& p_;
  const GripperParams& g_;
  std::vector<Opening> state_;  // scratch, per opening
  std::vector<int> alive_;      // scratch: the openings not blocked yet
};

struct Generator {
  const OrientedCloud& cloud;
  const GenerationParams& params;
  PointIndex index;
  std::vector<double> openings;
  std::vector<double> openings_one;  // phase I: those whose pad stands off p_i (l1/2 > c)
  std::vector<double> smallest, none;  // {L_min}, {0}: the tests that do not depend on l1
  std::vector<GraspCandidate> out;
  Eigen::Matrix3d axes;  // principal axes of the whole object, largest variance first
  Tester tester;
  std::vector<Local> nb;    // scratch
  std::vector<int> kept;    // scratch: the cloud index of nb[t]
  std::vector<char> passed;  // scratch: per opening, from Tester::Pass

  Generator(const OrientedCloud& c, const GenerationParams& p)
      : cloud(c), params(p), index(c.points, p.use_spatial_index), tester(p) {
    const GripperParams& g = params.gripper;
    const int steps = static_cast<int>(std::floor((g.max_opening() - g.min_opening()) /
                                                  g.opening_step + 1e-9));
    for (int k = 0; k <= steps; ++k) openings.push_back(g.min_opening() + k * g.opening_step);
    for (double l1 : openings) {
      if (0.5 * l1 > params.contact_clearance) openings_one.push_back(l1);
    }
    smallest = {openings.front()};
    none = {0.0};
    const Eigen::Matrix3Xd centred = c.points.colwise() - c.points.rowwise().mean();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(centred * centred.transpose());
    axes = eig.eigenvectors().rowwise().reverse();
    tester.Bounds(true, &box_lo[0], &box_hi[0]);
    tester.Bounds(false, &box_lo[1], &box_hi[1]);
  }

  // The points any direction of generating point i can test: one k-d tree query, a sphere
  // about p_i holding the F box of every direction (F's origin is within `offset` of p_i).
  std::vector<int> local;
  std::vector<std::vector<int>> near = std::vector<std::vector<int>>(1);  // Narrow, per depth
  Vector3d box_lo[2], box_hi[2];  // [phase one, phase two]

  void GatherPoint(int i, bool phase_one, double offset) {
    const Vector3d& lo = box_lo[phase_one ? 0 : 1];
    const Vector3d& hi = box_hi[phase_one ? 0 : 1];
    const double reach = lo.cwiseAbs().cwiseMax(hi.cwiseAbs()).norm() + offset + 1e-6;
    local = index.FindWithin(cloud.points.col(i), reach);
  }

  // The points of `local` that the F box can hold for some rotation of F about its axis k = u
  // through c (F's origin at F coordinates −t from c): those within the box's extent along u
  // and within its corners' distance of the axis. The directions of a generating point are
  // such rotations (phase I about s, phase II about a), so Gather need only look at these,
  // which keep local's order. The margin (1e-6 m, as in Bounds) is far above rounding (unit
  // normals: R is a rotation).
  void Narrow(const Vector3d& c, const Vector3d& u, int k, const Vector3d& t, bool phase_one,
              std::vector<int>* near) const {
    const Vector3d lo = box_lo[phase_one ? 0 : 1] - t, hi = box_hi[phase_one ? 0 : 1] - t;
    const Vector3d far = lo.cwiseAbs().cwiseMax(hi.cwiseAbs());
    const double margin = 1e-6;
    const double r = std::hypot(far((k + 1) % 3), far((k + 2) % 3)) + margin;
    near->clear();
    for (int j : local) {
      const Vector3d d = cloud.points.col(j) - c;
      const double along = d.dot(u);
      if (along < lo(k) - margin || along > hi(k) + margin) continue;
      if (d.squaredNorm() - along * along > r * r) continue;
      near->push_back(j);
    }
  }

  // Neighbours of a direction's frame F (axes R = [s×a, s, a], origin O) in F coordinates,
  // only those of `from` inside the F box.
  void Gather(const Eigen::Matrix3d& R, const Vector3d& O, bool phase_one,
              const std::vector<int>& from) {
    const Vector3d& lo = box_lo[phase_one ? 0 : 1];
    const Vector3d& hi = box_hi[phase_one ? 0 : 1];
    const Eigen::Matrix3d Rt = R.transpose();
    // Every point is written and only those inside are kept (no branch on a coin toss, about
    // half are inside); their normals after, for those kept.
    nb.resize(from.size());
    kept.resize(from.size());
    std::size_t m = 0;
    for (int j : from) {
      const Vector3d q = Rt * (cloud.points.col(j) - O);
      const bool outside = (q.x() < lo.x()) | (q.y() < lo.y()) | (q.z() < lo.z()) |
                           (q.x() > hi.x()) | (q.y() > hi.y()) | (q.z() > hi.z());
      nb[m].x = q.x();
      nb[m].y = q.y();
      nb[m].z = q.z();
      kept[m] = j;
      m += outside ? 0 : 1;
    }
    nb.resize(m);
    for (std::size_t t = 0; t < m; ++t) nb[t].n = Rt * cloud.normals.col(kept[t]);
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
    Vector3d s_near;  // the sliding axis near[0] is for
    for (int k = 0; k < samples; ++k) {
      Vector3d a = Rotate(a0, n, 2 * kPi * k / samples);
      Vector3d s = n;
      const bool vertical = Snap(params.vertical_snap, &a, &s);
      const Eigen::Matrix3d R = Axes(a, s);
      const Vector3d O = p + params.contact_clearance * s - g.pad_centre() * a;
      // The approaches rotate about s (n, or the snapped one): O = c − pad_centre·a.
      if (k == 0 || s != s_near) {
        s_near = s;
        Narrow(p + params.contact_clearance * s, s, 1, Vector3d(0, 0, g.pad_centre()), true,
               &near[0]);
      }
      Gather(R, O, true, near[0]);
      // The +y finger does not depend on l1 (y_G − l1/2 = y_F).
      tester.Pass(nb, true, smallest, Tester::kPos, false, &passed);
      if (!passed[0]) continue;
      tester.Pass(nb, true, openings_one, Tester::kNeg | Tester::kPalm, true, &passed);
      for (std::size_t j = 0; j < openings_one.size(); ++j) {
        const double l1 = openings_one[j];
        if (passed[j]) Add(R, O - 0.5 * l1 * s, l1, 1, i, vertical);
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
    const std::size_t depths = params.palm_depths.size();
    if (near.size() < depths) near.resize(depths);
    Vector3d a_near;  // the approach near[] is for
    for (int k = 0; k < samples; ++k) {
      Vector3d a = a_raw;
      Vector3d s = Rotate(s0, a_raw, kPi * k / samples);
      const bool vertical = Snap(params.vertical_snap, &a, &s);
      const Eigen::Matrix3d R = Axes(a, s);
      // The sliding directions rotate about a (−n_i, or the snapped one).
      const bool renarrow = k == 0 || a != a_near;
      a_near = a;
      for (std::size_t d = 0; d < depths; ++d) {
        const double f = params.palm_depths[d];
        const double z_s = g.finger_root() + f * g.finger_length;  // z_G of p_i
        const Vector3d p_G = p - z_s * a;
        if (renarrow) Narrow(p_G, a, 2, Vector3d::Zero(), false, &near[d]);
        Gather(R, p_G, false, near[d]);
        int sides = Tester::kPos | Tester::kNeg | Tester::kPalm;
        if (params.algorithm == GraspAlgorithm::kApproximated) {
          // The approximated palm test does not depend on l1 here.
          tester.Pass(nb, false, none, Tester::kPalm, false, &passed);
          if (!passed[0]) continue;
          sides &= ~Tester::kPalm;
        }
        tester.Pass(nb, false, openings, sides, true, &passed);
        for (std::size_t j = 0; j < openings.size(); ++j) {
          if (passed[j]) Add(R, p_G, openings[j], 2, i, vertical);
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
