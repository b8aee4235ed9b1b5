#include "youbot/engine/task/motion_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "youbot/core/frames.hpp"

namespace youbot::engine {

Eigen::Isometry3d CalcLinePose(const Eigen::Isometry3d& X_WFrom, const Eigen::Isometry3d& X_WTo,
                               double s) {
  s = std::clamp(s, 0.0, 1.0);
  const Eigen::Quaterniond q0(X_WFrom.linear()), q1(X_WTo.linear());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = q0.slerp(s, q1).normalized().toRotationMatrix();
  X.translation() = (1 - s) * X_WFrom.translation() + s * X_WTo.translation();
  return X;
}

core::Expected<core::ArmVector> SolveArmSetpoint(const ArmModel& model, const core::Pose2d& X_WB,
                                                 const Eigen::Isometry3d& X_WE,
                                                 double limit_margin) {
  const Eigen::Isometry3d X_BE = core::ToIsometry(X_WB).inverse() * X_WE;
  IkOptions options;
  options.limit_margin = limit_margin;
  auto solution = SolveArmIk(model, X_BE, 1, false, options);
  if (!solution) return tl::unexpected(solution.error());
  return solution->q;
}

core::BaseTwist CalcBaseApproachTwist(const core::Pose2d& X_WB, const core::Pose2d& X_WGoal,
                                      double gain, double speed, double yaw_rate) {
  Eigen::Vector2d v_W(gain * (X_WGoal.x - X_WB.x), gain * (X_WGoal.y - X_WB.y));
  if (v_W.norm() > speed) v_W *= speed / v_W.norm();
  const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
  core::BaseTwist twist;
  twist.vx = c * v_W.x() + s * v_W.y();
  twist.vy = -s * v_W.x() + c * v_W.y();
  twist.wz = std::clamp(gain * core::WrapAngle(X_WGoal.yaw - X_WB.yaw), -yaw_rate, yaw_rate);
  return twist;
}

namespace {

// Calls inside(i) for each point of p_W within the grown footprint until it returns true.
template <typename F>
void ForFootprintPoints(const core::Pose2d& X_WB, const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                        double clearance, F&& inside) {
  const double hx = 0.285 + clearance, hy = 0.1785 + clearance;
  const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
  for (Eigen::Index i = 0; i < p_W.cols(); ++i) {
    const double dx = p_W(0, i) - X_WB.x, dy = p_W(1, i) - X_WB.y;
    const double bx = c * dx + s * dy, by = -s * dx + c * dy;
    if (std::abs(bx) < hx && std::abs(by) < hy && inside(i)) return;
  }
}

}  // namespace

bool IsFootprintClear(const core::Pose2d& X_WB, const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                      double clearance) {
  bool clear = true;
  ForFootprintPoints(X_WB, p_W, clearance, [&](Eigen::Index) { return !(clear = false); });
  return clear;
}

double CalcFootprintGap(const core::Pose2d& X_WB, const Eigen::Vector2d& p_W) {
  const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
  const double dx = p_W.x() - X_WB.x, dy = p_W.y() - X_WB.y;
  return std::max(std::abs(c * dx + s * dy) - 0.285, std::abs(-s * dx + c * dy) - 0.1785);
}

int CountFootprintPoints(const core::Pose2d& X_WB, const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                         double clearance) {
  int n = 0;
  ForFootprintPoints(X_WB, p_W, clearance, [&](Eigen::Index) { ++n; return false; });
  return n;
}

core::Expected<core::Pose2d> SolveSegmentBase(const ArmModel& model, const core::Pose2d& X_WB,
                                              const Eigen::Isometry3d& X_WFrom,
                                              const Eigen::Isometry3d& X_WTo,
                                              const Eigen::Ref<const Eigen::Matrix2Xd>& keepout,
                                              double limit_margin, double clearance,
                                              double max_shift, int samples) {
  const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
  auto shifted = [&](double dx, double dy, double f) {
    return core::Pose2d{X_WB.x + f * (c * dx - s * dy), X_WB.y + f * (s * dx + c * dy), X_WB.yaw};
  };
  auto follows_at = [&](double dx, double dy, int n) {
    for (int k = 0; k <= n; ++k) {
      const double f = static_cast<double>(k) / n;
      if (!SolveArmSetpoint(model, shifted(dx, dy, f), CalcLinePose(X_WFrom, X_WTo, f),
                            limit_margin)) {
        return false;
      }
    }
    return true;
  };
  // `samples` poses decide, five times as many confirm (a limit can be crossed between two).
  auto follows = [&](double dx, double dy) {
    return follows_at(dx, dy, samples) && follows_at(dx, dy, 5 * samples);
  };
  if (follows(0, 0)) return X_WB;
  std::vector<Eigen::Vector2d> shifts;
  const int n = static_cast<int>(std::floor(max_shift / 0.01 + 1e-9));
  for (int i = -n; i <= n; ++i) {
    for (int j = -n; j <= n; ++j) {
      const Eigen::Vector2d d(0.01 * i, 0.01 * j);
      if ((i != 0 || j != 0) && d.norm() <= max_shift + 1e-9) shifts.push_back(d);
    }
  }
  std::stable_sort(shifts.begin(), shifts.end(),
                   [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.norm() < b.norm(); });
  for (const Eigen::Vector2d& d : shifts) {
    if (!IsFootprintClear(shifted(d.x(), d.y(), 1), keepout, clearance)) continue;
    if (follows(d.x(), d.y())) return shifted(d.x(), d.y(), 1);
  }
  return core::MakeError(core::ErrorCode::kUnreachable,
                         "no base shift within " + std::to_string(max_shift) +
                             " m lets the arm follow the segment",
                         "segment_unreachable");
}

core::Expected<WholeBodyConfiguration> SolveSupportConfiguration(
    const ArmModel& model, const Eigen::Isometry3d& X_WE, const core::Pose2d& X_WB_now,
    const Eigen::Ref<const Eigen::Matrix2Xd>& keepout, double clearance, double limit_margin,
    const std::vector<Eigen::Isometry3d>& also_reach, bool align_rho4) {
  IkOptions options;
  options.limit_margin = limit_margin;
  const Eigen::Vector3d p = X_WE.translation();
  // ρ4 sampled round the bearing to the pose (aligned, 3.15), or round the base's heading.
  const double heading = align_rho4 ? std::atan2(p.y() - X_WB_now.y, p.x() - X_WB_now.x) : X_WB_now.yaw;
  const Eigen::Vector3d approach = X_WE.linear().col(2);
  const bool vertical = approach.head<2>().norm() < 1e-6;
  double best_cost = std::numeric_limits<double>::infinity();
  WholeBodyConfiguration best;
  // The poses of also_reach with the full margin first: the base stops within its tolerance of
  // the chosen pose and the arm then solves from where it stands (a few mm and mrad off); only
  // when nothing qualifies so, with half of it.
  // ρ1 ≠ 0 (the base turned against the arm plane) only when no stand with ρ1 = 0 qualifies:
  // it swings the chassis clear of a support's corner when the arm plane is fixed by a tilted
  // tool, but puts the arm at the side of its workspace.
  // Last, for a vertical tool, ρ4 all round (every 15°): near a corner of the support the only
  // clear stand may be on another side — the base drives there in a straight line, so it is
  // the last resort.
  struct Tier {
    std::vector<double> rho1s;
    bool all_round;
  };
  const std::vector<Tier> tiers = {{{0.0}, false}, {{-0.4, 0.4, -0.8, 0.8}, false}, {{0.0}, true}};
  // Within a tier: the poses of also_reach at their full height first; only then part of the way
  // (a stand at the edge of the arm's reach is fragile: the base stops a little off it).
  const std::vector<std::vector<double>> fraction_sets = {{1.0}, {1.0, 0.6, 0.35}};
  // Last of all, a pose of also_reach the arm alone misses counts when the whole robot reaches
  // it, the base shifting along the segment (SolveSegmentBase; the task drives to the shifted
  // stand for the pre-place and comes down moving back).
  for (const bool whole_robot : {false, true})
  for (const Tier& tier : tiers)
  for (const auto& fractions : fraction_sets)
  for (const double reach_margin : {limit_margin, 0.5 * limit_margin}) {
    if (std::isfinite(best_cost)) break;
    if (whole_robot && (also_reach.empty() || fractions.size() > 1 || reach_margin < limit_margin)) continue;
    if (tier.all_round && !vertical) break;
    const int rho4_samples = !vertical ? 1 : tier.all_round ? 24 : 13;
    for (const double rho1 : tier.rho1s)
    for (int k = 0; k < rho4_samples; ++k) {
      Redundancy r;
      r.rho1 = rho1;
      r.rho4 = !vertical       ? 0.0
               : tier.all_round ? core::WrapAngle(heading + 2 * M_PI * k / rho4_samples)
                                : core::WrapAngle(heading + 0.15 * (k - rho4_samples / 2));
      auto range = CalcRho2Range(model, X_WE, r, options);
      if (!range) continue;
      constexpr int kRho2Samples = 16;
      for (int j = 0; j <= kRho2Samples; ++j) {
        r.rho2 = range->lo + (range->hi - range->lo) * j / kRho2Samples;
        if (!range->Contains(r.rho2)) continue;
        auto config = SolveWholeBodyIk(model, X_WE, r, options);
        if (!config) continue;
        if (!IsFootprintClear(config->base, keepout, clearance)) continue;
        bool reaches = true;
        for (const Eigen::Isometry3d& X : also_reach) {
          // Or part of the way to it: the task then comes down / retreats along a shorter
          // segment (the same fractions as TaskMachine's step 12).
          bool any = false;
          for (const double f : fractions) {
            any = any || SolveArmSetpoint(model, config->base, CalcLinePose(X_WE, X, f),
                                          reach_margin).has_value();
          }
          if (!any && whole_robot) {
            any = SolveSegmentBase(model, config->base, X_WE, X, keepout, 0.5 * limit_margin,
                                   clearance).has_value();
          }
          reaches = reaches && any;
        }
        if (!reaches) continue;
        const double cost = std::hypot(config->base.x - X_WB_now.x, config->base.y - X_WB_now.y) +
                            0.3 * std::abs(core::WrapAngle(config->base.yaw - X_WB_now.yaw));
        if (cost < best_cost) {
          best_cost = cost;
          best = *config;
        }
      }
    }
  }
  if (!std::isfinite(best_cost)) {
    return core::MakeError(core::ErrorCode::kUnreachable,
                           "no whole-robot configuration reaches the TCP pose with the chassis "
                           "clear of the support",
                           "support_configuration");
  }
  return best;
}

}  // namespace youbot::engine
