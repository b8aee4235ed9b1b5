#include "youbot/perception/grasp/grasp_selection.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "youbot/core/frames.hpp"
#include "youbot/engine/redundancy/redundancy_resolution.hpp"
#include "youbot/perception/cloud/point_index.hpp"

namespace youbot::perception {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

// The chassis (youbot-reference.md): 0.570 × 0.357 × 0.122 m, 0.015–0.137 m above the floor.
constexpr double kChassisLength = 0.570, kChassisWidth = 0.357;
constexpr double kChassisBottom = 0.015, kChassisTop = 0.137;

Cuboid SegmentBox(const Vector3d& a, const Vector3d& b, const Vector3d& side_hint, double width) {
  Cuboid c;
  Vector3d z = b - a;
  const double length = z.norm();
  z = length > 1e-9 ? Vector3d(z / length) : Vector3d(Vector3d::UnitZ());
  Vector3d y = side_hint - side_hint.dot(z) * z;
  if (y.norm() < 1e-6) y = z.unitOrthogonal();
  y.normalize();
  c.X_WK.linear().col(0) = y.cross(z);
  c.X_WK.linear().col(1) = y;
  c.X_WK.linear().col(2) = z;
  c.X_WK.translation() = 0.5 * (a + b);
  c.half = Vector3d(0.5 * width, 0.5 * width, 0.5 * length);
  return c;
}

double LowestZ(const Cuboid& c) {
  const Eigen::Matrix3d& R = c.X_WK.linear();
  return c.X_WK.translation().z() - std::abs(R(2, 0)) * c.half.x() -
         std::abs(R(2, 1)) * c.half.y() - std::abs(R(2, 2)) * c.half.z();
}

Cuboid Grow(Cuboid c, double margin) {
  c.half.array() += margin;
  return c;
}

struct Checker {
  const SelectionParams& params;
  const PointIndex& obstacles;
  const PointIndex& target;

  // Gripper cuboids (fingers + palm) against the obstacles and the floor.
  bool GripperFree(const GripperCuboids& g) const {
    for (const Cuboid* c : {&g.finger_pos, &g.finger_neg, &g.palm}) {
      if (LowestZ(*c) < params.floor_clearance) return false;
      if (obstacles.AnyInside(Grow(*c, params.obstacle_margin))) return false;
    }
    return true;
  }

  // Arm links, wrist and chassis against obstacles, floor and the target itself.
  bool RobotFree(const std::vector<Cuboid>& robot) const {
    // robot = [chassis, links…, fingers + palm (last three: checked by GripperFree)]
    for (std::size_t k = 0; k + 3 < robot.size(); ++k) {
      const Cuboid& c = robot[k];
      if (k > 0 && LowestZ(c) < params.floor_clearance) return false;
      if (obstacles.AnyInside(Grow(c, params.obstacle_margin))) return false;
      if (target.AnyInside(c)) return false;
    }
    return true;
  }
};

std::vector<double> Rho2Samples(const engine::Rho2Range& range, int n, double margin) {
  std::vector<double> out;
  const double lo = range.lo + margin, hi = range.hi - margin;
  if (hi < lo) return out;
  n = std::max(1, n);
  for (int k = 0; k < n; ++k) {
    const double rho2 = n == 1 ? 0.5 * (lo + hi) : lo + (hi - lo) * k / (n - 1);
    if (range.Contains(rho2)) out.push_back(rho2);
  }
  // Mid-range first: the arm is farthest from both the stretched and the folded singularity.
  const double mid = 0.5 * (lo + hi);
  std::stable_sort(out.begin(), out.end(), [mid](double x, double y) {
    return std::abs(x - mid) < std::abs(y - mid);
  });
  return out;
}

}  // namespace

