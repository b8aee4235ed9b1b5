#pragma once
// 2-D navigation benchmark harness (tests and bench/navigation_bench.cpp): a kinematic
// omnidirectional base with simulated proximity rays in polygonal worlds, the worlds of
// issue 4 (U-trap, concave obstacle, narrow passages, clutter, a moving obstacle, seeded random
// clutter) and the metrics (success, collisions, path length ratio, min clearance, time).
// Geometry here is written independently of engine/src/navigation (exact polygon distances).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "youbot/core/frames.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/navigation/navigator.hpp"

namespace youbot::test {

using Polygon = std::vector<Eigen::Vector2d>;  ///< convex, counter-clockwise, in W [m]

/// Rectangle of size (sx, sy) centred at (cx, cy), turned by yaw [rad].
inline Polygon MakeBox(double cx, double cy, double sx, double sy, double yaw = 0) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Polygon p;
  const double hx = sx / 2, hy = sy / 2;
  for (const Eigen::Vector2d& l : {Eigen::Vector2d(-hx, -hy), Eigen::Vector2d(hx, -hy),
                                   Eigen::Vector2d(hx, hy), Eigen::Vector2d(-hx, hy)}) {
    p.emplace_back(cx + c * l.x() - s * l.y(), cy + s * l.x() + c * l.y());
  }
  return p;
}

/// A box moving back and forth between two centres at constant speed.
struct MovingBox {
  Eigen::Vector2d a, b;  ///< end points of the centre's motion in W [m]
  Eigen::Vector2d size;  ///< [m]
  double speed = 0.3;    ///< [m/s]
  double phase = 0;      ///< initial position as a fraction of a→b
  Polygon At(double t) const {
    const double len = (b - a).norm();
    double u = std::fmod(phase * len + speed * t, 2 * len);
    if (u > len) u = 2 * len - u;
    const Eigen::Vector2d c = a + (b - a) * (u / len);
    return MakeBox(c.x(), c.y(), size.x(), size.y());
  }
};

struct NavWorld {
  std::string name;
  std::vector<Polygon> obstacles;
  std::vector<MovingBox> moving;
  core::Pose2d start, goal;
  double time_limit = 90;  ///< [s] simulated
};

/// Obstacles at time t [s].
inline std::vector<Polygon> ObstaclesAt(const NavWorld& world, double t) {
  std::vector<Polygon> out = world.obstacles;
  for (const MovingBox& m : world.moving) out.push_back(m.At(t));
  return out;
}

/// youBot footprint (0.570 × 0.357 m) at a base pose.
inline Polygon Footprint(const core::Pose2d& X_WB) {
  return MakeBox(X_WB.x, X_WB.y, 0.570, 0.357, X_WB.yaw);
}

inline double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

inline double PointSegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                                   const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

inline bool PointInConvex(const Eigen::Vector2d& p, const Polygon& poly) {
  for (size_t i = 0; i < poly.size(); ++i) {
    if (Cross(poly[(i + 1) % poly.size()] - poly[i], p - poly[i]) < 0) return false;
  }
  return true;
}

/// Distance between a point and a convex polygon (0 inside) [m].
inline double PointPolygonDistance(const Eigen::Vector2d& p, const Polygon& poly) {
  if (PointInConvex(p, poly)) return 0;
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < poly.size(); ++i) {
    d = std::min(d, PointSegmentDistance(p, poly[i], poly[(i + 1) % poly.size()]));
  }
  return d;
}

/// Separating-axis overlap test of two convex polygons.
inline bool ConvexOverlap(const Polygon& a, const Polygon& b) {
  for (const Polygon* p : {&a, &b}) {
    for (size_t i = 0; i < p->size(); ++i) {
      const Eigen::Vector2d e = (*p)[(i + 1) % p->size()] - (*p)[i];
      const Eigen::Vector2d n(-e.y(), e.x());
      double amin = 1e18, amax = -1e18, bmin = 1e18, bmax = -1e18;
      for (const Eigen::Vector2d& v : a) {
        amin = std::min(amin, n.dot(v));
        amax = std::max(amax, n.dot(v));
      }
      for (const Eigen::Vector2d& v : b) {
        bmin = std::min(bmin, n.dot(v));
        bmax = std::max(bmax, n.dot(v));
      }
      if (amax < bmin || bmax < amin) return false;
    }
  }
  return true;
}

/// Clearance between two convex polygons: 0 when they overlap [m].
inline double PolygonDistance(const Polygon& a, const Polygon& b) {
  if (ConvexOverlap(a, b)) return 0;
  double d = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& v : a) d = std::min(d, PointPolygonDistance(v, b));
  for (const Eigen::Vector2d& v : b) d = std::min(d, PointPolygonDistance(v, a));
  return d;
}

