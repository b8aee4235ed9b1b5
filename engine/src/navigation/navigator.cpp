#include "youbot/engine/navigation/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "youbot/core/frames.hpp"

namespace youbot::engine {
namespace {

using Eigen::Vector2d;

bool IsFinite(const core::Pose2d& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.yaw);
}

double Clamp(double v, double lo, double hi) { return std::min(std::max(v, lo), hi); }

// Closest point on the path at or after segment `from`: segment index and the arc length that
// remains from there to the end of the path [m].
struct PathProjection {
  int segment = 0;
  Vector2d point = Vector2d::Zero();
  double remaining = 0;
};

PathProjection ProjectOnPath(const std::vector<Vector2d>& path, int from, const Vector2d& p) {
  PathProjection best;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int s = std::max(0, from); s + 1 < static_cast<int>(path.size()); ++s) {
    const Vector2d a = path[s], b = path[s + 1];
    const double len2 = (b - a).squaredNorm();
    const double t = len2 > 0 ? Clamp((p - a).dot(b - a) / len2, 0.0, 1.0) : 0.0;
    const Vector2d q = a + t * (b - a);
    const double d2 = (p - q).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best.segment = s;
      best.point = q;
    }
  }
  if (path.size() < 2) {
    best.point = path.empty() ? p : path.back();
    return best;
  }
  best.remaining = (path[best.segment + 1] - best.point).norm();
  for (size_t s = best.segment + 1; s + 1 < path.size(); ++s)
    best.remaining += (path[s + 1] - path[s]).norm();
  return best;
}

Vector2d AdvanceAlongPath(const std::vector<Vector2d>& path, const PathProjection& at,
                          double distance) {
  Vector2d p = at.point;
  for (size_t s = at.segment; s + 1 < path.size(); ++s) {
    const double left = (path[s + 1] - p).norm();
    if (left >= distance) return p + (path[s + 1] - p) * (distance / std::max(left, 1e-12));
    distance -= left;
    p = path[s + 1];
  }
  return path.back();
}

core::Expected<void> Plan(const NavigatorParams& params, const Vector2d& p_WB,
                          const Vector2d& p_WGoal, double time, NavigationState* state) {
  const Eigen::Matrix2Xd p_map = CalcRecentPoints(state->memory, time, params.memory.map_ttl);
  state->grid = MakeOccupancyGrid(params.grid, p_map, p_WB, p_WGoal);
  core::Expected<std::vector<Vector2d>> path = SolveGridPath(state->grid, p_WB, p_WGoal);
  ++state->plans;
  state->plan_time = time;
  if (!path) return tl::unexpected(path.error());
  state->path = std::move(*path);
  state->path_segment = 0;
  state->mode = NavigationMode::kGlobalPath;
  state->best_progress = ProjectOnPath(state->path, 0, p_WB).remaining;
  state->best_time = time;
  return {};
}

}  // namespace

void UpdatePerceptions(const NavigatorParams& params, const NavigationGoal& goal, double time,
                       const std::vector<RayPerception>& rays, NavigationState* state) {
  RememberRays(params.memory, time, rays, goal.target, &state->memory);
  ForgetExpired(params.memory, time, &state->memory);
}

void UpdatePerceptions(const NavigatorParams& params, const NavigationGoal& goal, double time,
                       const Eigen::Ref<const Eigen::Matrix2Xd>& p_W, NavigationState* state) {
  RememberPoints(params.memory, time, p_W, goal.target, &state->memory);
  ForgetExpired(params.memory, time, &state->memory);
}

