#include "youbot/engine/kinematics/youbot_kinematics.hpp"

#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "youbot/core/frames.hpp"

namespace youbot::engine {
namespace {

using core::ArmVector;
using core::kNumArmJoints;
using core::kPi;
using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

Isometry3d MakeOrigin(const Vector3d& xyz, const Vector3d& rpy) {
  Isometry3d X = Isometry3d::Identity();
  X.linear() = core::MakeRotationFromRpy(rpy);
  X.translation() = xyz;
  return X;
}

// Rotation about a unit axis that is ±x, ±y or ±z (the youBot's are), without a general
// AngleAxis: this is on the hot path of every FK and Jacobian.
Matrix3d AxisRotation(const Vector3d& axis, double q) {
  const double c = std::cos(q);
  Matrix3d R = Matrix3d::Identity();
  if (std::abs(axis.z()) > 0.5) {
    const double s = std::sin(q) * (axis.z() > 0 ? 1 : -1);
    R << c, -s, 0, s, c, 0, 0, 0, 1;
  } else if (std::abs(axis.y()) > 0.5) {
    const double s = std::sin(q) * (axis.y() > 0 ? 1 : -1);
    R << c, 0, s, 0, 1, 0, -s, 0, c;
  } else {
    const double s = std::sin(q) * (axis.x() > 0 ? 1 : -1);
    R << 1, 0, 0, 0, c, -s, 0, s, c;
  }
  return R;
}

// Joint frames J_i and link frames L_i (L_i = J_i rotated by q_i) in A.
struct ChainPoses {
  std::array<Isometry3d, kNumArmJoints> X_AL;
  Isometry3d X_AE;
};

ChainPoses CalcChain(const ArmModel& model, const ArmVector& q) {
  ChainPoses out;
  Isometry3d X = Isometry3d::Identity();
  for (int i = 0; i < kNumArmJoints; ++i) {
    X = X * model.X_PJ[i];
    X.linear() = X.linear() * AxisRotation(model.axis[i], q[i]);
    out.X_AL[i] = X;
  }
  out.X_AE = X * model.X_LE;
  return out;
}

Isometry3d PlanarToIsometry(const core::Pose2d& X_WB) { return core::ToIsometry(X_WB); }

// Candle-zero offset of one joint: the origin's rotation angle about the joint axis.
double CandleOffset(const Isometry3d& X_PJ, const Vector3d& axis) {
  const Matrix3d& R = X_PJ.linear();
  if (std::abs(axis.z()) > 0.5) return std::atan2(R(1, 0), R(0, 0));
  if (std::abs(axis.y()) > 0.5) return std::atan2(R(0, 2), R(0, 0));
  return std::atan2(R(2, 1), R(1, 1));
}

double AxisSign(const Vector3d& axis) {
  const double c = std::abs(axis.z()) > 0.5 ? axis.z() : std::abs(axis.y()) > 0.5 ? axis.y() : axis.x();
  return c > 0 ? 1.0 : -1.0;
}

// Brings q_u[i] into [q_min + margin, q_max - margin] by whole turns if that is possible.
bool FitIntoLimits(const ArmModel& model, int i, double margin, double* q) {
  const double lo = model.q_min[i] + margin;
  const double hi = model.q_max[i] - margin;
  if (*q >= lo && *q <= hi) return true;
  const double k = std::ceil((lo - *q) / (2 * kPi));
  const double candidate = *q + 2 * kPi * k;
  if (candidate >= lo && candidate <= hi) {
    *q = candidate;
    return true;
  }
  return false;
}

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4f", v);
  return buf;
}

}  // namespace

ArmModel MakeArmModel(ArmModel m) {
  for (int i = 0; i < kNumArmJoints; ++i) {
    m.candle_sign[i] = AxisSign(m.axis[i]);
    m.candle_offset[i] = CandleOffset(m.X_PJ[i], m.axis[i]);
  }
  auto& p = m.planar;
  p.z_A = m.X_BA.translation().z();
  p.x_A = m.X_BA.translation().x();
  p.d1 = m.X_PJ[0].translation().z() + m.X_PJ[1].translation().z();
  p.a1 = m.X_PJ[0].translation().x() + m.X_PJ[1].translation().x();
  p.a2 = m.X_PJ[2].translation().z();
  p.a3 = m.X_PJ[3].translation().z();
  p.w = m.X_PJ[4].translation().x();
  p.d5 = m.X_PJ[4].translation().z() + m.X_LE.translation().z();
  return m;
}