std::vector<Cuboid> CalcRobotCuboids(const engine::ArmModel& model,
                                     const engine::WholeBodyConfiguration& configuration,
                                     const GripperParams& gripper, double opening,
                                     double link_width) {
  std::vector<Cuboid> out;
  const Isometry3d X_WB = core::ToIsometry(configuration.base);
  Cuboid chassis;
  chassis.X_WK = X_WB;
  chassis.X_WK.translation() = X_WB * Vector3d(0, 0, 0.5 * (kChassisBottom + kChassisTop));
  chassis.half = Vector3d(0.5 * kChassisLength, 0.5 * kChassisWidth,
                          0.5 * (kChassisTop - kChassisBottom));
  out.push_back(chassis);
  const std::array<Isometry3d, 7> X = engine::CalcLinkPoses(model, configuration.base,
                                                            configuration.q);
  const Isometry3d& X_WE = X[6];
  const Vector3d a = X_WE.linear().col(2);
  // Links 2, 3, 4 (joint 2 → 3 → 4 → 5) and the wrist (joint 5 → back of the palm).
  for (int k = 2; k <= 4; ++k) {
    out.push_back(SegmentBox(X[k].translation(), X[k + 1].translation(), X[k].linear().col(1),
                             link_width));
  }
  const Vector3d palm_back =
      X_WE.translation() + (gripper.finger_root() - gripper.palm_thickness) * a;
  out.push_back(SegmentBox(X[5].translation(), palm_back, X_WE.linear().col(1), link_width));
  const GripperCuboids g = MakeGripperCuboids(gripper, X_WE, opening);
  out.push_back(g.finger_pos);
  out.push_back(g.finger_neg);
  out.push_back(g.palm);
  return out;
}

