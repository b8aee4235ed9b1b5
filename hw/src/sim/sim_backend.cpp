#include "youbot/hw/sim_backend.hpp"

#include <Simbody.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <random>
#include <thread>
#include <utility>

#include "contact_geometry.hpp"
#include "youbot/core/frames.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot_dynamics.hpp"

namespace youbot::hw {
namespace {

using core::ArmVector;
using Eigen::Isometry3d;
using Eigen::Vector3d;
using internal::ContactPoint;
using internal::ContactShape;

// ---------------------------------------------------------------- constants of the model

constexpr double kGravity = 9.81;        // [m/s²], along -z of W
constexpr double kContactOmega = 200.0;  // [rad/s] natural frequency of a contact pair
constexpr double kContactZeta = 0.5;     // damping ratio of a contact pair
constexpr double kFrictionSlip = 0.01;   // [m/s] regularisation speed of Coulomb friction
constexpr double kFloorFriction = 0.6;
// [m] lever arm of rolling and spinning resistance: the moment opposing a contact pair's relative
// turning is kRollingLever · f_n per contact point. Rolling: hard plastic or wood on wood, about
// 1 % of a 16 mm ball's radius; spinning: Coulomb friction over a contact patch of 0.5 mm radius
// (2/3 · 0.6 · 0.5 mm). Without it a released ball rolls or spins on for ever at the speed the
// release gave it: a point contact has no moment of its own.
constexpr double kRollingLever = 2e-4;
constexpr double kRollingSlip = 0.05;  // [rad/s] regularisation speed of that moment
constexpr double kRobotFriction = 0.9;      // rubber pads, plastic links
constexpr double kJointDamping = 0.05;      // [N·m·s/rad] viscous friction of every arm joint
constexpr double kLimitMargin = 0.005;      // [rad] set-points stay this far inside the limits
constexpr double kBaseVelocityTau = 0.05;   // [s] time constant of the base velocity loop
constexpr double kRestSpeed = 0.005;        // [m/s] below this a free body counts as resting
constexpr double kRestAngularSpeed = 0.05;  // [rad/s]
constexpr double kRestTime = 0.3;           // [s] resting this long locks the mobiliser
constexpr double kWakeMargin = 0.04;        // [m] robot/moving body this close unlocks it
constexpr double kGripperStroke = 0.023;    // [m] opening range above the finger offset
constexpr double kPadContactDepth = 2e-4;   // [m] a pad deeper than this is stopped by the object
// The grip: no constraint holds a grasped object, only the pads' compliant contact and friction.
// Each finger pad is a rubber patch of normal and tangential stiffness kPadStiffness; the coupled
// fingers close until each pad presses with kGripForce (the finger motor's stall force), and
// keep pressing with it while the object moves in the hand. Friction at a pad is a soft-finger
// contact that sticks: a tangential spring and a torsional spring (about the pad's normal) to
// where the object was when it stuck, limited together by the ellipse
// (|f_t| / μN)² + (|m_n| / (μN·e))² ≤ 1, e the patch's RMS radius. Beyond it the object slips
// (the anchor slides with it), so a pinch on an edge (e → 0), too little squeeze (N → 0) or an
// object too heavy for μ·2N turns or slides out of the fingers.
constexpr double kPadStiffness = 8000.0;  // [N/m] per pad, normal and tangential
constexpr double kPadZeta = 0.5;          // damping ratio of a pad against the held object
constexpr double kGripForce = 4.0;        // [N] per pad, the fingers' squeeze at stall
constexpr double kMinPatchRadius = 1e-3;  // [m] a point contact's torsional lever

const ArmVector kKp = (ArmVector() << 250, 250, 150, 60, 15).finished();  // [N·m/rad]
const ArmVector kKd = (ArmVector() << 15, 15, 8, 2.5, 0.5).finished();    // [N·m·s/rad]

SimTK::Vec3 ToVec3(const Vector3d& v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }
Vector3d ToEigen(const SimTK::Vec3& v) { return Vector3d(v[0], v[1], v[2]); }

SimTK::Transform ToTransform(const Isometry3d& X) {
  SimTK::Mat33 R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = X.linear()(i, j);
  }
  return SimTK::Transform(SimTK::Rotation(R), ToVec3(X.translation()));
}

Isometry3d ToIsometry(const SimTK::Transform& X) {
  Isometry3d out = Isometry3d::Identity();
  const SimTK::Mat33& R = X.R().asMat33();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.linear()(i, j) = R(i, j);
  }
  out.translation() = ToEigen(X.p());
  return out;
}

/// Rotation that maps z onto `axis` (Simbody's Pin turns about z).
Isometry3d AxisFrame(const Vector3d& axis) {
  Isometry3d X = Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), axis).toRotationMatrix();
  return X;
}

/// Mass properties of a (possibly compound) object about its origin O, uniform density.
SimTK::MassProperties CalcObjectMassProperties(const core::SceneObject& object) {
  double volume = 0;
  std::vector<double> v;
  for (const core::ShapePart& p : object.parts) {
    double vi = 0;
    switch (p.kind) {
      case core::ShapeKind::kBox:
        vi = p.size.prod();
        break;
      case core::ShapeKind::kPrism:
        vi = 0.5 * p.size.prod();
        break;
      case core::ShapeKind::kSphere:
        vi = 4.0 / 3.0 * core::kPi * std::pow(p.radius, 3);
        break;
      case core::ShapeKind::kCylinder:
        vi = core::kPi * p.radius * p.radius * p.length;
        break;
      case core::ShapeKind::kCompound:
        break;
    }
    v.push_back(vi);
    volume += vi;
  }
  Vector3d com = Vector3d::Zero();
  Eigen::Matrix3d I_O = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < object.parts.size(); ++i) {
    const core::ShapePart& p = object.parts[i];
    const double m = object.mass * v[i] / volume;
    Vector3d c_S = Vector3d::Zero();
    Vector3d diag;
    switch (p.kind) {
      case core::ShapeKind::kSphere:
        diag.setConstant(0.4 * m * p.radius * p.radius);
        break;
      case core::ShapeKind::kCylinder: {
        const double r2 = p.radius * p.radius, l2 = p.length * p.length;
        diag << m * (3 * r2 + l2) / 12, m * (3 * r2 + l2) / 12, 0.5 * m * r2;
        break;
      }
      case core::ShapeKind::kPrism:
        c_S.z() = -p.size.z() / 6;
        [[fallthrough]];
      default: {
        const Vector3d s2 = p.size.cwiseProduct(p.size);
        diag << m * (s2.y() + s2.z()) / 12, m * (s2.x() + s2.z()) / 12, m * (s2.x() + s2.y()) / 12;
      }
    }
    const Vector3d c_O = p.X_OS * c_S;
    const Eigen::Matrix3d R = p.X_OS.linear();
    I_O += R * diag.asDiagonal() * R.transpose() +
           m * (c_O.squaredNorm() * Eigen::Matrix3d::Identity() - c_O * c_O.transpose());
    com += m * c_O;
  }
  com /= object.mass;
  I_O = 0.5 * (I_O + I_O.transpose());
  SimTK::Mat33 I;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) I(i, j) = I_O(i, j);
  }
  return SimTK::MassProperties(object.mass, ToVec3(com), SimTK::Inertia(I));
}

// ---------------------------------------------------------------- controller set-points

struct ArmCommandState {
  core::ArmMode mode = core::ArmMode::kPosition;
  ArmVector q_start = ArmVector::Zero();   // position/velocity: set-point at t_start
  ArmVector q_target = ArmVector::Zero();  // position
  ArmVector v_cmd = ArmVector::Zero();     // velocity
  ArmVector tau_cmd = ArmVector::Zero();   // torque
  double t_start = 0;
  double duration = 0;  // position: time to reach the target at ≤ v_max
};

struct Inputs {
  core::BaseTwist base;      // twist set-point of B in B
  double base_expires = -1;  // [s] sim time after which the set-point is zero
  ArmCommandState arm;
};

/// Kind of a contact body.
enum class BodyKind { kGround, kRobot, kFree };

struct ContactBody {
  BodyKind kind = BodyKind::kGround;
  SimTK::MobilizedBodyIndex index;  // Ground for fixed objects
  int object = -1;                  // scene object index (kFree, fixed shapes on ground: -1)
  double mass = 0;                  // for the contact stiffness (kGround: infinite)
  double friction = 0.6;
  std::vector<ContactShape> shapes;
  bool is_link5 = false;  // carries the pads
};

/// Everything the Simbody force elements read. Owned by World, declared before the system.
struct Shared {
  SimConfig config;
  engine::ArmModel arm;
  std::array<internal::LinkInertia, 5> inertia;
  Inputs inputs;
  std::vector<ContactBody> bodies;
  std::array<ContactShape, 2> pads;  // in link-5 frame, updated with the opening
  ContactShape palm;
  std::vector<bool> locked;      // per scene object: mobiliser locked at rest
  int held = -1;                 // scene object both pads squeeze, or -1
  /// Where a pad's friction sticks to the held object (set and slid every control tick).
  struct PadStick {
    bool stuck = false;
    Vector3d p_L = Vector3d::Zero();  // the patch point in link 5's frame
    Vector3d p_O = Vector3d::Zero();  // the same point in the object's frame, when it stuck
    Eigen::Matrix3d R_LO = Eigen::Matrix3d::Identity();  // object in link 5, when it stuck
  };
  std::array<PadStick, 2> stick;
  std::vector<int> object_body;  // scene object → index in `bodies`, or -1 (fixed)
  mutable int last_contacts = 0;
  double robot_mass = 0;
  double robot_yaw_inertia = 1.2;
};