ArmModel MakeYoubotArmModel() {
  // ../shared/docs/youbot-reference.md, "Arm (from the URDF)". arm_0 = base_footprint +
  // (0.167, 0, 0.098): base_link (0.084) + arm_link_0 (0.143, 0, 0.046) + the joint-1 origin's
  // x (0.024); the rest of the joint-1 origin's height (0.128) stays in X_PJ[0].
  const double deg = kPi / 180.0;
  ArmModel m;
  m.X_BA = MakeOrigin({0.167, 0, 0.098}, {0, 0, 0});
  m.X_PJ[0] = MakeOrigin({0, 0, 0.128}, {0, 0, 170 * deg});
  m.X_PJ[1] = MakeOrigin({0.033, 0, 0.019}, {0, -65 * deg, 0});
  m.X_PJ[2] = MakeOrigin({0, 0, 0.155}, {0, 146 * deg, 0});
  m.X_PJ[3] = MakeOrigin({0, 0, 0.135}, {0, -102.5 * deg, 0});
  m.X_PJ[4] = MakeOrigin({-0.002, 0, 0.130}, {0, 0, 167.5 * deg});
  m.axis = {Vector3d(0, 0, -1), Vector3d(0, 1, 0), Vector3d(0, 1, 0), Vector3d(0, 1, 0),
            Vector3d(0, 0, -1)};
  // TCP: 0.187 m from the joint-4 axis along the approach (= arm_link_5 z); fingertips at 0.2175.
  m.X_LE = MakeOrigin({0, 0, 0.187 - 0.130}, {0, 0, 0});
  m.q_min << 0.0100692, 0.0100692, -5.0265482, 0.0221239, 0.1106193;
  m.q_max << 5.8401396, 2.6179939, -0.0157080, 3.4292032, 5.6415921;
  m.v_max = ArmVector::Constant(90 * deg);
  m.tau_max << 9.5, 9.5, 6.0, 2.0, 1.0;
  return MakeArmModel(m);
}

ArmVector ToCandle(const ArmModel& model, const ArmVector& q_u) {
  return model.candle_sign.cwiseProduct(q_u) + model.candle_offset;
}

ArmVector FromCandle(const ArmModel& model, const ArmVector& q_c) {
  return model.candle_sign.cwiseProduct(q_c - model.candle_offset);
}

Isometry3d CalcArmTcpPose(const ArmModel& model, const ArmVector& q) {
  return CalcChain(model, q).X_AE;
}

Isometry3d CalcTcpPose(const ArmModel& model, const core::Pose2d& X_WB, const ArmVector& q) {
  return PlanarToIsometry(X_WB) * model.X_BA * CalcChain(model, q).X_AE;
}

std::array<Isometry3d, 7> CalcLinkPoses(const ArmModel& model, const core::Pose2d& X_WB,
                                        const ArmVector& q) {
  const ChainPoses chain = CalcChain(model, q);
  const Isometry3d X_WA = PlanarToIsometry(X_WB) * model.X_BA;
  std::array<Isometry3d, 7> out;
  out[0] = X_WA;
  for (int i = 0; i < kNumArmJoints; ++i) out[i + 1] = X_WA * chain.X_AL[i];
  out[6] = X_WA * chain.X_AE;
  return out;
}

core::ArmJacobian CalcArmJacobian(const ArmModel& model, const ArmVector& q) {
  const ChainPoses chain = CalcChain(model, q);
  const Vector3d p_AE = chain.X_AE.translation();
  core::ArmJacobian J;
  for (int i = 0; i < kNumArmJoints; ++i) {
    const Vector3d a = chain.X_AL[i].linear() * model.axis[i];
    J.block<3, 1>(0, i) = a;
    J.block<3, 1>(3, i) = a.cross(p_AE - chain.X_AL[i].translation());
  }
  return J;
}

core::WholeBodyJacobian CalcWholeBodyJacobian(const ArmModel& model, const core::Pose2d& X_WB,
                                              const ArmVector& q) {
  const ChainPoses chain = CalcChain(model, q);
  const Isometry3d X_WA = PlanarToIsometry(X_WB) * model.X_BA;
  const Matrix3d& R_WA = X_WA.linear();
  const Vector3d p_WE = X_WA * chain.X_AE.translation();
  core::WholeBodyJacobian J = core::WholeBodyJacobian::Zero();
  J(3, 0) = 1;  // ∂p/∂x_B
  J(4, 1) = 1;  // ∂p/∂y_B
  // ∂/∂yaw_B: ω = z, v = z × (p_WE − p_WB) — the whole arm swings with the base (erratum 4).
  J(2, 2) = 1;
  J(3, 2) = -(p_WE.y() - X_WB.y);
  J(4, 2) = p_WE.x() - X_WB.x;
  const Vector3d p_AE = chain.X_AE.translation();
  for (int i = 0; i < kNumArmJoints; ++i) {
    const Vector3d a = chain.X_AL[i].linear() * model.axis[i];
    J.block<3, 1>(0, 3 + i) = R_WA * a;
    J.block<3, 1>(3, 3 + i) = R_WA * a.cross(p_AE - chain.X_AL[i].translation());
  }
  return J;
}

