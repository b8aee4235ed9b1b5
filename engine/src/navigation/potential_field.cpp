#include "youbot/engine/navigation/potential_field.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "youbot/core/frames.hpp"

namespace youbot::engine {
namespace {

using Eigen::Vector2d;

int Find(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

void Unite(std::vector<int>& parent, int a, int b) {
  a = Find(parent, a);
  b = Find(parent, b);
  if (a != b) parent[std::max(a, b)] = std::min(a, b);
}

Vector2d ClampNorm(const Vector2d& v, double max_norm) {
  const double n = v.norm();
  if (n > max_norm && n > 0) return v * (max_norm / n);
  return v;
}

double Clamp(double v, double lo, double hi) { return std::min(std::max(v, lo), hi); }

// Seed field (4.6)–(4.14), errata 5–7: average of the per-point forces weighted by 1/d over the
// points closer than d_rot.
Vector2d CalcRotationalCorrection(const PotentialFieldParams& params, const Vector2d& p_WB,
                                  const Vector2d& p_WGoal, const Vector2d& v_g,
                                  const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO) {
  const double speed = v_g.norm();
  if (speed <= 0 || p_WO.cols() == 0) return Vector2d::Zero();
  // Cluster only the points near the robot: the others exert no force and would only cost time.
  std::vector<int> near;
  near.clear();
  for (int i = 0; i < p_WO.cols(); ++i) {
    if ((p_WO.col(i) - p_WB).squaredNorm() < params.cluster_range * params.cluster_range) {
      near.push_back(i);
    }
  }
  bool any_active = false;
  for (int i : near) {
    if ((p_WO.col(i) - p_WB).squaredNorm() < params.d_rot * params.d_rot) any_active = true;
  }
  if (!any_active) return Vector2d::Zero();
  Eigen::Matrix2Xd p_near;
  p_near.resize(2, static_cast<Eigen::Index>(near.size()));
  for (size_t k = 0; k < near.size(); ++k)
    p_near.col(static_cast<Eigen::Index>(k)) = p_WO.col(near[k]);
  int count = 0;
  const std::vector<int> cluster = CalcClusters(p_near, params.d_max, &count);
  // Direction of rotation per cluster (4.9)–(4.10), erratum 5: signed angle in the plane.
  std::vector<Vector2d, Eigen::aligned_allocator<Vector2d>> centroid;
  std::vector<int> members;
  std::vector<double> s_r;
  centroid.assign(count, Vector2d::Zero());
  members.assign(count, 0);
  s_r.assign(count, 1.0);
  for (size_t k = 0; k < cluster.size(); ++k) {
    centroid[cluster[k]] += p_near.col(static_cast<Eigen::Index>(k));
    ++members[cluster[k]];
  }
  for (int c = 0; c < count; ++c) {
    const Vector2d p_WM = centroid[c] / members[c];
    const Vector2d gm = p_WGoal - p_WM;
    const Vector2d bm = p_WB - p_WM;
    const double phi = std::atan2(gm.x() * bm.y() - gm.y() * bm.x(), gm.dot(bm));
    s_r[c] = phi > 0 ? -1.0 : 1.0;  // (4.10); on the line (φ = 0 or π) turn counter-clockwise
  }
  Vector2d sum = Vector2d::Zero();
  double weight = 0;
  for (size_t k = 0; k < cluster.size(); ++k) {
    const Vector2d p_BO = p_near.col(static_cast<Eigen::Index>(k)) - p_WB;  // robot → obstacle
    const double d = p_BO.norm();
    if (d >= params.d_rot || d <= 1e-9) continue;
    Vector2d force;
    if (d < params.d_rep) {
      const Vector2d f_rep = -p_BO / d * speed;                          // (4.7)
      const double cos_alpha = v_g.dot(f_rep) / (speed * f_rep.norm());  // (4.13), erratum 7
      force = std::abs(cos_alpha) * f_rep;
    } else if (params.rotate_ahead_only && p_BO.dot(v_g) <= 0) {
      continue;  // an obstacle the robot moves away from needs no circumnavigation
    } else {
      // (4.8): [−(Y_B − y_O), X_B − x_O] ‖v_g‖ / d, i.e. tangential, turning with S_R.
      force = s_r[cluster[k]] * Vector2d(p_BO.y(), -p_BO.x()) * (speed / d);
    }
    sum += force / d;  // (4.14), erratum 13: weights 1/d
    weight += 1.0 / d;
  }
  return weight > 0 ? Vector2d(sum / weight) : Vector2d::Zero();
}

// Khatib: F = −∇(½ η (1/ρ − 1/ρ0)²) for each point, ρ = clearance of the robot disc.
Vector2d CalcKhatibCorrection(const PotentialFieldParams& params, const Vector2d& p_WB,
                              const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO) {
  Vector2d sum = Vector2d::Zero();
  for (int i = 0; i < p_WO.cols(); ++i) {
    const Vector2d p_OB = p_WB - p_WO.col(i);
    const double d = p_OB.norm();
    const double rho = std::max(d - params.robot_radius, 1e-3);
    if (rho >= params.khatib_range || d <= 1e-9) continue;
    sum += params.khatib_gain * (1.0 / rho - 1.0 / params.khatib_range) / (rho * rho) * p_OB / d;
  }
  return sum;
}

}  // namespace

std::vector<int> CalcClusters(const Eigen::Ref<const Eigen::Matrix2Xd>& p_W, double d_max,
                              int* count) {
  const int n = static_cast<int>(p_W.cols());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  if (n > 0) {
    // Grid with cells of side d_max/√2: two points in one cell are closer than d_max, so a cell
    // is one cluster at once; neighbours up to two cells away need a pairwise test, which
    // stops at the first close pair or when both cells are already joined.
    const double cell = d_max / std::sqrt(2.0);
    const double d2 = d_max * d_max;
    const Eigen::Vector2d lo = p_W.rowwise().minCoeff();
    const Eigen::Vector2d hi = p_W.rowwise().maxCoeff();
    const double span_x = (hi.x() - lo.x()) / cell, span_y = (hi.y() - lo.y()) / cell;
    // Dense cell array when it is small against the point count, else sorted cell keys.
    const bool dense = (span_x + 1) * (span_y + 1) <= 4.0 * n + 4096;
    const int nx = dense ? static_cast<int>(span_x) + 1 : 0;
    const int ny = dense ? static_cast<int>(span_y) + 1 : 0;
    std::vector<std::int64_t> key(n);
    for (int i = 0; i < n; ++i) {
      const auto ix = static_cast<std::int64_t>((p_W(0, i) - lo.x()) / cell);
      const auto iy = static_cast<std::int64_t>((p_W(1, i) - lo.y()) / cell);
      key[i] = dense ? ix + nx * iy : (ix << 32) | iy;
    }
    // Counting sort of the points by cell: order[start[c] .. start[c + 1]) are cell c's.
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
    std::vector<std::int64_t> cell_key;
    std::vector<int> cell_start;
    for (int k = 0; k < n; ++k) {
      if (k == 0 || key[order[k]] != key[order[k - 1]]) {
        cell_key.push_back(key[order[k]]);
        cell_start.push_back(k);
      } else {
        Unite(parent, order[k], order[k - 1]);
      }
    }
    cell_start.push_back(n);
    const int cells = static_cast<int>(cell_key.size());
    std::vector<int> dense_index;
    if (dense) {
      dense_index.assign(static_cast<size_t>(nx) * ny, -1);
      for (int c = 0; c < cells; ++c) dense_index[cell_key[c]] = c;
    }
    auto lookup = [&](std::int64_t ix, std::int64_t iy) -> int {
      if (dense) {
        if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return -1;
        return dense_index[ix + nx * iy];
      }
      if (ix < 0 || iy < 0) return -1;  // cells are counted from lo: none lies below it
      const std::int64_t k = (ix << 32) | iy;
      const auto it = std::lower_bound(cell_key.begin(), cell_key.end(), k);
      return (it == cell_key.end() || *it != k) ? -1 : static_cast<int>(it - cell_key.begin());
    };
    // Two passes: the 8 adjacent cells first (a close pair is found at once in dense areas),
    // then the second ring, most of which is joined by then. The corner offsets (±2, 2) cannot
    // hold a pair closer than d_max.
    for (int ring = 1; ring <= 2; ++ring) {
      for (int c = 0; c < cells; ++c) {
        const std::int64_t ix = dense ? cell_key[c] % nx : cell_key[c] >> 32;
        const std::int64_t iy = dense ? cell_key[c] / nx : cell_key[c] & 0xffffffff;
        const int a0 = order[cell_start[c]];
        for (int dy = 0; dy <= ring; ++dy) {
          for (int dx = -ring; dx <= ring; ++dx) {
            if (dy == 0 && dx <= 0) continue;  // each unordered cell pair once
            if (std::max(std::abs(dx), dy) != ring) continue;
            if (std::abs(dx) == 2 && dy == 2) continue;
            const int o = lookup(ix + dx, iy + dy);
            if (o < 0 || Find(parent, a0) == Find(parent, order[cell_start[o]])) continue;
            bool linked = false;
            for (int a = cell_start[c]; a < cell_start[c + 1] && !linked; ++a) {
              const Eigen::Vector2d pa = p_W.col(order[a]);
              for (int b = cell_start[o]; b < cell_start[o + 1]; ++b) {
                if ((p_W.col(order[b]) - pa).squaredNorm() < d2) {
                  linked = true;
                  break;
                }
              }
            }
            if (linked) Unite(parent, a0, order[cell_start[o]]);
          }
        }
      }
    }
  }
  std::vector<int> label(n, -1);
  std::vector<int> out(n);
  int next = 0;
  for (int i = 0; i < n; ++i) {
    const int r = Find(parent, i);
    if (label[r] < 0) label[r] = next++;
    out[i] = label[r];
  }
  if (count != nullptr) *count = next;
  return out;
}

Vector2d CalcGoalVelocity(const PotentialFieldParams& params, const Vector2d& p_WB,
                          const Vector2d& p_WGoal, const Vector2d& v_WGoal) {
  const Vector2d v_g = v_WGoal + params.position_gain * (p_WGoal - p_WB);
  return ClampNorm(v_g, params.max_speed);
}

Vector2d CalcSafeVelocity(const PotentialFieldParams& params, const Vector2d& p_WB,
                          const Vector2d& v_W, const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO) {
  Vector2d v = ClampNorm(v_W, params.max_speed);
  const double d_safe = params.robot_radius + params.safety_margin;
  // Only points whose constraint can bind at max_speed matter.
  const double d_relevant = d_safe + params.max_speed / params.safety_gain;
  // Two passes of sequential projection onto the half-planes v·u ≤ gain·clearance, then a
  // final check that scales the velocity down if a constraint is still violated.
  for (int pass = 0; pass < 3; ++pass) {
    bool violated = false;
    for (int i = 0; i < p_WO.cols(); ++i) {
      const Vector2d p_BO = p_WO.col(i) - p_WB;
      const double d2 = p_BO.squaredNorm();
      if (d2 >= d_relevant * d_relevant || d2 <= 1e-18) continue;
      const double d = std::sqrt(d2);
      const Vector2d u = p_BO / d;
      const double limit = params.safety_gain * (d - d_safe);
      const double approach = v.dot(u);
      if (approach > limit + 1e-12) {
        violated = true;
        if (pass < 2) {
          v -= (approach - limit) * u;
        }
      }
    }
    if (!violated) break;
    if (pass == 2) {
      // Still infeasible after projection (points all around): move straight out of the
      // tightest constraint only.
      double worst = 1e9;
      Vector2d u_worst = Vector2d::Zero();
      for (int i = 0; i < p_WO.cols(); ++i) {
        const Vector2d p_BO = p_WO.col(i) - p_WB;
        const double d = p_BO.norm();
        if (d < worst && d > 1e-9) {
          worst = d;
          u_worst = p_BO / d;
        }
      }
      v = std::min(0.0, params.safety_gain * (worst - d_safe)) * u_worst;
    }
  }
  return ClampNorm(v, params.max_speed);
}

Vector2d CalcAvoidanceVelocity(const PotentialFieldParams& params, const Vector2d& p_WB,
                               const Vector2d& p_WGoal, const Vector2d& v_WGoal,
                               const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO) {
  Vector2d v = v_WGoal;  // F_att = v_g (4.6)
  if (params.method == AvoidanceMethod::kKhatib) {
    v += CalcKhatibCorrection(params, p_WB, p_WO);
  } else {
    v += CalcRotationalCorrection(params, p_WB, p_WGoal, v_WGoal, p_WO);
  }
  return CalcSafeVelocity(params, p_WB, v, p_WO);
}

core::BaseTwist CalcBaseTwist(const PotentialFieldParams& params, const core::Pose2d& X_WB,
                              const core::Pose2d& X_WGoal,
                              const Eigen::Ref<const Eigen::Matrix2Xd>& p_WO) {
  const Vector2d p_WB(X_WB.x, X_WB.y);
  const Vector2d p_WGoal(X_WGoal.x, X_WGoal.y);
  const Vector2d v_g = CalcGoalVelocity(params, p_WB, p_WGoal);
  const Vector2d v_W = CalcAvoidanceVelocity(params, p_WB, p_WGoal, v_g, p_WO);
  // (4.3): u_b = R(q_b)ᵀ v, i.e. the world velocity expressed in B.
  const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
  core::BaseTwist twist;
  twist.vx = c * v_W.x() + s * v_W.y();
  twist.vy = -s * v_W.x() + c * v_W.y();
  twist.wz = Clamp(params.yaw_gain * core::WrapAngle(X_WGoal.yaw - X_WB.yaw), -params.max_yaw_rate,
                   params.max_yaw_rate);
  return twist;
}

}  // namespace youbot::engine