struct World;

/// The contact of one pad with the held object.
struct PadPatch {
  std::vector<ContactPoint> points;   // normals: the force on the pad
  Vector3d centre = Vector3d::Zero();  // mean of the points
  Vector3d n_W = Vector3d::UnitZ();    // mean normal (unit): away from the object
  double mean_depth = 0;               // [m] pressing force / kPadStiffness
  double radius = 0;                   // [m] RMS distance of the points from the centre, in-plane
};

PadPatch CalcPadPatch(const ContactShape& pad, const Isometry3d& X_WP, const ContactBody& object,
                      const Isometry3d& X_WO) {
  PadPatch out;
  for (const ContactShape& sb : object.shapes) {
    const Isometry3d X_WB = X_WO * sb.X_BS;
    const double r = pad.bound_radius + sb.bound_radius;
    if ((X_WP.translation() - X_WB.translation()).squaredNorm() > r * r) continue;
    internal::CalcContacts(pad, X_WP, sb, X_WB, &out.points);
  }
  if (out.points.empty()) return out;
  Vector3d n = Vector3d::Zero();
  for (const ContactPoint& c : out.points) {
    out.centre += c.p_W;
    out.mean_depth += c.depth;
    n += c.n_W;
  }
  const double npts = static_cast<double>(out.points.size());
  out.centre /= npts;
  out.mean_depth /= npts;
  if (n.norm() > 1e-9) out.n_W = n.normalized();
  double r2 = 0;
  for (const ContactPoint& c : out.points) {
    const Vector3d d = c.p_W - out.centre;
    r2 += (d - d.dot(out.n_W) * out.n_W).squaredNorm();
  }
  out.radius = std::sqrt(r2 / npts);
  return out;
}

/// The elastic state of a stuck pad: how far the object's anchored point has moved from the
/// pad's, along the pad's plane, and how far the object has turned about the pad's normal.
struct StickStrain {
  Vector3d P_W, Q_W;  // anchored points on the pad and on the object
  Vector3d delta_t;   // Q − P, in the pad's plane
  double theta = 0;   // [rad] turn about n since the stick, in link 5
  Vector3d n_L;       // the normal in link 5's frame
};

StickStrain CalcStickStrain(const Shared::PadStick& st, const Isometry3d& X_WL,
                            const Isometry3d& X_WO, const Vector3d& n_W) {
  StickStrain out;
  out.P_W = X_WL * st.p_L;
  out.Q_W = X_WO * st.p_O;
  const Vector3d delta = out.Q_W - out.P_W;
  out.delta_t = delta - delta.dot(n_W) * n_W;
  out.n_L = X_WL.linear().transpose() * n_W;
  const Eigen::Matrix3d R_LO = X_WL.linear().transpose() * X_WO.linear();
  const Eigen::AngleAxisd turn(Eigen::Matrix3d(R_LO * st.R_LO.transpose()));
  out.theta = turn.angle() * turn.axis().dot(out.n_L);
  return out;
}

/// Friction limit of a soft-finger contact: the factor (≥ 1) by which force and moment must
/// shrink to lie on the ellipse (|f| / μN)² + (|m| / (μN·e))² = 1, or 1 inside it.
double CalcSlipFactor(double f, double m, double mu_N, double e) {
  if (mu_N <= 0) return std::numeric_limits<double>::infinity();
  return std::max(1.0, std::hypot(f / mu_N, m / (mu_N * e)));
}

/// Arm set-point at time t: position q_sp and speed v_sp (position and velocity modes).
void CalcArmSetpoint(const Shared& shared, double t, ArmVector* q_sp, ArmVector* v_sp) {
  const ArmCommandState& c = shared.inputs.arm;
  const ArmVector lo = shared.arm.q_min.array() + kLimitMargin;
  const ArmVector hi = shared.arm.q_max.array() - kLimitMargin;
  const double dt = std::max(0.0, t - c.t_start);
  if (c.mode == core::ArmMode::kVelocity) {
    for (int i = 0; i < 5; ++i) {
      const double q = c.q_start[i] + c.v_cmd[i] * dt;
      (*q_sp)[i] = std::clamp(q, lo[i], hi[i]);
      (*v_sp)[i] = (q > lo[i] && q < hi[i]) ? c.v_cmd[i] : 0.0;
    }
    return;
  }
  if (c.duration <= 1e-9 || dt >= c.duration) {
    *q_sp = c.q_target;
    v_sp->setZero();
    return;
  }
  const double s = dt / c.duration;
  *q_sp = c.q_start + s * (c.q_target - c.q_start);
  *v_sp = (c.q_target - c.q_start) / c.duration;
}

// ---------------------------------------------------------------- the Simbody model

struct World {
  Shared shared;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  SimTK::MobilizedBody::Planar base;
  std::array<SimTK::MobilizedBody::Pin, 5> joints;
  std::vector<SimTK::MobilizedBody::Free> objects;  // per scene object (invalid handle: fixed)
  std::unique_ptr<SimTK::Integrator> integrator;
  SimTK::State initial_state;

  explicit World(const SimConfig& config, const core::Scene& scene);

  /// Hold torques of the arm at the state's q (gravity of links 1..5 only).
  ArmVector CalcGravityHoldTorques(const SimTK::State& state) const;
  /// Motor torques of the arm (clamped) at this state.
  ArmVector CalcArmMotorTorques(const SimTK::State& state) const;
};

class ControllerForce : public SimTK::Force::Custom::Implementation {
 public:
  explicit ControllerForce(const World* world) : world_(world) {}
  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>&,
                 SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector& mobility_forces) const override {
    const Shared& sh = world_->shared;
    const World& w = *world_;
    // Base: first-order velocity loop with force (acceleration) limits, in B.
    const double yaw = w.base.getOneQ(state, 0);
    const double c = std::cos(yaw), s = std::sin(yaw);
    const double wz = w.base.getOneU(state, 0);
    const double vx_G = w.base.getOneU(state, 1), vy_G = w.base.getOneU(state, 2);
    const double vx = c * vx_G + s * vy_G, vy = -s * vx_G + c * vy_G;
    core::BaseTwist target;
    if (state.getTime() <= sh.inputs.base_expires) target = sh.inputs.base;
    Eigen::Vector2d F_B =
        sh.robot_mass / kBaseVelocityTau * Eigen::Vector2d(target.vx - vx, target.vy - vy);
    const double F_max = sh.robot_mass * sh.config.base_max_acceleration;
    if (F_B.norm() > F_max) F_B *= F_max / F_B.norm();
    const double T_max = sh.robot_yaw_inertia * sh.config.base_max_yaw_acceleration;
    const double Tz =
        std::clamp(sh.robot_yaw_inertia / kBaseVelocityTau * (target.wz - wz), -T_max, T_max);
    w.base.applyOneMobilityForce(state, 0, Tz, mobility_forces);
    w.base.applyOneMobilityForce(state, 1, c * F_B.x() - s * F_B.y(), mobility_forces);
    w.base.applyOneMobilityForce(state, 2, s * F_B.x() + c * F_B.y(), mobility_forces);
    // Arm.
    const ArmVector tau = w.CalcArmMotorTorques(state);
    for (int i = 0; i < 5; ++i) {
      const double v = w.joints[i].getOneU(state, 0);
      w.joints[i].applyOneMobilityForce(state, 0, tau[i] - kJointDamping * v, mobility_forces);
    }
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  const World* world_;
};