bool IsWithinLimits(const ArmModel& model, const ArmVector& q, double margin) {
  for (int i = 0; i < kNumArmJoints; ++i) {
    if (!(q[i] >= model.q_min[i] + margin && q[i] <= model.q_max[i] - margin)) return false;
  }
  return true;
}

ArmPlane CalcArmPlane(const Matrix3d& R_WE, const Redundancy& redundancy,
                      const IkOptions& options) {
  const Vector3d z = R_WE.col(2);
  const double horizontal = std::hypot(z.x(), z.y());
  ArmPlane plane;
  if (horizontal < options.vertical_tolerance) {
    plane.vertical = true;
    plane.theta = redundancy.rho4;
    plane.phi = z.z() > 0 ? 0.0 : kPi;
  } else {
    plane.theta = std::atan2(z.y(), z.x());
    plane.phi = std::atan2(horizontal, z.z());  // erratum 3: pitch from straight up, in (0, π)
    if (redundancy.flipped) {
      plane.theta += kPi;
      plane.phi = -plane.phi;
    }
  }
  return plane;
}

namespace {

// The planar sub-problem shared by the IK and the ρ2 range: height of the wrist above joint 2
// (Z'') and the horizontal TCP–wrist offset (t3).
struct PlanarTarget {
  double Z = 0;   // Z'' [m]
  double t3 = 0;  // horizontal wrist → TCP offset along the arm plane [m]
};

PlanarTarget CalcPlanarTarget(const ArmModel& model, double z_WE, double phi) {
  const auto& p = model.planar;
  const double c = std::cos(phi), s = std::sin(phi);
  PlanarTarget t;
  t.t3 = p.w * c + p.d5 * s;
  t.Z = z_WE - p.z_A - p.d1 - (-p.w * s + p.d5 * c);
  return t;
}

core::Expected<void> CheckPose(const Isometry3d& X_WE) {
  if (!X_WE.matrix().allFinite()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "pose has a non-finite entry");
  }
  const Matrix3d& R = X_WE.linear();
  if ((R.transpose() * R - Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      R.determinant() < 0) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "orientation is not a rotation matrix");
  }
  return {};
}

}  // namespace

core::Expected<Rho2Range> CalcRho2Range(const ArmModel& model, const Isometry3d& X_WE,
                                        const Redundancy& redundancy, const IkOptions& options) {
  if (auto ok = CheckPose(X_WE); !ok) return tl::unexpected(ok.error());
  const ArmPlane plane = CalcArmPlane(X_WE.linear(), redundancy, options);
  const PlanarTarget t = CalcPlanarTarget(model, X_WE.translation().z(), plane.phi);
  const double reach = model.planar.a2 + model.planar.a3;
  const double inner = std::abs(model.planar.a2 - model.planar.a3);
  const double outer2 = reach * reach - t.Z * t.Z;  // (2.39): t1 + t2 > 0
  if (outer2 < 0) {
    return core::MakeError(core::ErrorCode::kUnreachable,
                           "TCP height z = " + Fmt(X_WE.translation().z()) +
                               " m is out of the arm's reach at approach pitch " + Fmt(plane.phi) +
                               " rad (wrist " + Fmt(t.Z) + " m from the joint-2 axis height, max " +
                               Fmt(reach) + " m)",
                           "dexterous_workspace");
  }
  const double R = std::sqrt(outer2);
  const double inner2 = inner * inner - t.Z * t.Z;  // corrected (2.38): the seed's t1 − t2 is
  const double r = inner2 > 0 ? std::sqrt(inner2) : 0.0;  // t2 − t1
  Rho2Range range;
  range.lo = t.t3 - R;
  range.hi = t.t3 + R;
  range.hole_lo = t.t3 - r;
  range.hole_hi = t.t3 + r;
  return range;
}