core::Expected<NavigationStep> SolveNavigationStep(const NavigatorParams& params,
                                                   const NavigationGoal& goal,
                                                   const core::Pose2d& X_WB, double time,
                                                   NavigationState* state) {
  YOUBOT_THROW_UNLESS(state != nullptr);
  if (!IsFinite(X_WB) || !IsFinite(goal.X_WGoal) || !std::isfinite(time) ||
      !goal.v_WGoal.allFinite()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "non-finite pose, goal or time");
  }
  if (state->started && time < state->last_time) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "time " + std::to_string(time) + " s is before the previous step " +
                               std::to_string(state->last_time) + " s");
  }
  const double dt =
      state->started ? Clamp(time - state->last_time, 0.0, 0.5) : params.nominal_period;
  const Vector2d p_WB(X_WB.x, X_WB.y);
  const Vector2d p_WGoal(goal.X_WGoal.x, goal.X_WGoal.y);
  const double yaw_error = core::WrapAngle(goal.X_WGoal.yaw - X_WB.yaw);
  const Eigen::Matrix2Xd p_WO = CalcRecentPoints(state->memory, time, params.memory.reactive_ttl);

  NavigationStep step;
  double nearest = std::numeric_limits<double>::infinity();
  for (int i = 0; i < p_WO.cols(); ++i) nearest = std::min(nearest, (p_WO.col(i) - p_WB).norm());
  step.clearance = nearest - params.field.robot_radius;
  step.p_WCarrot = p_WGoal;

  auto finish = [&](const core::BaseTwist& twist) {
    state->started = true;
    state->last_time = time;
    state->last_twist = twist;
    step.twist = twist;
    step.mode = state->mode;
    step.stalled = state->stalled;
    return step;
  };

  if ((p_WGoal - p_WB).norm() < params.goal_tolerance &&
      std::abs(yaw_error) < params.yaw_tolerance) {
    state->mode = NavigationMode::kArrived;
    return finish(core::BaseTwist{});
  }
  if (state->mode == NavigationMode::kArrived) state->mode = NavigationMode::kReactive;

  // Progress: distance to go (straight, or along the path), and stall detection.
  const bool fallback = params.field.method == AvoidanceMethod::kRotationalWithFallback;
  double progress = (p_WGoal - p_WB).norm();
  if (state->mode == NavigationMode::kGlobalPath) {
    progress = ProjectOnPath(state->path, state->path_segment, p_WB).remaining;
  }
  if (!state->started || progress < state->best_progress - params.stall_progress) {
    state->best_progress = progress;
    state->best_time = time;
  }
  const bool stalled_now = time - state->best_time > params.stall_time;
  if (stalled_now) state->stalled = true;

  PotentialFieldParams field = params.field;
  Vector2d v_feed_forward = goal.v_WGoal;
  if (fallback) {
    const bool replan = state->mode == NavigationMode::kGlobalPath &&
                        time - state->plan_time > params.replan_period;
    if (stalled_now || replan) {
      core::Expected<void> planned = Plan(params, p_WB, p_WGoal, time, state);
      // A periodic re-plan that fails (e.g. a moving obstacle in a passage) keeps the old path;
      // only a stall without a path means trapped.
      if (!planned && (stalled_now || state->mode != NavigationMode::kGlobalPath)) {
        return tl::unexpected(planned.error());
      }
    }
    if (state->mode == NavigationMode::kGlobalPath) {
      const PathProjection at = ProjectOnPath(state->path, state->path_segment, p_WB);
      state->path_segment = at.segment;
      step.p_WCarrot = AdvanceAlongPath(state->path, at, params.lookahead);
      // The path already keeps its distance: along it only the repulsive band acts.
      field.d_rot = field.d_rep;
      field.method = AvoidanceMethod::kRotational;
      v_feed_forward = Vector2d::Zero();
    }
  }

  const Vector2d v_g = CalcGoalVelocity(field, p_WB, step.p_WCarrot, v_feed_forward);
  Vector2d v_W = CalcAvoidanceVelocity(field, p_WB, step.p_WCarrot, v_g, p_WO);

  // Acceleration limit against the previous command (expressed in W now), then the safety
  // filter again: braking for an obstacle may exceed the acceleration limit.
  const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
  const Vector2d v_last_W(c * state->last_twist.vx - s * state->last_twist.vy,
                          s * state->last_twist.vx + c * state->last_twist.vy);
  Vector2d dv = v_W - v_last_W;
  const double dv_max = params.field.max_acceleration * dt;
  if (dv.norm() > dv_max) dv *= dv_max / dv.norm();
  v_W = CalcSafeVelocity(field, p_WB, v_last_W + dv, p_WO);

  core::BaseTwist twist;
  twist.vx = c * v_W.x() + s * v_W.y();
  twist.vy = -s * v_W.x() + c * v_W.y();
  const double wz = Clamp(params.field.yaw_gain * yaw_error, -params.field.max_yaw_rate,
                          params.field.max_yaw_rate);
  const double dw_max = params.field.max_yaw_acceleration * dt;
  twist.wz = Clamp(wz, state->last_twist.wz - dw_max, state->last_twist.wz + dw_max);
  return finish(twist);
}

}  // namespace youbot::engine