class ContactForce : public SimTK::Force::Custom::Implementation {
 public:
  explicit ContactForce(const World* world) : world_(world) {}

  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                 SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector&) const override {
    const Shared& sh = world_->shared;
    const SimTK::SimbodyMatterSubsystem& matter = world_->matter;
    const std::size_t n = sh.bodies.size();
    poses_.resize(n);
    w_.resize(n);
    v_.resize(n);
    static_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const ContactBody& b = sh.bodies[i];
      const SimTK::MobilizedBody& mb = matter.getMobilizedBody(b.index);
      poses_[i] = ToIsometry(mb.getBodyTransform(state));
      const SimTK::SpatialVec& V = mb.getBodyVelocity(state);
      w_[i] = ToEigen(V[0]);
      v_[i] = ToEigen(V[1]);
      static_[i] =
          b.kind == BodyKind::kGround || (b.kind == BodyKind::kFree && sh.locked[b.object]);
    }
    int count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const ContactBody& a = sh.bodies[i];
      if (a.kind == BodyKind::kGround) continue;
      // Floor: free bodies and the arm (the chassis rides on its wheels).
      const bool a_chassis =
          a.kind == BodyKind::kRobot && a.index == world_->base.getMobilizedBodyIndex();
      if (!static_[i] && !a_chassis) {
        contacts_.clear();
        for (const ContactShape& s : a.shapes) {
          internal::CalcFloorContacts(s, poses_[i] * s.X_BS, &contacts_);
        }
        if (a.is_link5) AddPads(i, &contacts_, nullptr, -1);
        count += Apply(i, -1, std::min(a.friction, kFloorFriction), a.mass, body_forces);
      }
      for (std::size_t k = 0; k < n; ++k) {
        if (k == i) continue;
        const ContactBody& b = sh.bodies[k];
        if (static_[i] && static_[k]) continue;
        if (a.kind == BodyKind::kRobot && b.kind == BodyKind::kRobot) continue;
        // Each unordered pair once: ground bodies only as B; otherwise i < k.
        if (b.kind != BodyKind::kGround && k < i) continue;
        contacts_.clear();
        for (const ContactShape& sa : a.shapes) {
          const Isometry3d X_WA = poses_[i] * sa.X_BS;
          for (const ContactShape& sb : b.shapes) {
            const Isometry3d X_WB = poses_[k] * sb.X_BS;
            const double r = sa.bound_radius + sb.bound_radius;
            if ((X_WA.translation() - X_WB.translation()).squaredNorm() > r * r) continue;
            internal::CalcContacts(sa, X_WA, sb, X_WB, &contacts_);
          }
        }
        if (a.is_link5) AddPads(i, &contacts_, &b, static_cast<int>(k));
        if (b.is_link5) {
          std::vector<ContactPoint> flipped;
          AddPads(k, &flipped, &a, static_cast<int>(i));
          for (ContactPoint& c : flipped) contacts_.push_back({c.p_W, -c.n_W, c.depth});
        }
        const double m_eff = b.kind == BodyKind::kGround ? a.mass : std::min(a.mass, b.mass);
        count +=
            Apply(i, static_cast<int>(k), std::min(a.friction, b.friction), m_eff, body_forces);
        if (sh.held >= 0) {
          if (a.is_link5 && b.kind == BodyKind::kFree && b.object == sh.held) {
            count += ApplyGrip(i, k, body_forces);
          } else if (b.is_link5 && a.kind == BodyKind::kFree && a.object == sh.held) {
            count += ApplyGrip(k, i, body_forces);
          }
        }
      }
    }
    sh.last_contacts = count;
  }

  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  /// Contacts of the pads and palm of body i (link 5) against body `other` (nullptr = floor).
  /// The pads' contact with the held object is the grip's (ApplyGrip), not these.
  void AddPads(std::size_t i, std::vector<ContactPoint>* out, const ContactBody* other,
               int k) const {
    const Shared& sh = world_->shared;
    const bool gripped =
        other != nullptr && other->kind == BodyKind::kFree && other->object == sh.held;
    const auto one = [&](const ContactShape& pad) {
      const Isometry3d X_WP = poses_[i] * pad.X_BS;
      if (other == nullptr) {
        internal::CalcFloorContacts(pad, X_WP, out);
        return;
      }
      for (const ContactShape& sb : other->shapes) {
        const Isometry3d X_WB = poses_[k] * sb.X_BS;
        const double r = pad.bound_radius + sb.bound_radius;
        if ((X_WP.translation() - X_WB.translation()).squaredNorm() > r * r) continue;
        internal::CalcContacts(pad, X_WP, sb, X_WB, out);
      }
    };
    if (!gripped) {
      one(sh.pads[0]);
      one(sh.pads[1]);
    }
    one(sh.palm);
  }

  /// The grip of link 5 (body l) on the held object (body o): each pad's spring-damper normal
  /// force at its contact points, and its stuck soft-finger friction (see kPadStiffness).
  int ApplyGrip(std::size_t l, std::size_t o, SimTK::Vector_<SimTK::SpatialVec>& body_forces) const {
    const Shared& sh = world_->shared;
    const ContactBody& object = sh.bodies[o];
    const double mu = std::min(kRobotFriction, object.friction);
    const double damping = 2 * kPadZeta * std::sqrt(kPadStiffness * object.mass);
    const SimTK::MobilizedBodyIndex il = sh.bodies[l].index, io = object.index;
    const Vector3d& o_L = poses_[l].translation();
    const Vector3d& o_O = poses_[o].translation();
    const auto velocity = [&](std::size_t b, const Vector3d& p) {
      return Vector3d(v_[b] + w_[b].cross(p - poses_[b].translation()));
    };
    int count = 0;
    for (int side = 0; side < 2; ++side) {
      const PadPatch patch =
          CalcPadPatch(sh.pads[side], poses_[l] * sh.pads[side].X_BS, object, poses_[o]);
      if (patch.points.empty()) continue;
      const double npts = static_cast<double>(patch.points.size());
      double N = 0;
      for (const ContactPoint& c : patch.points) {
        const double vn = (velocity(l, c.p_W) - velocity(o, c.p_W)).dot(c.n_W);
        const double fn = std::max(0.0, (kPadStiffness * c.depth - damping * vn) / npts);
        const Vector3d f = fn * c.n_W;  // on the pad
        body_forces[il] += SimTK::SpatialVec(ToVec3((c.p_W - o_L).cross(f)), ToVec3(f));
        body_forces[io] -= SimTK::SpatialVec(ToVec3((c.p_W - o_O).cross(f)), ToVec3(f));
        N += fn;
      }
      count += static_cast<int>(patch.points.size());
      const Shared::PadStick& st = sh.stick[side];
      if (!st.stuck || N <= 0) continue;
      const Vector3d& n = patch.n_W;
      const StickStrain strain = CalcStickStrain(st, poses_[l], poses_[o], n);
      Vector3d v_t = velocity(o, strain.Q_W) - velocity(l, strain.Q_W);
      v_t -= v_t.dot(n) * n;
      const double w_n = (w_[o] - w_[l]).dot(n);
      const double e = std::max(patch.radius, kMinPatchRadius);
      Vector3d F = -kPadStiffness * strain.delta_t - damping * v_t;        // on the object
      double M = -(kPadStiffness * strain.theta + damping * w_n) * e * e;  // about n
      const double shrink = CalcSlipFactor(F.norm(), std::abs(M), mu * N, e);
      F /= shrink;
      M /= shrink;
      const Vector3d& Q = strain.Q_W;
      body_forces[io] += SimTK::SpatialVec(ToVec3((Q - o_O).cross(F) + M * n), ToVec3(F));
      body_forces[il] -= SimTK::SpatialVec(ToVec3((Q - o_L).cross(F) + M * n), ToVec3(F));
    }
    return count;
  }

  /// Spring-damper normal force and regularised Coulomb friction at every point of contacts_
  /// between body i (A) and body k (B, -1 = floor). The pair's stiffness m ω² is shared by
  /// its points, so the pair behaves alike whatever the number of samples.
  int Apply(std::size_t i, int k, double mu, double m_eff,
            SimTK::Vector_<SimTK::SpatialVec>& body_forces) const {
    if (contacts_.empty()) return 0;
    const Shared& sh = world_->shared;
    const double npts = static_cast<double>(contacts_.size());
    const double stiffness = m_eff * kContactOmega * kContactOmega / npts;
    const double damping = 2 * kContactZeta * m_eff * kContactOmega / npts;
    const SimTK::MobilizedBodyIndex ia = sh.bodies[i].index;
    for (const ContactPoint& c : contacts_) {
      Vector3d v_rel = v_[i] + w_[i].cross(c.p_W - poses_[i].translation());
      if (k >= 0) v_rel -= v_[k] + w_[k].cross(c.p_W - poses_[k].translation());
      const double vn = v_rel.dot(c.n_W);
      const double fn = std::max(0.0, stiffness * c.depth - damping * vn);
      const Vector3d v_t = v_rel - vn * c.n_W;
      const double slip = std::max(v_t.norm(), kFrictionSlip);
      const Vector3d f = fn * c.n_W - (mu * fn / slip) * v_t;
      // Rolling and spinning resistance: a pure moment against the pair's relative turning.
      Vector3d w_rel = w_[i];
      if (k >= 0) w_rel -= w_[k];
      const Vector3d m_roll =
          -(kRollingLever * fn / std::max(w_rel.norm(), kRollingSlip)) * w_rel;
      body_forces[ia] += SimTK::SpatialVec(
          ToVec3((c.p_W - poses_[i].translation()).cross(f) + m_roll), ToVec3(f));
      if (k >= 0) {
        const SimTK::MobilizedBodyIndex ib = sh.bodies[k].index;
        body_forces[ib] -= SimTK::SpatialVec(
            ToVec3((c.p_W - poses_[k].translation()).cross(f) + m_roll), ToVec3(f));
      }
    }
    return static_cast<int>(contacts_.size());
  }

  const World* world_;
  mutable std::vector<Isometry3d> poses_;
  mutable std::vector<Vector3d> w_, v_;
  mutable std::vector<bool> static_;
  mutable std::vector<ContactPoint> contacts_;
};