core::Expected<WholeBodyConfiguration> SolveWholeBodyIk(const ArmModel& model,
                                                        const Isometry3d& X_WE,
                                                        const Redundancy& redundancy,
                                                        const IkOptions& options) {
  if (auto ok = CheckPose(X_WE); !ok) return tl::unexpected(ok.error());
  if (!std::isfinite(redundancy.rho1) || !std::isfinite(redundancy.rho2) ||
      !std::isfinite(redundancy.rho4) || (redundancy.rho3 != 1 && redundancy.rho3 != -1)) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "redundancy parameters must be finite and rho3 must be +1 or -1");
  }
  const auto& p = model.planar;
  const Matrix3d& R = X_WE.linear();
  const Vector3d& pos = X_WE.translation();
  const ArmPlane plane = CalcArmPlane(R, redundancy, options);
  const double ct = std::cos(plane.theta), st = std::sin(plane.theta);
  const double cp = std::cos(plane.phi), sp = std::sin(plane.phi);

  // Planar 2R sub-problem for joints 2 and 3 (seed 2.19–2.26 with the wrist offset).
  const PlanarTarget t = CalcPlanarTarget(model, pos.z(), plane.phi);
  const double X = redundancy.rho2 - t.t3;
  const double reach = p.a2 + p.a3;
  if (t.Z * t.Z > reach * reach) {
    return tl::unexpected(CalcRho2Range(model, X_WE, redundancy, options).error());
  }
  const double r2 = X * X + t.Z * t.Z;
  const double c3 = (r2 - p.a2 * p.a2 - p.a3 * p.a3) / (2 * p.a2 * p.a3);
  if (c3 > 1 + 1e-12 || c3 < -1 - 1e-12) {
    const Rho2Range range = *CalcRho2Range(model, X_WE, redundancy, options);
    std::string allowed = "[" + Fmt(range.lo) + ", " + Fmt(range.hi) + "] m";
    if (range.hole_hi > range.hole_lo) {
      allowed += " without (" + Fmt(range.hole_lo) + ", " + Fmt(range.hole_hi) + ")";
    }
    return core::MakeError(core::ErrorCode::kUnreachable,
                           "rho2 = " + Fmt(redundancy.rho2) + " m is outside its admissible range " +
                               allowed + " for this pose",
                           "rho2_range");
  }
  const double c3c = std::min(1.0, std::max(-1.0, c3));
  const double s3 = redundancy.rho3 * std::sqrt(std::max(0.0, 1 - c3c * c3c));
  ArmVector qc;
  qc[2] = std::atan2(s3, c3c);
  qc[1] = std::atan2(X, t.Z) - std::atan2(p.a3 * s3, p.a2 + p.a3 * c3c);
  qc[3] = plane.phi - qc[1] - qc[2];
  qc[0] = redundancy.rho1;
  // Joint 5 from R = Rz(θ)·Ry(φ)·Rz(q_c5): Rz(q_c5) = Ry(−φ)·Rz(−θ)·R.
  const double m00 = cp * (ct * R(0, 0) + st * R(1, 0)) - sp * R(2, 0);
  const double m10 = -st * R(0, 0) + ct * R(1, 0);
  qc[4] = std::atan2(m10, m00);

  WholeBodyConfiguration out;
  for (int i = 1; i < 4; ++i) qc[i] = core::WrapAngle(qc[i]);
  out.q = FromCandle(model, qc);
  for (int i = 0; i < kNumArmJoints; ++i) {
    if (!FitIntoLimits(model, i, options.limit_margin, &out.q[i]) && options.enforce_limits) {
      return core::MakeError(core::ErrorCode::kJointLimit,
                             "joint " + std::to_string(i + 1) + " would be at q = " + Fmt(out.q[i]) +
                                 " rad, outside [" + Fmt(model.q_min[i] + options.limit_margin) +
                                 ", " + Fmt(model.q_max[i] - options.limit_margin) + "] rad",
                             "joint_limit");
    }
  }
  // Base (seed 2.33–2.35): θ_B = θ − ρ1; the TCP lies (a1 + ρ2) along the arm plane from the
  // joint-1 axis, which is x_A ahead of the base centre.
  const double yaw = plane.theta - redundancy.rho1;
  out.base.yaw = core::WrapAngle(yaw);
  out.base.x = pos.x() - (p.a1 + redundancy.rho2) * ct - p.x_A * std::cos(yaw);
  out.base.y = pos.y() - (p.a1 + redundancy.rho2) * st - p.x_A * std::sin(yaw);
  return out;
}