/// Distance along a ray (origin o, unit u) to the first polygon edge, or infinity.
inline double RayCast(const Eigen::Vector2d& o, const Eigen::Vector2d& u,
                      const std::vector<Polygon>& obstacles) {
  double best = std::numeric_limits<double>::infinity();
  for (const Polygon& poly : obstacles) {
    for (size_t i = 0; i < poly.size(); ++i) {
      const Eigen::Vector2d a = poly[i], e = poly[(i + 1) % poly.size()] - poly[i];
      const double den = Cross(u, e);
      if (std::abs(den) < 1e-12) continue;
      const double t = Cross(a - o, e) / den;
      const double s = Cross(a - o, u) / den;
      if (t >= 0 && s >= 0 && s <= 1) best = std::min(best, t);
    }
  }
  return best;
}

/// Six proximity sensors around the chassis (seed 7.4), each sampled by `rays_per_sensor` rays
/// spread over `fan` [rad] (1 ray = the seed's thin ray), range from the chassis edge [m].
struct RaySensorConfig {
  int sensors = 6;
  int rays_per_sensor = 7;
  double fan = 60 * core::kPi / 180;
  double range = 1.5;
};

inline std::vector<engine::RayPerception> SenseRays(const RaySensorConfig& config,
                                                    const core::Pose2d& X_WB,
                                                    const std::vector<Polygon>& obstacles) {
  std::vector<engine::RayPerception> rays;
  const Eigen::Vector2d p_WB(X_WB.x, X_WB.y);
  for (int s = 0; s < config.sensors; ++s) {
    for (int k = 0; k < config.rays_per_sensor; ++k) {
      const double offset = config.rays_per_sensor == 1
                                ? 0.0
                                : config.fan * (k / (config.rays_per_sensor - 1.0) - 0.5);
      const double angle = X_WB.yaw + 2 * core::kPi * s / config.sensors + offset;
      const Eigen::Vector2d u(std::cos(angle), std::sin(angle));
      // Sensor on the chassis edge: where the ray from the centre leaves the footprint.
      const double cb = std::abs(std::cos(angle - X_WB.yaw)),
                   sb = std::abs(std::sin(angle - X_WB.yaw));
      const double edge = std::min(cb > 1e-9 ? 0.285 / cb : 1e9, sb > 1e-9 ? 0.1785 / sb : 1e9);
      engine::RayPerception ray;
      ray.p_WS = p_WB + edge * u;
      ray.u_W = u;
      const double hit = RayCast(ray.p_WS, u, obstacles);
      ray.hit = hit <= config.range;
      ray.range = ray.hit ? hit : config.range;
      rays.push_back(ray);
    }
  }
  return rays;
}

struct NavRunResult {
  bool arrived = false;
  bool trapped = false;    ///< the navigator returned kNoPathFound
  int collisions = 0;      ///< control steps with the footprint overlapping an obstacle
  double path_length = 0;  ///< [m]
  double straight = 0;     ///< start-goal distance [m]
  double min_clearance = std::numeric_limits<double>::infinity();  ///< footprint ↔ obstacles [m]
  double time = 0;  ///< until arrival or the limit [s]
  int plans = 0;    ///< A* plans made
  core::Pose2d final_pose;
  std::vector<core::Pose2d> trajectory;  ///< every 10th step
};

/// Runs one navigation in a world at 20 Hz until arrival, kNoPathFound or the time limit.
inline NavRunResult RunNavigation(const NavWorld& world, const engine::NavigatorParams& params,
                                  const RaySensorConfig& sensors = {}, double dt = 0.05) {
  NavRunResult r;
  engine::NavigationState state;
  engine::NavigationGoal goal;
  goal.X_WGoal = world.goal;
  core::Pose2d X_WB = world.start;
  r.straight = std::hypot(world.goal.x - world.start.x, world.goal.y - world.start.y);
  int k = 0;
  for (double t = 0; t <= world.time_limit; t += dt, ++k) {
    const std::vector<Polygon> obstacles = ObstaclesAt(world, t);
    engine::UpdatePerceptions(params, goal, t, SenseRays(sensors, X_WB, obstacles), &state);
    const core::Expected<engine::NavigationStep> step =
        engine::SolveNavigationStep(params, goal, X_WB, t, &state);
    r.time = t;
    if (!step) {
      r.trapped = true;
      break;
    }
    if (step->mode == engine::NavigationMode::kArrived) {
      r.arrived = true;
      break;
    }
    const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
    const double dx = (c * step->twist.vx - s * step->twist.vy) * dt;
    const double dy = (s * step->twist.vx + c * step->twist.vy) * dt;
    X_WB.x += dx;
    X_WB.y += dy;
    X_WB.yaw = core::WrapAngle(X_WB.yaw + step->twist.wz * dt);
    r.path_length += std::hypot(dx, dy);
    const Polygon fp = Footprint(X_WB);
    for (const Polygon& o : ObstaclesAt(world, t + dt)) {
      const double d = PolygonDistance(fp, o);
      r.min_clearance = std::min(r.min_clearance, d);
      if (d <= 0) {
        ++r.collisions;
        break;
      }
    }
    if (k % 10 == 0) r.trajectory.push_back(X_WB);
  }
  r.plans = state.plans;
  r.final_pose = X_WB;
  return r;
}