World::World(const SimConfig& config, const core::Scene& scene) {
  shared.config = config;
  shared.arm = engine::MakeYoubotArmModel();
  shared.inertia = internal::MakeArmLinkInertias(shared.arm);
  const SimTK::Vec3 g(0, 0, -kGravity);  // W is z-up: the only line that knows gravity
  SimTK::Force::UniformGravity gravity(forces, matter, g);

  // Base on a planar mobiliser (yaw, x, y) over the floor; origin = base_footprint.
  const std::vector<internal::RobotBox> boxes = internal::MakeRobotBoxes(shared.arm);
  const Vector3d chassis = boxes[0].size;
  const double m_base = internal::kBaseMass;
  const SimTK::Vec3 com_base(0, 0, 0.076);
  const Vector3d c2 = chassis.cwiseProduct(chassis);
  const SimTK::Inertia I_base(SimTK::Vec3(m_base * (c2.y() + c2.z()) / 12,
                                          m_base * (c2.x() + c2.z()) / 12,
                                          m_base * (c2.x() + c2.y()) / 12));
  SimTK::Body::Rigid base_body(
      SimTK::MassProperties(m_base, com_base, I_base.shiftFromMassCenter(com_base, m_base)));
  base = SimTK::MobilizedBody::Planar(matter.Ground(), SimTK::Transform(), base_body,
                                      SimTK::Transform());
  shared.robot_mass = m_base;

  // Arm: Pin about z of frames turned onto the URDF axes, so that Simbody's q is q_u.
  SimTK::MobilizedBody parent = base;
  Isometry3d X_PF = shared.arm.X_BA * shared.arm.X_PJ[0];
  for (int i = 0; i < 5; ++i) {
    if (i > 0) X_PF = shared.arm.X_PJ[i];
    const Isometry3d R_a = AxisFrame(shared.arm.axis[i]);
    const internal::LinkInertia& li = shared.inertia[i];
    double m = li.mass;
    SimTK::Mat33 I;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) I(r, c) = li.I_Cm_L(r, c);
    }
    SimTK::Inertia I_cm(I);
    SimTK::Body::Rigid link(
        SimTK::MassProperties(m, ToVec3(li.p_LCm), I_cm.shiftFromMassCenter(ToVec3(li.p_LCm), m)));
    joints[i] = SimTK::MobilizedBody::Pin(parent, ToTransform(X_PF * R_a), link, ToTransform(R_a));
    SimTK::Force::MobilityLinearStop(forces, joints[i], SimTK::MobilizerQIndex(0), 200.0, 1.0,
                                     shared.arm.q_min[i], shared.arm.q_max[i]);
    parent = joints[i];
    shared.robot_mass += m;
  }
  // Contact bodies of the robot.
  ContactBody base_cb;
  base_cb.kind = BodyKind::kRobot;
  base_cb.index = base.getMobilizedBodyIndex();
  base_cb.mass = shared.robot_mass;
  base_cb.friction = kRobotFriction;
  std::array<ContactBody, 5> link_cb;
  for (int i = 0; i < 5; ++i) {
    link_cb[i].kind = BodyKind::kRobot;
    link_cb[i].index = joints[i].getMobilizedBodyIndex();
    link_cb[i].mass = shared.inertia[i].mass;
    link_cb[i].friction = kRobotFriction;
  }
  link_cb[4].is_link5 = true;
  for (const internal::RobotBox& b : boxes) {
    ContactShape s = internal::MakeBoxShape(b.size, b.X_BS, b.body < 0 ? 0.1 : 0.02);
    if (b.body < 0) {
      base_cb.shapes.push_back(s);
    } else {
      link_cb[b.body].shapes.push_back(s);
    }
  }
  shared.bodies.push_back(base_cb);
  for (int i = 1; i < 5; ++i) shared.bodies.push_back(link_cb[i]);  // the turret stays inboard
  shared.palm = internal::MakeBoxShape(
      internal::kPalmSize,
      shared.arm.X_LE * Isometry3d(Eigen::Translation3d(0, 0, internal::kPalmCentreZ)), 0.015);

  // Scene: fixed objects as shapes on Ground, free objects on Free mobilisers.
  ContactBody ground;
  ground.kind = BodyKind::kGround;
  ground.index = SimTK::GroundIndex;
  shared.object_body.assign(scene.objects.size(), -1);
  objects.resize(scene.objects.size());
  shared.locked.assign(scene.objects.size(), false);
  std::vector<ContactBody> fixed_bodies;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const core::SceneObject& o = scene.objects[i];
    ContactBody cb;
    cb.friction = o.friction;
    for (const core::ShapePart& p : o.parts) {
      cb.shapes.push_back(internal::MakeContactShape(p, o.fixed ? 0.05 : 0.015));
    }
    if (o.fixed) {
      cb.kind = BodyKind::kGround;
      cb.index = SimTK::GroundIndex;
      for (ContactShape& s : cb.shapes) s.X_BS = o.X_WO * s.X_BS;
      fixed_bodies.push_back(cb);
      continue;
    }
    SimTK::Body::Rigid body(CalcObjectMassProperties(o));
    objects[i] =
        SimTK::MobilizedBody::Free(matter.Ground(), SimTK::Transform(), body, SimTK::Transform());
    cb.kind = BodyKind::kFree;
    cb.index = objects[i].getMobilizedBodyIndex();
    cb.object = static_cast<int>(i);
    cb.mass = o.mass;
    shared.object_body[i] = static_cast<int>(shared.bodies.size());
    shared.bodies.push_back(cb);
  }
  for (ContactBody& f : fixed_bodies) shared.bodies.push_back(std::move(f));

  SimTK::Force::Custom(forces, new ControllerForce(this));
  SimTK::Force::Custom(forces, new ContactForce(this));

  system.realizeTopology();
  SimTK::State state = system.getDefaultState();
  system.realizeModel(state);
  base.setOneQ(state, 0, scene.robot.yaw);
  base.setOneQ(state, 1, scene.robot.x);
  base.setOneQ(state, 2, scene.robot.y);
  for (int i = 0; i < 5; ++i) joints[i].setOneQ(state, 0, config.initial_arm_q[i]);
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    if (!scene.objects[i].fixed)
      objects[i].setQToFitTransform(state, ToTransform(scene.objects[i].X_WO));
  }
  system.realize(state, SimTK::Stage::Position);
  initial_state = state;

  // Robot yaw inertia about the base centre (for the base drive limits).
  system.realize(state, SimTK::Stage::Position);
  shared.robot_yaw_inertia = 0;
  for (SimTK::MobilizedBodyIndex b(1); b < matter.getNumBodies(); ++b) {
    const SimTK::MobilizedBody& mb = matter.getMobilizedBody(b);
    bool robot = b == base.getMobilizedBodyIndex();
    for (const SimTK::MobilizedBody::Pin& j : joints) robot |= j.getMobilizedBodyIndex() == b;
    if (!robot) continue;
    const SimTK::MassProperties& mp = mb.getBodyMassProperties(state);
    const SimTK::Vec3 c = mb.findStationLocationInGround(state, mp.getMassCenter());
    const SimTK::Vec3 r = c - base.getBodyOriginLocation(state);
    const SimTK::Mat33 R = mb.getBodyRotation(state).asMat33();
    const SimTK::Mat33 I_G = R * mp.calcCentralInertia().toMat33() * ~R;
    shared.robot_yaw_inertia += mp.getMass() * (r[0] * r[0] + r[1] * r[1]) + I_G(2, 2);
  }

  integrator = std::make_unique<SimTK::SemiExplicitEuler2Integrator>(system);
  integrator->setAccuracy(config.accuracy);
  integrator->setMaximumStepSize(config.max_step);
  integrator->setAllowInterpolation(false);
  integrator->setProjectEveryStep(false);
}

ArmVector World::CalcGravityHoldTorques(const SimTK::State& state) const {
  SimTK::Vector_<SimTK::SpatialVec> F_G(matter.getNumBodies(),
                                        SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  for (int i = 0; i < 5; ++i) {
    const SimTK::Vec3 f(0, 0, -kGravity * shared.inertia[i].mass);
    const SimTK::Vec3 r = joints[i].getBodyRotation(state) * ToVec3(shared.inertia[i].p_LCm);
    F_G[joints[i].getMobilizedBodyIndex()] = SimTK::SpatialVec(r % f, f);
  }
  SimTK::Vector f;
  matter.multiplyBySystemJacobianTranspose(state, F_G, f);
  ArmVector tau;
  for (int i = 0; i < 5; ++i) tau[i] = -f[joints[i].getFirstUIndex(state)];
  return tau;
}

ArmVector World::CalcArmMotorTorques(const SimTK::State& state) const {
  const ArmCommandState& c = shared.inputs.arm;
  ArmVector tau;
  if (c.mode == core::ArmMode::kTorque) {
    tau = c.tau_cmd;
  } else {
    ArmVector q_sp, v_sp, q, v;
    CalcArmSetpoint(shared, state.getTime(), &q_sp, &v_sp);
    for (int i = 0; i < 5; ++i) {
      q[i] = joints[i].getOneQ(state, 0);
      v[i] = joints[i].getOneU(state, 0);
    }
    tau = CalcGravityHoldTorques(state) + kKp.cwiseProduct(q_sp - q) + kKd.cwiseProduct(v_sp - v);
  }
  return tau.cwiseMax(-shared.arm.tau_max).cwiseMin(shared.arm.tau_max);
}

bool AllFinite(const ArmVector& v) { return v.allFinite(); }

}  // namespace