core::Expected<ArmIkSolution> SolveArmIk(const ArmModel& model, const Isometry3d& X_BE, int rho3,
                                         bool reach_back, const IkOptions& options) {
  if (auto ok = CheckPose(X_BE); !ok) return tl::unexpected(ok.error());
  const auto& p = model.planar;
  const Vector3d& pos = X_BE.translation();
  const double dx = pos.x() - p.x_A, dy = pos.y();
  const double radial = std::hypot(dx, dy);
  // The arm plane contains the joint-1 axis and the TCP; on that axis any heading will do.
  double theta = radial > 1e-9 ? std::atan2(dy, dx) : 0.0;
  double rho2 = radial - p.a1;
  if (reach_back) {
    theta += kPi;
    rho2 = -radial - p.a1;
  }
  const Vector3d n(-std::sin(theta), std::cos(theta), 0);  // normal of the arm plane
  const Vector3d z = X_BE.linear().col(2);
  Vector3d z_in_plane = z - z.dot(n) * n;
  if (z_in_plane.norm() < 1e-9) {
    return core::MakeError(core::ErrorCode::kUnreachable,
                           "the approach axis is perpendicular to the arm's plane through the target",
                           "arm_plane");
  }
  z_in_plane.normalize();
  Isometry3d X_projected = X_BE;
  double residual = 0;
  if (std::abs(z.dot(n)) > 1e-15) {  // not in the plane: turn the tool the least that puts it there
    const Eigen::Quaterniond align = Eigen::Quaterniond::FromTwoVectors(z, z_in_plane);
    X_projected.linear() = align.toRotationMatrix() * X_BE.linear();
    residual = Eigen::AngleAxisd(align).angle();
  }
  Redundancy r;
  r.rho1 = theta;  // base yaw θ − ρ1 = 0: the base stays where it is
  r.rho2 = rho2;
  r.rho3 = rho3;
  r.rho4 = theta;
  const double heading = std::atan2(z_in_plane.y(), z_in_plane.x());
  r.flipped = std::hypot(z_in_plane.x(), z_in_plane.y()) >= options.vertical_tolerance &&
              std::abs(core::WrapAngle(heading - theta)) > kPi / 2;
  const auto solution = SolveWholeBodyIk(model, X_projected, r, options);
  if (!solution) return tl::unexpected(solution.error());
  ArmIkSolution out;
  out.q = solution->q;
  out.orientation_residual = residual;
  return out;
}

core::Expected<ArmIkSolution> SolveArmIkNearest(const ArmModel& model, const Isometry3d& X_BE,
                                                const ArmVector& q_near, const IkOptions& options) {
  std::optional<ArmIkSolution> best;
  std::optional<core::Error> error;
  for (const bool back : {false, true}) {
    for (const int rho3 : {1, -1}) {
      auto s = SolveArmIk(model, X_BE, rho3, back, options);
      if (!s) {
        // The most telling refusal: reachable but outside the limits beats out of reach.
        if (!error || s.error().code == core::ErrorCode::kJointLimit) error = s.error();
        continue;
      }
      const bool better_rotation = best && s->orientation_residual < best->orientation_residual - 1e-9;
      const bool same_rotation = best && std::abs(s->orientation_residual - best->orientation_residual) <= 1e-9;
      if (!best || better_rotation ||
          (same_rotation && (s->q - q_near).norm() < (best->q - q_near).norm())) {
        best = *s;
      }
    }
  }
  if (best) return *best;
  return tl::unexpected(*error);
}

Redundancy CalcRedundancy(const ArmModel& model, const core::Pose2d& X_WB, const ArmVector& q,
                          const IkOptions& options) {
  const auto& p = model.planar;
  const ArmVector qc = ToCandle(model, q);
  Redundancy r;
  r.rho1 = core::WrapAngle(qc[0]);
  const double phi = core::WrapAngle(qc[1] + qc[2] + qc[3]);
  const double theta = X_WB.yaw + qc[0];
  r.rho2 = p.a2 * std::sin(qc[1]) + p.a3 * std::sin(qc[1] + qc[2]) + p.w * std::cos(phi) +
           p.d5 * std::sin(phi);
  r.rho3 = std::sin(qc[2]) >= 0 ? 1 : -1;
  const bool vertical = std::abs(std::sin(phi)) < options.vertical_tolerance;
  r.rho4 = vertical ? core::WrapAngle(theta) : 0.0;
  r.flipped = !vertical && std::sin(phi) < 0;
  return r;
}

}  // namespace youbot::engine
