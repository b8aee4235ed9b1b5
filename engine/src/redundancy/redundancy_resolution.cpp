#include "youbot/engine/redundancy/redundancy_resolution.hpp"

#include <algorithm>
#include <functional>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "youbot/core/frames.hpp"

namespace youbot::engine {
namespace {

using core::ArmVector;
using core::kNumArmJoints;

// Projects ρ2 into the admissible range shrunk by `margin`, skipping the hole to its nearer side.
double ProjectIntoRange(const Rho2Range& range, double rho2, double margin) {
  const double lo = range.lo + margin;
  const double hi = range.hi - margin;
  double r = std::clamp(rho2, lo, std::max(lo, hi));
  if (range.hole_hi > range.hole_lo && r > range.hole_lo - margin && r < range.hole_hi + margin) {
    const double mid = 0.5 * (range.hole_lo + range.hole_hi);
    r = r < mid ? range.hole_lo - margin : range.hole_hi + margin;
    r = std::clamp(r, lo, std::max(lo, hi));
  }
  return r;
}

double MiddleOfWidestInterval(const Rho2Range& range) {
  if (!(range.hole_hi > range.hole_lo)) return 0.5 * (range.lo + range.hi);
  const double left = range.hole_lo - range.lo;
  const double right = range.hi - range.hole_hi;
  return left >= right ? 0.5 * (range.lo + range.hole_lo) : 0.5 * (range.hole_hi + range.hi);
}

}  // namespace

double CalcJointLimitObjective(const ArmModel& model, const ArmVector& q) {
  double worst = 0;
  for (int i = 0; i < kNumArmJoints; ++i) {
    const double mid = 0.5 * (model.q_max[i] + model.q_min[i]);
    const double span = std::abs(model.q_max[i] - model.q_min[i]);
    worst = std::max(worst, 2 * std::abs(mid - q[i]) / span);
  }
  return 1 - worst;
}

double CalcJointLimitPenalty(const ArmModel& model, const ArmVector& q, double k) {
  double product = 1;
  for (int i = 0; i < kNumArmJoints; ++i) {
    const double span = model.q_max[i] - model.q_min[i];
    product *= std::max(0.0, (q[i] - model.q_min[i]) * (model.q_max[i] - q[i]) / (span * span));
  }
  return 1 - std::exp(-k * product);
}

double CalcManipulability(const core::WholeBodyJacobian& J) {
  // Translational rows only, as the seed's (3.6): the 5-DoF arm cannot turn about the horizontal
  // axis of its own plane when the tool is vertical, so the 6×8 measure would vanish for every
  // vertical grasp.
  const Eigen::Matrix<double, 3, 8> Jv = J.bottomRows<3>();
  const Eigen::Matrix3d JJt = Jv * Jv.transpose();
  return std::sqrt(std::max(0.0, JJt.determinant()));
}

double CalcRedundancyObjective(const ArmModel& model, const core::Pose2d& X_WB, const ArmVector& q,
                               const RedundancyParams& params) {
  const double U_l = CalcJointLimitObjective(model, q);
  if (U_l < 0) return U_l;
  return CalcManipulability(CalcWholeBodyJacobian(model, X_WB, q)) *
         CalcJointLimitPenalty(model, q, params.penalty_k);
}

core::Expected<double> CalcObjectiveAtRho2(const ArmModel& model, const Eigen::Isometry3d& X_WE,
                                           const Redundancy& redundancy,
                                           const RedundancyParams& params) {
  IkOptions options = params.ik;
  options.enforce_limits = false;  // U_l < 0 must guide ρ2 back into the limits
  const auto solution = SolveWholeBodyIk(model, X_WE, redundancy, options);
  if (!solution) return tl::unexpected(solution.error());
  return CalcRedundancyObjective(model, solution->base, solution->q, params);
}

core::Expected<double> CalcRho2AscentStep(const ArmModel& model, const Eigen::Isometry3d& X_WE,
                                          const Redundancy& redundancy,
                                          const RedundancyParams& params) {
  const auto range = CalcRho2Range(model, X_WE, redundancy, params.ik);
  if (!range) return tl::unexpected(range.error());
  const double rho2 = ProjectIntoRange(*range, redundancy.rho2, params.range_margin);
  Redundancy probe = redundancy;
  const double h = params.fd_step;
  probe.rho2 = rho2 + h;
  const auto u_plus = CalcObjectiveAtRho2(model, X_WE, probe, params);
  probe.rho2 = rho2 - h;
  const auto u_minus = CalcObjectiveAtRho2(model, X_WE, probe, params);
  probe.rho2 = rho2;
  const auto u_mid = CalcObjectiveAtRho2(model, X_WE, probe, params);
  double gradient = 0;
  if (u_plus && u_minus) {
    gradient = (*u_plus - *u_minus) / (2 * h);
  } else if (u_plus && u_mid) {
    gradient = (*u_plus - *u_mid) / h;
  } else if (u_minus && u_mid) {
    gradient = (*u_mid - *u_minus) / h;
  }
  const double step = std::clamp(params.gamma * gradient, -params.max_step, params.max_step);
  return ProjectIntoRange(*range, rho2 + step, params.range_margin);
}

core::Expected<double> SolveRho2ByAscent(const ArmModel& model, const Eigen::Isometry3d& X_WE,
                                         Redundancy redundancy, const RedundancyParams& params,
                                         int max_iterations, double tol) {
  const auto range = CalcRho2Range(model, X_WE, redundancy, params.ik);
  if (!range) return tl::unexpected(range.error());
  // U(ρ2) can have several hills: one per admissible interval (the hole splits the range) and
  // per limit-free stretch, with U_l < 0 valleys between them. So a coarse scan picks the two
  // best starting points, the caller's ρ2 is a third, and the best summit wins. The on-line
  // controller calls CalcRho2AscentStep alone, from the current ρ2.
  constexpr int kScan = 32;
  std::vector<std::pair<double, double>> scanned;  // (U, ρ2)
  for (int i = 0; i <= kScan; ++i) {
    const double r = ProjectIntoRange(*range, range->lo + (range->hi - range->lo) * i / kScan,
                                      params.range_margin);
    Redundancy probe = redundancy;
    probe.rho2 = r;
    const auto u = CalcObjectiveAtRho2(model, X_WE, probe, params);
    if (u) scanned.push_back({*u, r});
  }
  std::sort(scanned.begin(), scanned.end(), std::greater<>());
  std::vector<double> starts;
  if (std::isfinite(redundancy.rho2) && range->Contains(redundancy.rho2)) {
    starts.push_back(redundancy.rho2);
  }
  for (size_t i = 0; i < std::min<size_t>(2, scanned.size()); ++i) starts.push_back(scanned[i].second);
  if (starts.empty()) starts.push_back(MiddleOfWidestInterval(*range));

  double best_rho2 = starts.front();
  double best_u = -std::numeric_limits<double>::infinity();
  for (const double start : starts) {
    // Adaptive gain: a fixed γ is slow where U is flat and overshoots where it is steep, so γ
    // grows while steps keep their sign and halves when they flip.
    RedundancyParams p = params;
    Redundancy r = redundancy;
    r.rho2 = start;
    double previous_step = 0;
    for (int i = 0; i < max_iterations; ++i) {
      const auto next = CalcRho2AscentStep(model, X_WE, r, p);
      if (!next) return next;
      const double step = *next - r.rho2;
      r.rho2 = *next;
      if (std::abs(step) < tol) break;
      p.gamma *= (step * previous_step < 0) ? 0.5 : 1.2;
      previous_step = step;
    }
    const auto u = CalcObjectiveAtRho2(model, X_WE, r, params);
    if (u && *u > best_u) {
      best_u = *u;
      best_rho2 = r.rho2;
    }
  }
  return best_rho2;
}

double CalcRho4Aligned(const ArmModel& model, const core::Pose2d& X_WB,
                       const Eigen::Vector3d& p_WG) {
  const double x_A = X_WB.x + model.planar.x_A * std::cos(X_WB.yaw);
  const double y_A = X_WB.y + model.planar.x_A * std::sin(X_WB.yaw);
  return std::atan2(p_WG.y() - y_A, p_WG.x() - x_A);
}

CameraViewResult CalcRho1ForCameraView(const ArmModel& model, double theta_arm,
                                       const Eigen::Vector2d& p_WB_xy, const Eigen::Vector2d& p_WT,
                                       double camera_yaw, double fov, double limit_margin) {
  const Eigen::Vector2d d = p_WT - p_WB_xy;
  const double bearing = std::atan2(d.y(), d.x());
  const double yaw_wanted = bearing - camera_yaw;  // (3.16) with the camera's own heading
  // ρ1 = q_c1 = sign·q_u1 + offset; its range follows from joint 1's limits.
  const double s = model.candle_sign[0], o = model.candle_offset[0];
  const double a = s * (model.q_min[0] + limit_margin) + o;
  const double b = s * (model.q_max[0] - limit_margin) + o;
  const double lo = std::min(a, b), hi = std::max(a, b);
  double rho1 = core::WrapAngle(theta_arm - yaw_wanted);  // (3.17)
  if (rho1 < lo || rho1 > hi) {
    const double to_lo = std::abs(core::WrapAngle(rho1 - lo));
    const double to_hi = std::abs(core::WrapAngle(rho1 - hi));
    rho1 = to_lo < to_hi ? lo : hi;
  }
  CameraViewResult result;
  result.rho1 = rho1;
  result.bearing_error = std::abs(core::WrapAngle(theta_arm - rho1 + camera_yaw - bearing));
  result.in_view = result.bearing_error < 0.5 * fov;
  return result;
}

}  // namespace youbot::engine