// ---------------------------------------------------------------- SimBackend::Impl

struct SimBackend::Impl {
  SimConfig config;
  core::Scene scene;  // as loaded (start poses)
  std::unique_ptr<World> world;
  std::unique_ptr<RaycastCamera> camera;  // proximity rays (under `mutex`)
  mutable std::mutex mutex;
  // The camera's frames are rendered by a copy of it outside `mutex` (a frame takes
  // milliseconds, and the control loop's physics step takes `mutex` every cycle). Lock order:
  // render_mutex, then mutex.
  std::mutex render_mutex;
  std::unique_ptr<RaycastCamera> render_camera;  // under render_mutex
  std::uint64_t generation = 0;  // +1 when a frame being rendered goes stale: a new world, an
                                 // object moved by hand (under mutex)

  // Gripper (kinematic fingers, coupled).
  double opening = 0;         // pad-to-pad [m]
  double opening_target = 0;  // [m]
  bool open_commanded = false;  // the last gripper command was "fully open"
  // Rest detection.
  std::vector<double> rest_time;
  // Odometry.
  std::mt19937_64 rng;
  Eigen::Vector3d odo_scale = Eigen::Vector3d::Ones();
  core::Pose2d odometry;
  // Camera cache.
  bool have_frame = false;
  core::RgbdFrame frame;
  // Pacing.
  bool paced = false;
  std::chrono::steady_clock::time_point wall_ref;
  double sim_ref = 0;
  double next_control = 0;
  int control_ticks = 0;
  bool estop = false;
  double last_position_command = -1;  // [s] sim time of the last arm position set-point
  bool faulted = false;
  std::string fault_message;
  std::uint64_t camera_frames = 0;

  explicit Impl(const SimConfig& c) : config(c) {}

  double gripper_min() const { return scene.gripper_offset; }
  double gripper_max() const { return scene.gripper_offset + kGripperStroke; }

  SimTK::Integrator& integ() { return *world->integrator; }
  const SimTK::State& state() const { return world->integrator->getState(); }

  /// The world and the camera of `scene`, built from scratch: touches nothing of a running
  /// simulation, so it can run on any thread while the old world goes on.
  static std::pair<std::unique_ptr<World>, std::unique_ptr<RaycastCamera>> Construct(const SimConfig& config,
                                                                                     const core::Scene& scene) {
    auto world = std::make_unique<World>(config, scene);
    RaycastCameraConfig cc;
    cc.intrinsics = MakeCameraIntrinsics(config.camera_width, config.camera_height,
                                         58.0 * core::kPi / 180, 45.0 * core::kPi / 180);
    cc.noise = config.camera_noise;
    cc.seed = config.seed;
    auto camera = std::make_unique<RaycastCamera>(scene, cc);
    return {std::move(world), std::move(camera)};
  }

  void Build() {
    auto built = Construct(config, scene);
    Install(std::move(built.first), std::move(built.second));
  }

  /// Makes a constructed world the simulation's, at its start (mutex held).
  void Install(std::unique_ptr<World> w, std::unique_ptr<RaycastCamera> c) {
    world = std::move(w);
    camera = std::move(c);
    render_camera = std::make_unique<RaycastCamera>(*camera);
    ++generation;
    opening = gripper_max();
    opening_target = opening;
    open_commanded = false;
    UpdatePads();
    rest_time.assign(scene.objects.size(), 0.0);
    rng.seed(config.seed);
    std::normal_distribution<double> n(0.0, config.odometry.scale_sigma);
    odo_scale = Eigen::Vector3d(1 + n(rng), 1 + n(rng), 1 + n(rng));
    odometry = scene.robot;
    have_frame = false;
    paced = false;
    faulted = false;
    fault_message.clear();
    estop = false;
    last_position_command = -1;
    next_control = config.control_period;
    control_ticks = 0;
    camera_frames = 0;
    // Initial set-points: hold the start pose.
    ArmCommandState& arm = world->shared.inputs.arm;
    arm.mode = core::ArmMode::kPosition;
    arm.q_start = config.initial_arm_q;
    arm.q_target = config.initial_arm_q;
    arm.duration = 0;
    arm.t_start = 0;
    world->integrator->initialize(world->initial_state);
  }

  void UpdatePads() {
    Shared& sh = world->shared;
    for (int side = 0; side < 2; ++side) {
      sh.pads[side] = internal::MakeBoxShape(
          internal::kPadSize, sh.arm.X_LE * internal::CalcPadPose(side == 0 ? 1 : -1, opening),
          0.006);
    }
  }

  /// After changing anything the forces read or the state's instance: restart the integrator.
  void Reinitialize(SimTK::Stage stage) {
    integ().updAdvancedState().invalidateAllCacheAtOrAbove(stage);
    // Set-points and pad geometry only change forces: invalidating the cache is enough, and
    // keeps the integrator's step size (a reinitialisation restarts it small).
    if (stage < SimTK::Stage::Dynamics) integ().reinitialize(stage, false);
    world->system.realize(integ().getState(), SimTK::Stage::Velocity);
  }

  ArmVector ReadQ(const SimTK::State& s) const {
    ArmVector q;
    for (int i = 0; i < 5; ++i) q[i] = world->joints[i].getOneQ(s, 0);
    return q;
  }
  ArmVector ReadV(const SimTK::State& s) const {
    ArmVector v;
    for (int i = 0; i < 5; ++i) v[i] = world->joints[i].getOneU(s, 0);
    return v;
  }

  core::Pose2d BasePose(const SimTK::State& s) const {
    return core::Pose2d{world->base.getOneQ(s, 1), world->base.getOneQ(s, 2),
                        core::WrapAngle(world->base.getOneQ(s, 0))};
  }
  core::BaseTwist BaseTwist(const SimTK::State& s) const {
    const double yaw = world->base.getOneQ(s, 0);
    const double c = std::cos(yaw), sn = std::sin(yaw);
    const double vx = world->base.getOneU(s, 1), vy = world->base.getOneU(s, 2);
    return core::BaseTwist{c * vx + sn * vy, -sn * vx + c * vy, world->base.getOneU(s, 0)};
  }

  Isometry3d ObjectPose(std::size_t i) const {
    if (scene.objects[i].fixed) return scene.objects[i].X_WO;
    return ToIsometry(world->objects[i].getBodyTransform(state()));
  }

  Isometry3d Link5Pose() const { return ToIsometry(world->joints[4].getBodyTransform(state())); }

  /// Depth [m] by which pad `side` (0: +y, 1: −y) at `open` penetrates scene object i (0: none).
  double PadDepth(int side, double open, std::size_t i) const {
    const Shared& sh = world->shared;
    const ContactShape pad = internal::MakeBoxShape(
        internal::kPadSize, sh.arm.X_LE * internal::CalcPadPose(side == 0 ? 1 : -1, open), 0.006);
    const Isometry3d X_WP = Link5Pose() * pad.X_BS;
    const Isometry3d X_WO = ObjectPose(i);
    std::vector<ContactPoint> contacts;
    for (const core::ShapePart& p : scene.objects[i].parts) {
      const ContactShape s = internal::MakeContactShape(p, 0.01);
      const Isometry3d X_WS = X_WO * s.X_BS;
      const double r = pad.bound_radius + s.bound_radius;
      if ((X_WP.translation() - X_WS.translation()).squaredNorm() > r * r) continue;
      internal::CalcContacts(pad, X_WP, s, X_WS, &contacts);
    }
    double depth = 0;
    for (const ContactPoint& c : contacts) depth = std::max(depth, c.depth);
    return depth;
  }

  void Unlock(std::size_t i) {
    Shared& sh = world->shared;
    if (!sh.locked[i]) return;
    world->objects[i].unlock(integ().updAdvancedState());
    sh.locked[i] = false;
    rest_time[i] = 0;
  }

  /// The fingers no longer squeeze the held object (opened, or it left them).
  void Release() {
    Shared& sh = world->shared;
    if (sh.held < 0) return;
    rest_time[sh.held] = 0;
    sh.held = -1;
    sh.stick = {};
  }

  /// Both pads touch object i: from now on the fingers squeeze it (the grip, kGripForce).
  void Grasp(std::size_t i) {
    Shared& sh = world->shared;
    Unlock(i);
    sh.held = static_cast<int>(i);
    sh.stick = {};
  }

  PadPatch HeldPadPatch(int side) const {
    const Shared& sh = world->shared;
    return CalcPadPatch(sh.pads[side], Link5Pose() * sh.pads[side].X_BS,
                        sh.bodies[sh.object_body[sh.held]], ObjectPose(sh.held));
  }

