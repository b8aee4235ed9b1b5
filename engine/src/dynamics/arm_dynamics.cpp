#include "youbot/engine/dynamics/arm_dynamics.hpp"

#include <Eigen/Geometry>

namespace youbot::engine {
namespace {

using core::ArmVector;
using core::kNumArmJoints;
using Eigen::Matrix3d;
using Eigen::Vector3d;

LinkInertia MakeLink(double mass, const Vector3d& p_LCm, double ixx, double iyy, double izz) {
  LinkInertia l;
  l.mass = mass;
  l.p_LCm = p_LCm;
  l.I_Cm_L = Vector3d(ixx, iyy, izz).asDiagonal();
  return l;
}

// Link frames L_i and the TCP in arm_0 A (from the lead's FK, expressed in A).
struct Frames {
  std::array<Eigen::Isometry3d, kNumArmJoints> X_AL;
  Eigen::Isometry3d X_AE;
};

Frames CalcFrames(const ArmModel& model, const ArmVector& q) {
  const std::array<Eigen::Isometry3d, 7> X_BX = CalcLinkPoses(model, core::Pose2d{}, q);
  const Eigen::Isometry3d X_AB = model.X_BA.inverse();
  Frames f;
  for (int i = 0; i < kNumArmJoints; ++i) f.X_AL[i] = X_AB * X_BX[i + 1];
  f.X_AE = X_AB * X_BX[6];
  return f;
}

}  // namespace

ArmDynamicsModel MakeYoubotArmDynamics() {
  ArmDynamicsModel m;
  // Table D.1: mass, I_xx, I_yy, I_zz of the DH frames, CoM re-expressed in L_i (header).
  // Link 1: DH (x, y, z) = L (x, z, y).  Links 2, 3: DH (x, y, z) = L (z, x, y).
  // Links 4, 5: DH axes = L axes.
  m.links[0] = MakeLink(1.390, {0.017, 0, -0.0545}, 0.002952, 0.0058821, 0.006009);
  m.links[1] = MakeLink(1.318, {0, 0, 0.078}, 0.0005483, 0.003163, 0.003114);
  m.links[2] = MakeLink(0.821, {0, 0, 0.068}, 0.0004196, 0.0018468, 0.0017276);
  m.links[3] = MakeLink(0.769, {-0.002, 0, 0.062}, 0.006764, 0.0010573, 0.000661);
  m.links[4] = MakeLink(0.678, {0, 0, -0.005}, 0.001934, 0.001602, 0.00689);
  return m;
}

ArmVector CalcInverseDynamics(const ArmModel& kinematics, const ArmDynamicsModel& dynamics,
                              const ArmVector& q, const ArmVector& v, const ArmVector& a,
                              double payload_mass) {
  const Frames f = CalcFrames(kinematics, q);
  // Everything in A coordinates. o_i = joint-i origin, z_i = joint-i axis, c_i = CoM of link i.
  std::array<Vector3d, kNumArmJoints> o, z, c, w, dw, a_c;
  std::array<Matrix3d, kNumArmJoints> I;
  for (int i = 0; i < kNumArmJoints; ++i) {
    o[i] = f.X_AL[i].translation();
    z[i] = f.X_AL[i].linear() * kinematics.axis[i];  // the axis is invariant under its rotation
    c[i] = f.X_AL[i] * dynamics.links[i].p_LCm;
    const Matrix3d& R = f.X_AL[i].linear();
    I[i] = R * dynamics.links[i].I_Cm_L * R.transpose();
  }
  // Forward: angular velocity/acceleration, linear acceleration of the CoMs. Gravity enters as
  // an upward acceleration of the base.
  Vector3d w_prev = Vector3d::Zero(), dw_prev = Vector3d::Zero();
  Vector3d a_o_prev = -dynamics.g_A;
  Vector3d o_prev = Vector3d::Zero();
  for (int i = 0; i < kNumArmJoints; ++i) {
    const Vector3d r = o[i] - o_prev;  // fixed in link i−1
    const Vector3d a_o = a_o_prev + dw_prev.cross(r) + w_prev.cross(w_prev.cross(r));
    w[i] = w_prev + z[i] * v[i];
    dw[i] = dw_prev + z[i] * a[i] + w_prev.cross(z[i] * v[i]);
    const Vector3d rc = c[i] - o[i];
    a_c[i] = a_o + dw[i].cross(rc) + w[i].cross(w[i].cross(rc));
    w_prev = w[i];
    dw_prev = dw[i];
    a_o_prev = a_o;
    o_prev = o[i];
  }
  // Payload: a point mass at the TCP, carried by link 5.
  const Vector3d p_E = f.X_AE.translation();
  const Vector3d r_E = p_E - o[kNumArmJoints - 1];
  const Vector3d a_E = a_o_prev + dw_prev.cross(r_E) + w_prev.cross(w_prev.cross(r_E));
  // Backward: force f_i and moment n_i (about o_i) that link i−1 exerts on link i.
  Vector3d f_next = payload_mass * a_E;
  Vector3d n_next = Vector3d::Zero();
  Vector3d o_next = p_E;  // the payload's force acts at the TCP
  ArmVector tau;
  for (int i = kNumArmJoints - 1; i >= 0; --i) {
    const double m = dynamics.links[i].mass;
    const Vector3d F = m * a_c[i];
    const Vector3d N = I[i] * dw[i] + w[i].cross(I[i] * w[i]);
    const Vector3d fi = F + f_next;
    const Vector3d ni = N + n_next + (c[i] - o[i]).cross(F) + (o_next - o[i]).cross(f_next);
    tau[i] = ni.dot(z[i]);
    f_next = fi;
    n_next = ni;
    o_next = o[i];
  }
  return tau;
}

ArmVector CalcGravityTorques(const ArmModel& kinematics, const ArmDynamicsModel& dynamics,
                             const ArmVector& q, double payload_mass) {
  return CalcInverseDynamics(kinematics, dynamics, q, ArmVector::Zero(), ArmVector::Zero(),
                             payload_mass);
}

double CalcPotentialEnergy(const ArmModel& kinematics, const ArmDynamicsModel& dynamics,
                           const ArmVector& q, double payload_mass) {
  const Frames f = CalcFrames(kinematics, q);
  double V = 0;
  for (int i = 0; i < kNumArmJoints; ++i) {
    V -= dynamics.links[i].mass * dynamics.g_A.dot(f.X_AL[i] * dynamics.links[i].p_LCm);
  }
  V -= payload_mass * dynamics.g_A.dot(f.X_AE.translation());
  return V;
}

}  // namespace youbot::engine
