#include "youbot/perception/grasp/gripper.hpp"

#include <cmath>

#include "youbot/core/error.hpp"

namespace youbot::perception {

bool Cuboid::Contains(const Eigen::Vector3d& p_W, double margin) const {
  const Eigen::Vector3d p_K = X_WK.linear().transpose() * (p_W - X_WK.translation());
  return std::abs(p_K.x()) < half.x() - margin && std::abs(p_K.y()) < half.y() - margin &&
         std::abs(p_K.z()) < half.z() - margin;
}

Eigen::Isometry3d MakeGraspFrame(const Eigen::Vector3d& p_G, const Eigen::Vector3d& a_G,
                                 const Eigen::Vector3d& s_G) {
  const Eigen::Vector3d z = a_G.normalized();
  Eigen::Vector3d y = s_G - s_G.dot(z) * z;
  YOUBOT_THROW_UNLESS(y.norm() > 1e-9);
  y.normalize();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = y.cross(z);
  X.linear().col(1) = y;
  X.linear().col(2) = z;
  X.translation() = p_G;
  return X;
}

GripperCuboids MakeGripperCuboids(const GripperParams& g, const Eigen::Isometry3d& X_WG,
                                  double opening, double inner_clearance) {
  GripperCuboids out;
  const double half_open = 0.5 * opening;
  const double thickness = g.finger_thickness - inner_clearance;
  auto finger = [&](double sign) {
    Cuboid c;
    c.X_WK = X_WG;
    c.X_WK.translation() =
        X_WG * Eigen::Vector3d(0, sign * (half_open + inner_clearance + 0.5 * thickness),
                               g.tip_ahead - 0.5 * g.finger_length);
    c.half = Eigen::Vector3d(0.5 * g.finger_width, 0.5 * thickness, 0.5 * g.finger_length);
    return c;
  };
  out.finger_pos = finger(1);
  out.finger_neg = finger(-1);
  out.palm.X_WK = X_WG;
  out.palm.X_WK.translation() = X_WG * Eigen::Vector3d(0, 0, g.finger_root() - 0.5 * g.palm_thickness);
  out.palm.half = Eigen::Vector3d(0.5 * g.palm_width, half_open + g.finger_thickness,
                                  0.5 * g.palm_thickness);
  return out;
}

Cuboid SweepBack(const Cuboid& finger, const Eigen::Vector3d& a_G, double length) {
  Cuboid c = finger;
  c.X_WK.translation() -= 0.5 * length * a_G.normalized();
  c.half.z() += 0.5 * length;
  return c;
}

}  // namespace youbot::perception