  /// Sticks each pad's friction where it first touches the held object, and slides the anchor
  /// with the object where the elastic force leaves the friction ellipse (slip). Returns the
  /// pads' patches.
  std::array<PadPatch, 2> UpdateSticks() {
    Shared& sh = world->shared;
    std::array<PadPatch, 2> patches;
    if (sh.held < 0) return patches;
    const Isometry3d X_WL = Link5Pose();
    const Isometry3d X_WO = ObjectPose(sh.held);
    const double mu = std::min(kRobotFriction, scene.objects[sh.held].friction);
    for (int side = 0; side < 2; ++side) {
      patches[side] = HeldPadPatch(side);
      const PadPatch& patch = patches[side];
      Shared::PadStick& st = sh.stick[side];
      const double N = kPadStiffness * patch.mean_depth;
      if (patch.points.empty() || N <= 0) {
        st.stuck = false;
        continue;
      }
      if (!st.stuck) {
        st.stuck = true;
        st.p_L = X_WL.inverse() * patch.centre;
        st.p_O = X_WO.inverse() * patch.centre;
        st.R_LO = X_WL.linear().transpose() * X_WO.linear();
        continue;
      }
      const StickStrain strain = CalcStickStrain(st, X_WL, X_WO, patch.n_W);
      const double e = std::max(patch.radius, kMinPatchRadius);
      const double shrink =
          CalcSlipFactor(kPadStiffness * strain.delta_t.norm(),
                         kPadStiffness * e * e * std::abs(strain.theta), mu * N, e);
      if (shrink <= 1) continue;
      // Slip: the anchors follow the object until the spring is back on the ellipse.
      const Vector3d P_W = strain.Q_W - strain.delta_t / shrink;
      st.p_L = X_WL.inverse() * P_W;
      const double slid = strain.theta - strain.theta / shrink;
      st.R_LO = Eigen::AngleAxisd(slid, strain.n_L.normalized()).toRotationMatrix() * st.R_LO;
    }
    return patches;
  }

  /// Fingers and grip, rest locks and odometry, every control_period of sim time.
  void ControlTick() {
    Shared& sh = world->shared;
    const double dt = config.control_period;
    bool instance_changed = false;
    bool geometry_changed = false;
    ++control_ticks;

    // Gripper: coupled fingers move at gripper_speed. Closing, they stop when both pads touch an
    // object and from then on squeeze it with kGripForce per pad (a force servo on the pads'
    // depth) until told to open; an object that leaves the fingers is no longer held. Told to
    // open fully, the servo stops squeezing even when the fingers are already at their stroke's
    // end (an object held at the full opening is let go, not carried on).
    if (sh.held >= 0 && (opening_target > opening + 5e-4 || open_commanded)) {
      Release();
      geometry_changed = true;
    }
    if (sh.held >= 0) {
      const std::array<PadPatch, 2> patches = UpdateSticks();
      geometry_changed = true;  // the sticks are inputs of the forces
      if (patches[0].points.empty() && patches[1].points.empty()) {
        Release();
      } else if (opening_target < opening - 1e-9) {
        // Closing by Δ deepens each pad by Δ/2 on a centred object: half that step per tick.
        const double short_by =
            kGripForce / kPadStiffness - 0.5 * (patches[0].mean_depth + patches[1].mean_depth);
        const double step =
            std::clamp(short_by, -config.gripper_speed * dt, config.gripper_speed * dt);
        opening = std::clamp(opening - step, opening_target, gripper_max());
      }
    }
    if (std::abs(opening_target - opening) > 1e-9 && sh.held < 0) {
      const double step = std::clamp(opening_target - opening, -config.gripper_speed * dt,
                                     config.gripper_speed * dt);
      const double next = opening + step;
      if (step > 0) {
        opening = next;
        geometry_changed = true;
      } else {
        int both = -1;
        for (std::size_t i = 0; i < scene.objects.size() && both < 0; ++i) {
          if (scene.objects[i].fixed) continue;
          if (PadDepth(0, next, i) > kPadContactDepth && PadDepth(1, next, i) > kPadContactDepth) {
            both = static_cast<int>(i);
          }
        }
        if (both >= 0) {
          Grasp(static_cast<std::size_t>(both));
          instance_changed = true;  // unlocked
        } else {
          opening = next;
          geometry_changed = true;
        }
      }
    }
    if (geometry_changed) UpdatePads();
    if (instance_changed) {  // before anything below reads the state
      Reinitialize(SimTK::Stage::Instance);
      instance_changed = false;
      geometry_changed = false;
    }

    // Rest locks, every 10 ticks.
    std::vector<std::size_t> to_lock, to_unlock;
    if (control_ticks % 10 == 0) {
      const SimTK::State& s = state();
      // Bounding spheres of the robot's moving parts and of moving free bodies.
      std::vector<std::pair<Vector3d, double>> movers;
      for (const ContactBody& b : sh.bodies) {
        if (b.kind != BodyKind::kRobot) continue;
        const Isometry3d X =
            ToIsometry(world->matter.getMobilizedBody(b.index).getBodyTransform(s));
        for (const ContactShape& sh_ : b.shapes) {
          movers.emplace_back((X * sh_.X_BS).translation(), sh_.bound_radius);
        }
        if (b.is_link5) {
          for (const ContactShape* p : {&sh.pads[0], &sh.pads[1], &sh.palm}) {
            movers.emplace_back((X * p->X_BS).translation(), p->bound_radius);
          }
        }
      }
      for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        if (scene.objects[i].fixed || sh.locked[i]) continue;
        const ContactBody& b = sh.bodies[sh.object_body[i]];
        const Isometry3d X = ObjectPose(i);
        for (const ContactShape& sh_ : b.shapes) {
          movers.emplace_back((X * sh_.X_BS).translation(), sh_.bound_radius);
        }
      }
      for (std::size_t i = 0; i < scene.objects.size(); ++i) {
        if (scene.objects[i].fixed || static_cast<int>(i) == sh.held) continue;
        const ContactBody& b = sh.bodies[sh.object_body[i]];
        const Isometry3d X = ObjectPose(i);
        bool near = false;
        for (const ContactShape& sh_ : b.shapes) {
          const Vector3d c = (X * sh_.X_BS).translation();
          for (std::size_t m = 0; m < movers.size() && !near; ++m) {
            const double r = sh_.bound_radius + movers[m].second + kWakeMargin;
            // A body does not wake itself.
            if ((movers[m].first - c).norm() < 1e-12) continue;
            near = (movers[m].first - c).squaredNorm() < r * r;
          }
        }
        if (sh.locked[i]) {
          if (near) to_unlock.push_back(i);
          continue;
        }
        const SimTK::SpatialVec& V = world->objects[i].getBodyVelocity(s);
        const bool slow = V[1].norm() < kRestSpeed && V[0].norm() < kRestAngularSpeed;
        rest_time[i] = slow && !near ? rest_time[i] + 10 * dt : 0.0;
        if (rest_time[i] >= kRestTime) to_lock.push_back(i);
      }
    }

    // Odometry: integrate the wheel-measured twist (scale error + white noise).
    const core::BaseTwist v = BaseTwist(state());
    std::normal_distribution<double> noise(0.0, config.odometry.velocity_sigma);
    const bool moving = std::abs(v.vx) + std::abs(v.vy) + std::abs(v.wz) > 1e-4;
    const double vx = v.vx * odo_scale.x() + (moving ? noise(rng) : 0.0);
    const double vy = v.vy * odo_scale.y() + (moving ? noise(rng) : 0.0);
    const double wz = v.wz * odo_scale.z() + (moving ? noise(rng) : 0.0);
    const double c = std::cos(odometry.yaw), s = std::sin(odometry.yaw);
    odometry.x += (c * vx - s * vy) * dt;
    odometry.y += (s * vx + c * vy) * dt;
    odometry.yaw = core::WrapAngle(odometry.yaw + wz * dt);