/// Navigator parameters with the given avoidance method, otherwise the defaults.
inline engine::NavigatorParams MakeNavParams(engine::AvoidanceMethod method) {
  engine::NavigatorParams p;
  p.field.method = method;
  return p;
}

/// Arena walls: a closed rectangle [x0, x1] × [y0, y1] of 0.1 m thick walls.
inline void AddArena(double x0, double x1, double y0, double y1, std::vector<Polygon>* out) {
  out->push_back(MakeBox((x0 + x1) / 2, y0, x1 - x0 + 0.1, 0.1));
  out->push_back(MakeBox((x0 + x1) / 2, y1, x1 - x0 + 0.1, 0.1));
  out->push_back(MakeBox(x0, (y0 + y1) / 2, 0.1, y1 - y0 + 0.1));
  out->push_back(MakeBox(x1, (y0 + y1) / 2, 0.1, y1 - y0 + 0.1));
}

/// U-shaped trap opening towards the start, the goal behind it (seed figures 4.2 and 7.10):
/// inner width × depth [m], walls 0.1 m thick, bottom at x = 3.3.
inline NavWorld MakeUTrapWorld(double inner_width = 1.2, double depth = 0.8,
                               const std::string& name = "u_trap") {
  NavWorld w;
  w.name = name;
  w.start = {0, 0.05, 0};
  w.goal = {6.5, 0, 0};
  const double half = inner_width / 2 + 0.05;
  w.obstacles = {MakeBox(3.3, 0, 0.1, 2 * half + 0.1), MakeBox(3.3 - depth / 2, half, depth, 0.1),
                 MakeBox(3.3 - depth / 2, -half, depth, 0.1)};
  AddArena(-1.5, 8, -3.5, 3.5, &w.obstacles);
  return w;
}

/// A deep U the robot fits into (1.5 × 1.2 m inside): only the global fallback gets out.
inline NavWorld MakeDeepUTrapWorld() { return MakeUTrapWorld(1.5, 1.2, "deep_u_trap"); }

/// A concave obstacle: a V of two long boxes opening towards the start, turned by 20°.
inline NavWorld MakeConcaveWorld() {
  NavWorld w;
  w.name = "concave";
  w.start = {0, -0.2, 0};
  w.goal = {6.0, 0.3, 0};
  const double a = 0.7;  // half opening angle [rad]
  w.obstacles = {MakeBox(3.0 - 0.8 * std::cos(a), 0.8 * std::sin(a), 1.8, 0.12, -a + 0.35),
                 MakeBox(3.0 - 0.8 * std::cos(a), -0.8 * std::sin(a), 1.8, 0.12, a + 0.35)};
  AddArena(-1.5, 8, -3.5, 3.5, &w.obstacles);
  return w;
}

/// A wall of boxes across the arena with two narrow passages, 1.1 m (y ∈ [-1.6, -0.5]) and
/// 1.0 m (y ∈ [1.1, 2.1]) wide (robot disc with margin: 0.77 m), neither on the straight line.
inline NavWorld MakeNarrowPassageWorld() {
  NavWorld w;
  w.name = "narrow_passage";
  w.start = {0, 0, 0};
  w.goal = {6, 0, 0};
  w.obstacles = {MakeBox(3, -2.55, 0.4, 1.9), MakeBox(3, 0.3, 0.4, 1.6), MakeBox(3, 2.8, 0.4, 1.4)};
  AddArena(-1.5, 8, -3.5, 3.5, &w.obstacles);
  return w;
}

/// A fixed cluttered field of boxes.
inline NavWorld MakeClutterWorld() {
  NavWorld w;
  w.name = "clutter";
  w.start = {0, 0, 0};
  w.goal = {7, 0.5, 0};
  w.obstacles = {MakeBox(1.8, 0.1, 0.5, 0.5, 0.3), MakeBox(2.6, -1.4, 0.6, 0.4),
                 MakeBox(2.9, 1.3, 0.4, 0.7, 0.5), MakeBox(3.8, -0.2, 0.5, 0.6, -0.2),
                 MakeBox(4.6, 1.6, 0.6, 0.5),      MakeBox(4.9, -1.5, 0.4, 0.4, 0.7),
                 MakeBox(5.6, 0.4, 0.5, 0.5, 0.1), MakeBox(1.0, -1.9, 0.4, 0.4),
                 MakeBox(6.2, -0.9, 0.4, 0.6)};
  AddArena(-1.5, 8.5, -3.5, 3.5, &w.obstacles);
  return w;
}