core::Expected<std::vector<ScoredGrasp>> SelectGrasps(const engine::ArmModel& model,
                                                      const std::vector<GraspCandidate>& candidates,
                                                      const OrientedCloud& target,
                                                      const Eigen::Matrix3Xd& obstacles,
                                                      const SelectionParams& params) {
  if (candidates.empty()) {
    return core::MakeError(core::ErrorCode::kNoGraspFound,
                           "grasp generation found no candidate that fits the object",
                           "no_candidates");
  }
  if (target.empty()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "empty target cloud");
  }
  const PointIndex obstacle_index(obstacles, params.use_spatial_index);
  const PointIndex target_index(target.points, params.use_spatial_index);
  const Checker checker{params, obstacle_index, target_index};
  const Vector3d p_com = CalcCentroid(target.points);
  const Vector3d p_ecom = CalcBoundingBoxCentre(target.points);
  const GripperParams& g = params.gripper;
  engine::IkOptions ik;
  ik.limit_margin = params.limit_margin;

  // Object points on each pad (C_f1, C_f2 of 5.16: the pads' faces widened by ε towards the
  // object), {+y, −y}.
  auto pad_contacts = [&](const Isometry3d& X_WE, double opening) {
    std::array<int, 2> n{};
    for (int k = 0; k < 2; ++k) {
      const double sign = k == 0 ? 1.0 : -1.0;
      Cuboid pad;
      pad.X_WK = X_WE;
      pad.X_WK.translation() =
          X_WE * Vector3d(0, sign * (0.5 * opening - 0.5 * params.contact_epsilon), g.pad_centre());
      pad.half = Vector3d(0.5 * g.finger_width, 0.5 * params.contact_epsilon + 1e-4,
                          0.5 * g.finger_length);
      n[k] = target_index.CountInside(pad);
    }
    return n;
  };
  auto gripper_lowest = [&](const Isometry3d& X_WE, double opening) {
    const GripperCuboids cuboids = MakeGripperCuboids(g, X_WE, opening);
    return std::min({LowestZ(cuboids.finger_pos), LowestZ(cuboids.finger_neg), LowestZ(cuboids.palm)});
  };

  std::vector<ScoredGrasp> out;
  int gripper_blocked = 0, out_of_reach = 0, robot_blocked = 0;  // why candidates were dropped
  int raised = 0;  // feasible or not, raised off the floor or the support first
  for (GraspCandidate c : candidates) {
    Isometry3d X_WE = MakeGraspFrame(c.position, c.approach, c.closing);
    // Generation puts the pads' centre at the generating point; on an object lower than the
    // fingers (a 2.5 cm cube: the tips 3 cm ahead of the TCP) the fingers then reach into the
    // floor. Such a grasp is raised until they clear it, when both pads still hold at least
    // floor_lift_contact of the object points they held.
    const double lowest = gripper_lowest(X_WE, c.opening);
    const std::array<int, 2> before = pad_contacts(X_WE, c.opening);
    // Both pads still hold floor_lift_contact of what they held, and min_pad_points.
    auto holds = [&](const Isometry3d& X_up) {
      const std::array<int, 2> after = pad_contacts(X_up, c.opening);
      for (int k = 0; k < 2; ++k) {
        if (after[k] < params.min_pad_points || after[k] < params.floor_lift_contact * before[k]) {
          return false;
        }
      }
      return true;
    };
    auto pre = [&](const Isometry3d& X) {
      return Isometry3d(Eigen::Translation3d(-params.pregrasp_distance * c.approach) * X);
    };
    auto gripper_free = [&](const Isometry3d& X) {
      return checker.GripperFree(MakeGripperCuboids(g, X, c.opening)) &&
             checker.GripperFree(MakeGripperCuboids(g, pre(X), c.opening));
    };
    double lift = 0;
    if (lowest < params.floor_clearance) {
      const double needed = params.floor_clearance + params.floor_lift_clearance - lowest;
      if (needed <= params.max_floor_lift &&
          holds(Eigen::Translation3d(needed * Vector3d::UnitZ()) * X_WE)) {
        lift = needed;
      }
    }
    bool free = gripper_free(Eigen::Translation3d(lift * Vector3d::UnitZ()) * X_WE);
    // What the object stands on when it is not the floor (a shelf's board, a pedestal's top)
    // is in P_obst: a gripper that reaches into it is raised the same way, in steps, while the
    // pads hold (a lateral grasp of a cube on a board: the palm behind the fingers reaches
    // below the cube's bottom).
    // (Not a grasp the floor alone blocks and that could not be raised off it: as before.)
    const bool floor_refused = lowest < params.floor_clearance && lift == 0;
    for (double up = lift + params.support_lift_step;
         params.support_lift_step > 0 && !free && !floor_refused && up <= params.max_floor_lift + 1e-9;
         up += params.support_lift_step) {
      const Isometry3d X_up = Eigen::Translation3d(up * Vector3d::UnitZ()) * X_WE;
      if (!holds(X_up)) break;
      if (gripper_free(X_up)) {
        free = true;
        lift = up;
      }
    }
    if (!free) {
      ++gripper_blocked;
      continue;
    }
    if (lift > 0) {
      X_WE = Eigen::Translation3d(lift * Vector3d::UnitZ()) * X_WE;
      c.position = X_WE.translation();
      ++raised;
    }
    const Isometry3d X_WE_pre = pre(X_WE);
    engine::Redundancy redundancy;
    redundancy.rho1 = 0;
    redundancy.rho3 = 1;
    if (c.vertical) {
      // ρ4 aligned (seed 3.15): the arm plane points from the arm base to the grasp.
      redundancy.rho4 = params.align_rho4 ? engine::CalcRho4Aligned(model, params.X_WB_now, c.position)
                                          : params.X_WB_now.yaw;
    }
    const auto range = engine::CalcRho2Range(model, X_WE, redundancy, ik);
    if (!range) {
      ++out_of_reach;
      continue;
    }
    // The first collision-free ρ2 (mid-range first) whose joints keep limit_clearance off
    // their limits, else the collision-free one that keeps the most: a base that stops a cm
    // off its stand, or an arm that sags, asks a few hundredths of a radian more of a joint
    // at its limit than the plan did.
    bool feasible = false, solved = false;
    engine::WholeBodyConfiguration config;
    double best_clearance = -1, best_rho2 = 0;
    for (double rho2 : Rho2Samples(*range, params.rho2_samples, 0.01)) {
      redundancy.rho2 = rho2;
      const auto solution = engine::SolveWholeBodyIk(model, X_WE, redundancy, ik);
      if (!solution) continue;
      solved = true;
      if (!checker.RobotFree(
              CalcRobotCuboids(model, *solution, g, c.opening, params.link_width))) {
        continue;
      }
      const double clearance = std::min((solution->q - model.q_min).minCoeff(),
                                        (model.q_max - solution->q).minCoeff());
      if (clearance > best_clearance) {
        best_clearance = clearance;
        best_rho2 = rho2;
        config = *solution;
        feasible = true;
      }
      if (clearance >= params.limit_clearance) break;
    }
    if (feasible) redundancy.rho2 = best_rho2;
    if (!feasible) {
      ++(solved ? robot_blocked : out_of_reach);
      continue;
    }

    ScoredGrasp s;
    s.grasp = c;
    s.configuration = config;
    s.redundancy = redundancy;
    s.X_WE = X_WE;
    s.X_WE_pregrasp = X_WE_pre;
    const Vector3d p_pads = X_WE * Vector3d(0, 0, g.pad_centre());
    s.s_com = 1.0 / std::max(1e-3, (p_pads - p_com).norm());
    s.s_ecom = 1.0 / std::max(1e-3, (p_pads - p_ecom).norm());
    const std::array<int, 2> contact = pad_contacts(X_WE, c.opening);
    s.s_contact = contact[0] + contact[1];
    core::WholeBodyVector dq;
    dq << config.base.x - params.X_WB_now.x, config.base.y - params.X_WB_now.y,
        core::WrapAngle(config.base.yaw - params.X_WB_now.yaw), config.q - params.q_now;
    s.s_rm = 1.0 / std::max(1e-6, dq.norm());
    s.w = c.vertical ? params.vertical_weight : 1.0;
    s.score = s.w * s.s_contact * s.s_ecom;
    out.push_back(s);
  }
  if (out.empty()) {
    return core::MakeError(core::ErrorCode::kNoGraspFound,
                           std::to_string(candidates.size()) +
                               " grasp candidates, none reachable without collision (" +
                               std::to_string(gripper_blocked) +
                               " with the gripper on the floor or an obstacle, " +
                               std::to_string(out_of_reach) + " out of the arm's reach, " +
                               std::to_string(robot_blocked) +
                               " with the arm or chassis on the floor, an obstacle or the object; " +
                               std::to_string(raised) + " of them raised off the floor or their support first)",
                           "infeasible");
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const ScoredGrasp& x, const ScoredGrasp& y) { return x.score > y.score; });
  // The best few get the redundancy resolution of seed 3.1 (ρ2 by gradient ascent on the
  // manipulability with the joint-limit penalty) in place of the coarse scan's ρ2, when the
  // resulting configuration is collision-free too.
  engine::RedundancyParams rp;
  rp.ik = ik;
  for (int k = 0; k < std::min<int>(params.refine_top, static_cast<int>(out.size())); ++k) {
    ScoredGrasp& s = out[k];
    const auto rho2 = engine::SolveRho2ByAscent(model, s.X_WE, s.redundancy, rp);
    if (!rho2) continue;
    engine::Redundancy r = s.redundancy;
    r.rho2 = *rho2;
    const auto solution = engine::SolveWholeBodyIk(model, s.X_WE, r, ik);
    if (!solution || !checker.RobotFree(CalcRobotCuboids(model, *solution, g, s.grasp.opening,
                                                         params.link_width))) {
      continue;
    }
    s.redundancy = r;
    s.configuration = *solution;
  }
  return out;
}

}  // namespace youbot::perception