    // Locks change the state's instance: apply them after every read of the state above.
    for (std::size_t i : to_unlock) Unlock(i);
    for (std::size_t i : to_lock) {
      world->objects[i].lock(integ().updAdvancedState(), SimTK::Motion::Position);
      sh.locked[i] = true;
    }
    instance_changed |= !to_lock.empty() || !to_unlock.empty();
    if (instance_changed) {
      Reinitialize(SimTK::Stage::Instance);
    } else if (geometry_changed) {
      Reinitialize(SimTK::Stage::Dynamics);
    }
  }

  core::Expected<void> Step(double dt) {
    if (faulted) return core::MakeError(core::ErrorCode::kHardwareFault, fault_message);
    const double t_end = integ().getTime() + dt;
    try {
      while (integ().getTime() < t_end - 1e-12) {
        const double t_next = std::min(t_end, next_control);
        while (integ().getTime() < t_next - 1e-12) {
          integ().stepTo(t_next);
          if (integ().isSimulationOver()) {
            faulted = true;
            fault_message =
                "simulation: integrator stopped at t = " + std::to_string(integ().getTime()) + " s";
            return core::MakeError(core::ErrorCode::kHardwareFault, fault_message);
          }
        }
        if (t_next >= next_control - 1e-12) {
          ControlTick();
          next_control += config.control_period;
        }
      }
    } catch (const std::exception& e) {
      faulted = true;
      fault_message = std::string("simulation: ") + e.what();
      return core::MakeError(core::ErrorCode::kHardwareFault, fault_message);
    }
    return {};
  }

  /// Wall-clock time until which Spin() should sleep to keep the speed factor (now if none).
  std::chrono::steady_clock::time_point PaceTarget() {
    const auto now = std::chrono::steady_clock::now();
    if (config.speed <= 0) return now;
    const double t = integ().getTime();
    if (!paced) {
      paced = true;
      wall_ref = now;
      sim_ref = t;
      return now;
    }
    const auto target = wall_ref + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>((t - sim_ref) / config.speed));
    if (now - target > std::chrono::milliseconds(200)) {
      wall_ref = now;  // fell behind: do not try to catch up
      sim_ref = t;
      return now;
    }
    return target;
  }

  void SetCurrentArmSetpointAsStart(double t) {
    ArmCommandState& arm = world->shared.inputs.arm;
    ArmVector q_sp, v_sp;
    if (arm.mode == core::ArmMode::kTorque) {
      q_sp = ReadQ(state());
    } else {
      CalcArmSetpoint(world->shared, t, &q_sp, &v_sp);
    }
    arm.q_start = q_sp;
    arm.t_start = t;
  }

  void HoldArm() {
    ArmCommandState& arm = world->shared.inputs.arm;
    const double t = integ().getTime();
    arm.q_start = ReadQ(state());
    const ArmVector lo = (world->shared.arm.q_min.array() + kLimitMargin).matrix();
    const ArmVector hi = (world->shared.arm.q_max.array() - kLimitMargin).matrix();
    arm.q_target = arm.q_start.cwiseMax(lo).cwiseMin(hi);
    arm.mode = core::ArmMode::kPosition;
    arm.duration = 0;
    arm.t_start = t;
  }

  void UpdateCameraScene() {
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      if (!scene.objects[i].fixed) camera->SetObjectPose(i, ObjectPose(i));
    }
  }

  /// The robot's boxes for the camera at X_WC: neutral greys (no scene colour filter picks
  /// them up); a box that contains the camera (the arm swung through the mount) is left out.
  std::vector<ExtraBox> RobotBoxes(const Isometry3d& X_WC) const {
    std::vector<ExtraBox> all = AllRobotBoxes();
    std::vector<ExtraBox> out;
    if (!config.render_robot) return out;
    for (const ExtraBox& e : all) {
      const Vector3d p_S = e.X_WS.inverse() * X_WC.translation();
      const bool contains = (p_S.cwiseAbs() - 0.5 * e.size).maxCoeff() < 0.01;
      if (!contains) out.push_back(e);
    }
    return out;
  }

  std::vector<ExtraBox> AllRobotBoxes() const {
    std::vector<ExtraBox> out;
    const SimTK::State& s = state();
    const Shared& sh = world->shared;
    const std::vector<internal::RobotBox> boxes = internal::MakeRobotBoxes(sh.arm);
    for (const internal::RobotBox& b : boxes) {
      const Isometry3d X = b.body < 0 ? ToIsometry(world->base.getBodyTransform(s))
                                      : ToIsometry(world->joints[b.body].getBodyTransform(s));
      ExtraBox e;
      e.X_WS = X * b.X_BS;
      e.size = b.size;
      e.colour = b.body < 0 ? Vector3d(0.15, 0.15, 0.15) : Vector3d(0.3, 0.3, 0.32);
      out.push_back(e);
    }
    const Isometry3d X5 = Link5Pose();
    for (const ContactShape* p : {&sh.pads[0], &sh.pads[1], &sh.palm}) {
      ExtraBox e;
      e.X_WS = X5 * p->X_BS;
      e.size = 2 * p->half;
      e.colour = Vector3d(0.1, 0.1, 0.1);
      out.push_back(e);
    }
    return out;
  }
};

// ---------------------------------------------------------------- SimBackend

namespace {

// SimBackend's scene calls as the optional SceneControl interface.
class SimSceneControl final : public SceneControl {
 public:
  explicit SimSceneControl(SimBackend& sim) : sim_(sim) {}
  struct Held final : Prepared {
    PreparedScene scene;
  };
  core::Scene CurrentScene() const override { return sim_.CurrentScene(); }
  core::Expected<std::unique_ptr<Prepared>> Prepare(const core::Scene& scene) const override {
    auto prepared = sim_.PrepareScene(scene);
    if (!prepared) return tl::unexpected(prepared.error());
    auto held = std::make_unique<Held>();
    held->scene = std::move(*prepared);
    return std::unique_ptr<Prepared>(std::move(held));
  }
  core::Expected<void> Install(std::unique_ptr<Prepared> prepared) override {
    auto* held = dynamic_cast<Held*>(prepared.get());
    if (held == nullptr) {
      return core::MakeError(core::ErrorCode::kInvalidArgument, "a scene prepared by another backend");
    }
    sim_.InstallScene(std::move(held->scene));
    return {};
  }
  void Reset() override { sim_.Reset(); }
  core::Expected<void> SetObjectPose(const std::string& id, const Eigen::Isometry3d& X_WO) override {
    return sim_.SetObjectPose(id, X_WO);
  }

 private:
  SimBackend& sim_;
};

}  // namespace

SimBackend::SimBackend(const SimConfig& config) : impl_(std::make_unique<Impl>(config)) {
  core::Scene scene = config.scene ? *config.scene : MakeDemoScene();
  const core::Expected<core::Scene> valid = ParseScene(SceneToJson(scene));
  YOUBOT_THROW_UNLESS(valid.has_value());
  impl_->scene = std::move(scene);
  impl_->Build();
  scene_control_ = std::make_unique<SimSceneControl>(*this);
}

SimBackend::~SimBackend() = default;

core::Expected<void> SimBackend::Spin(double dt) {
  if (!std::isfinite(dt) || dt < 0) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "dt = " + std::to_string(dt) + " s: must be finite and >= 0");
  }
  core::Expected<void> r;
  std::chrono::steady_clock::time_point wake;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    r = impl_->Step(dt);
    wake = impl_->PaceTarget();
  }
  std::this_thread::sleep_until(wake);  // outside the lock: readers are not held up
  return r;
}

core::Expected<core::RobotState> SimBackend::ReadState() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Impl& m = *impl_;
  if (m.faulted) return core::MakeError(core::ErrorCode::kHardwareFault, m.fault_message);
  const SimTK::State& s = m.state();
  m.world->system.realize(s, SimTK::Stage::Velocity);
  core::RobotState out;
  out.time = s.getTime();
  out.odometry = m.odometry;
  out.has_ground_truth = true;
  out.ground_truth = m.BasePose(s);
  out.base_velocity = m.BaseTwist(s);
  out.q = m.ReadQ(s);
  out.v = m.ReadV(s);
  out.tau = m.world->CalcArmMotorTorques(s);
  out.gripper_opening = m.opening;
  out.gripper_holding = m.world->shared.held >= 0;
  return out;
}

core::Expected<void> SimBackend::Send(const core::RobotCommand& command) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Impl& m = *impl_;
  if (m.faulted) return core::MakeError(core::ErrorCode::kHardwareFault, m.fault_message);
  const bool base_ok = std::isfinite(command.base.vx) && std::isfinite(command.base.vy) &&
                       std::isfinite(command.base.wz);
  if (command.has_base && !base_ok) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "base: non-finite twist");
  }
  if (command.arm_mode != core::ArmMode::kNone && !AllFinite(command.arm)) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "arm: non-finite set-point");
  }
  if (command.has_gripper && !std::isfinite(command.gripper_opening)) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "gripper_opening: non-finite");
  }
  Shared& sh = m.world->shared;
  const double t = m.integ().getTime();
  m.estop = false;
  if (command.has_base) {
    const double vmax = m.config.base_max_speed;
    Eigen::Vector2d v(command.base.vx, command.base.vy);
    if (v.norm() > vmax) v *= vmax / v.norm();
    sh.inputs.base = core::BaseTwist{
        v.x(), v.y(),
        std::clamp(command.base.wz, -m.config.base_max_yaw_rate, m.config.base_max_yaw_rate)};
    sh.inputs.base_expires = t + base_command_timeout();
  }
  ArmCommandState& arm = sh.inputs.arm;
  const ArmVector lo = sh.arm.q_min.array() + kLimitMargin;
  const ArmVector hi = sh.arm.q_max.array() - kLimitMargin;
  switch (command.arm_mode) {
    case core::ArmMode::kNone:
      break;
    case core::ArmMode::kPosition: {
      m.SetCurrentArmSetpointAsStart(t);
      arm.mode = core::ArmMode::kPosition;
      arm.q_target = command.arm.cwiseMax(lo).cwiseMin(hi);
      // Reach the target at ≤ v_max, and spread a streamed target over the time since the
      // previous one (≤ 0.1 s), so that 100 Hz set-points give a smooth speed, not bang-bang.
      double duration = std::clamp(t - m.last_position_command, 0.0, 0.1);
      for (int i = 0; i < 5; ++i) {
        duration = std::max(duration, std::abs(arm.q_target[i] - arm.q_start[i]) / sh.arm.v_max[i]);
      }
      arm.duration = duration;
      m.last_position_command = t;
      break;
    }
    case core::ArmMode::kVelocity:
      m.SetCurrentArmSetpointAsStart(t);
      arm.mode = core::ArmMode::kVelocity;
      arm.v_cmd = command.arm.cwiseMax(-sh.arm.v_max).cwiseMin(sh.arm.v_max);
      break;
    case core::ArmMode::kTorque:
      arm.mode = core::ArmMode::kTorque;
      arm.tau_cmd = command.arm.cwiseMax(-sh.arm.tau_max).cwiseMin(sh.arm.tau_max);
      break;
  }
  if (command.has_gripper) {
    m.opening_target = std::clamp(command.gripper_opening, m.gripper_min(), m.gripper_max());
    m.open_commanded = command.gripper_opening >= m.gripper_max() - 1e-9;
  }
  m.Reinitialize(SimTK::Stage::Dynamics);
  return {};
}