/// A box crossing the straight line back and forth at 0.3 m/s.
inline NavWorld MakeMovingObstacleWorld() {
  NavWorld w;
  w.name = "moving_obstacle";
  w.start = {0, 0, 0};
  w.goal = {6, 0, 0};
  MovingBox m;
  m.a = {3.0, -2.5};
  m.b = {3.0, 2.5};
  m.size = {0.5, 0.5};
  m.speed = 0.3;
  m.phase = 0.2;
  w.moving = {m};
  AddArena(-1.5, 8, -3.5, 3.5, &w.obstacles);
  return w;
}

inline std::vector<NavWorld> MakeScenarioWorlds() {
  return {MakeUTrapWorld(),         MakeDeepUTrapWorld(), MakeConcaveWorld(),
          MakeNarrowPassageWorld(), MakeClutterWorld(),   MakeMovingObstacleWorld()};
}

/// Seeded random cluttered world: 6–12 boxes of 0.2–0.9 m between start (0, 0) and goal (8, y)
/// in a walled arena; boxes never cover the start or goal.
inline NavWorld MakeRandomWorld(std::mt19937* rng, int index) {
  std::uniform_real_distribution<double> ux(1.2, 6.8), uy(-2.6, 2.6), us(0.2, 0.9),
      uyaw(0, core::kPi), ugoal(-1.5, 1.5);
  std::uniform_int_distribution<int> un(6, 12);
  NavWorld w;
  w.name = "random_" + std::to_string(index);
  w.start = {0, 0, 0};
  w.goal = {8, ugoal(*rng), 0};
  const int n = un(*rng);
  while (static_cast<int>(w.obstacles.size()) < n) {
    const Polygon box = MakeBox(ux(*rng), uy(*rng), us(*rng), us(*rng), uyaw(*rng));
    const Polygon start_fp = MakeBox(w.start.x, w.start.y, 0.9, 0.9);
    const Polygon goal_fp = MakeBox(w.goal.x, w.goal.y, 0.9, 0.9);
    if (ConvexOverlap(box, start_fp) || ConvexOverlap(box, goal_fp)) continue;
    w.obstacles.push_back(box);
  }
  AddArena(-1.5, 9.5, -3.5, 3.5, &w.obstacles);
  w.time_limit = 120;
  return w;
}

/// Ground truth: does a disc of `radius` [m] fit along some path from start to goal?
/// (8-connected search on a 0.05 m grid with exact polygon distances, independent of engine/.)
inline bool HasDiscPath(const NavWorld& world, double radius, double resolution = 0.05) {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const Polygon& p : world.obstacles) {
    for (const Eigen::Vector2d& v : p) {
      x0 = std::min(x0, v.x());
      y0 = std::min(y0, v.y());
      x1 = std::max(x1, v.x());
      y1 = std::max(y1, v.y());
    }
  }
  const int nx = static_cast<int>((x1 - x0) / resolution) + 1;
  const int ny = static_cast<int>((y1 - y0) / resolution) + 1;
  auto free = [&](int ix, int iy) {
    const Eigen::Vector2d p(x0 + (ix + 0.5) * resolution, y0 + (iy + 0.5) * resolution);
    for (const Polygon& poly : world.obstacles) {
      if (PointPolygonDistance(p, poly) < radius) return false;
    }
    return true;
  };
  auto cell = [&](double x, double y) {
    return Eigen::Vector2i(static_cast<int>((x - x0) / resolution),
                           static_cast<int>((y - y0) / resolution));
  };
  const Eigen::Vector2i s = cell(world.start.x, world.start.y),
                        g = cell(world.goal.x, world.goal.y);
  std::vector<signed char> state(static_cast<size_t>(nx) * ny,
                                 -1);  // -1 unknown, 0 blocked, 1 seen
  std::queue<Eigen::Vector2i> open;
  open.push(s);
  state[s.x() + nx * s.y()] = 1;
  while (!open.empty()) {
    const Eigen::Vector2i c = open.front();
    open.pop();
    if ((c - g).cwiseAbs().maxCoeff() <= 1) return true;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const int jx = c.x() + dx, jy = c.y() + dy;
        if (jx < 0 || jy < 0 || jx >= nx || jy >= ny) continue;
        signed char& st = state[jx + nx * jy];
        if (st != -1) continue;
        st = free(jx, jy) ? 1 : 0;
        if (st == 1) open.push({jx, jy});
      }
    }
  }
  return false;
}

}  // namespace youbot::test