core::Expected<core::RgbdFrame> SimBackend::ReadCamera() {
  Impl& m = *impl_;
  std::lock_guard<std::mutex> render(m.render_mutex);  // one render at a time
  std::unique_lock<std::mutex> lock(m.mutex);
  if (m.faulted) return core::MakeError(core::ErrorCode::kHardwareFault, m.fault_message);
  const double t = m.integ().getTime();
  const double period = m.config.camera_rate > 0 ? 1.0 / m.config.camera_rate : 0.0;
  if (m.have_frame && t - m.frame.time < period - 1e-9) return m.frame;
  // What the frame needs, taken under the lock; the rendering itself without it.
  std::vector<std::pair<std::size_t, Isometry3d>> poses;
  for (std::size_t i = 0; i < m.scene.objects.size(); ++i) {
    if (!m.scene.objects[i].fixed) poses.emplace_back(i, m.ObjectPose(i));
  }
  const Isometry3d X_WC = CalcCameraPose(m.BasePose(m.state()), m.config.camera_mount);
  const std::vector<ExtraBox> boxes = m.RobotBoxes(X_WC);
  const std::uint64_t generation = m.generation;
  RaycastCamera& camera = *m.render_camera;  // replaced only under render_mutex, held here
  lock.unlock();
  for (const auto& [i, X_WO] : poses) camera.SetObjectPose(i, X_WO);
  core::RgbdFrame frame = camera.Render(X_WC, t, boxes);
  lock.lock();
  if (generation == m.generation) {
    m.frame = frame;
    m.have_frame = true;
    ++m.camera_frames;
  }
  return frame;
}

core::Expected<std::vector<core::ProximityReading>> SimBackend::ReadProximity() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Impl& m = *impl_;
  if (m.faulted) return core::MakeError(core::ErrorCode::kHardwareFault, m.fault_message);
  m.UpdateCameraScene();
  const Isometry3d X_WB = core::ToIsometry(m.BasePose(m.state()));
  std::vector<core::ProximityReading> out;
  const double hx = 0.285, hy = 0.1785, height = 0.05;
  for (int k = 0; k < 6; ++k) {
    const double a = k * core::kPi / 3;
    core::ProximityReading r;
    r.u_B = Vector3d(std::cos(a), std::sin(a), 0);
    const double t_edge = std::min(std::abs(r.u_B.x()) > 1e-9 ? hx / std::abs(r.u_B.x()) : 1e9,
                                   std::abs(r.u_B.y()) > 1e-9 ? hy / std::abs(r.u_B.y()) : 1e9);
    r.p_BS = t_edge * r.u_B + Vector3d(0, 0, height);
    r.max_range = 1.5;
    const std::optional<RayHit> hit =
        m.camera->CastRay(X_WB * r.p_BS, X_WB.linear() * r.u_B, r.max_range, {}, false);
    r.hit = hit.has_value();
    r.range = hit ? hit->distance : r.max_range;
    out.push_back(r);
  }
  return out;
}

void SimBackend::EmergencyStop() noexcept {
  try {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    Impl& m = *impl_;
    m.estop = true;
    m.world->shared.inputs.base = core::BaseTwist{};
    m.world->shared.inputs.base_expires = -1;
    m.HoldArm();
    m.opening_target = m.opening;
    m.open_commanded = false;  // a held object stays held
    m.Reinitialize(SimTK::Stage::Dynamics);
  } catch (...) {
    // Never fails: the worst case is a stop that takes effect at the next Spin.
  }
}

core::Scene SimBackend::CurrentScene() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  core::Scene out = impl_->scene;
  for (std::size_t i = 0; i < out.objects.size(); ++i) out.objects[i].X_WO = impl_->ObjectPose(i);
  return out;
}

struct PreparedScene::Data {
  core::Scene scene;
  std::unique_ptr<World> world;
  std::unique_ptr<RaycastCamera> camera;
};
PreparedScene::PreparedScene() = default;
PreparedScene::~PreparedScene() = default;
PreparedScene::PreparedScene(PreparedScene&&) noexcept = default;
PreparedScene& PreparedScene::operator=(PreparedScene&&) noexcept = default;

core::Expected<PreparedScene> SimBackend::PrepareScene(const core::Scene& scene) const {
  const core::Expected<core::Scene> valid = ParseScene(SceneToJson(scene));
  if (!valid) return tl::unexpected(valid.error());
  SimConfig config;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    config = impl_->config;
  }
  PreparedScene prepared;
  prepared.data_ = std::make_unique<PreparedScene::Data>();
  prepared.data_->scene = scene;
  try {  // outside the lock: the running simulation goes on meanwhile
    auto built = Impl::Construct(config, scene);
    prepared.data_->world = std::move(built.first);
    prepared.data_->camera = std::move(built.second);
  } catch (const std::exception& e) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           std::string("the simulation cannot build this scene: ") + e.what());
  }
  return prepared;
}

void SimBackend::InstallScene(PreparedScene&& prepared) {
  YOUBOT_THROW_UNLESS(prepared.data_ && prepared.data_->world);
  std::lock_guard<std::mutex> render(impl_->render_mutex);  // no frame is being rendered
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->scene = std::move(prepared.data_->scene);
  impl_->Install(std::move(prepared.data_->world), std::move(prepared.data_->camera));
  prepared.data_.reset();
}

core::Expected<void> SimBackend::LoadScene(const core::Scene& scene) {
  auto prepared = PrepareScene(scene);
  if (!prepared) return tl::unexpected(prepared.error());
  InstallScene(std::move(*prepared));
  return {};
}

void SimBackend::Reset() {
  std::lock_guard<std::mutex> render(impl_->render_mutex);  // no frame is being rendered
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->Build();
}

core::Expected<void> SimBackend::SetObjectPose(const std::string& id, const Isometry3d& X_WO) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  Impl& m = *impl_;
  if (!X_WO.matrix().allFinite()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "pose of \"" + id + "\": non-finite");
  }
  for (std::size_t i = 0; i < m.scene.objects.size(); ++i) {
    if (m.scene.objects[i].id != id) continue;
    if (m.scene.objects[i].fixed) {
      return core::MakeError(core::ErrorCode::kInvalidArgument,
                             "object \"" + id + "\" is fixed and cannot be moved");
    }
    if (auto ok = ValidateObjectPose(m.scene.objects[i], X_WO); !ok) return ok;
    if (m.world->shared.held == static_cast<int>(i)) m.Release();
    m.Unlock(i);
    SimTK::State& s = m.integ().updAdvancedState();
    m.world->objects[i].setQToFitTransform(s, ToTransform(X_WO));
    m.world->objects[i].setUToFitVelocity(s, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
    m.rest_time[i] = 0;
    m.Reinitialize(SimTK::Stage::Instance);
    m.have_frame = false;
    ++m.generation;  // a frame being rendered now shows the old pose: not kept
    return {};
  }
  return core::MakeError(core::ErrorCode::kNotFound, "object \"" + id + "\": unknown id");
}

core::Expected<Isometry3d> SimBackend::ReadObjectPose(const std::string& id) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  for (std::size_t i = 0; i < impl_->scene.objects.size(); ++i) {
    if (impl_->scene.objects[i].id == id) return impl_->ObjectPose(i);
  }
  return core::MakeError(core::ErrorCode::kNotFound, "object \"" + id + "\": unknown id");
}

Isometry3d SimBackend::ReadTcpPose() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->Link5Pose() * impl_->world->shared.arm.X_LE;
}

double SimBackend::time() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->integ().getTime();
}

const SimConfig& SimBackend::config() const { return impl_->config; }

void SimBackend::set_speed(double speed) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->config.speed = std::max(0.0, speed);
  impl_->paced = false;
}

SimStats SimBackend::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  SimStats s;
  s.steps = static_cast<std::uint64_t>(impl_->world->integrator->getNumStepsTaken());
  s.camera_frames = impl_->camera_frames;
  for (bool l : impl_->world->shared.locked) s.locked_objects += l ? 1 : 0;
  s.contact_points = impl_->world->shared.last_contacts;
  return s;
}

core::ArmVector CalcSimGravityTorques(const core::ArmVector& q) {
  core::Scene empty;
  SimConfig config;
  config.scene = empty;
  World world(config, empty);
  SimTK::State state = world.initial_state;
  for (int i = 0; i < 5; ++i) world.joints[i].setOneQ(state, 0, q[i]);
  world.system.realize(state, SimTK::Stage::Position);
  return world.CalcGravityHoldTorques(state);
}

}  // namespace youbot::hw
