#pragma once
// An independent youBot arm chain for tests and benchmarks, typed in from the URDF joint origins of
// ../shared/docs/youbot-reference.md with Orocos KDL (no code shared with engine/).
#include <cmath>

#include <Eigen/Geometry>
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>

namespace youbot::test {

inline KDL::Frame UrdfOrigin(double x, double y, double z, double r, double p, double yaw) {
  return KDL::Frame(KDL::Rotation::RPY(r, p, yaw), KDL::Vector(x, y, z));
}

/// base_footprint → TCP (0.187 m from the joint-4 axis along arm_link_5's z). Joint variables
/// are the driver's q_u.
inline KDL::Chain MakeKdlYoubotChain() {
  const double deg = M_PI / 180.0;
  KDL::Chain c;
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(0, 0, 0.084, 0, 0, 0)));  // base_link
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(0.143, 0, 0.046, 0, 0, 0)));  // arm_link_0
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(0.024, 0, 0.096, 0, 0, 170 * deg)));
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ, -1)));  // arm_joint_1, axis -z
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(0.033, 0, 0.019, 0, -65 * deg, 0)));
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotY)));      // arm_joint_2
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(0, 0, 0.155, 0, 146 * deg, 0)));
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotY)));      // arm_joint_3
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(0, 0, 0.135, 0, -102.5 * deg, 0)));
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotY)));      // arm_joint_4
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(-0.002, 0, 0.130, 0, 0, 167.5 * deg)));
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ, -1)));  // arm_joint_5, axis -z
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), UrdfOrigin(0, 0, 0.057, 0, 0, 0)));  // TCP
  return c;
}

inline Eigen::Isometry3d ToEigen(const KDL::Frame& f) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = f.M(r, c);
    X.translation()[r] = f.p[r];
  }
  return X;
}

inline KDL::Frame ToKdl(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d& R = X.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    KDL::Vector(X.translation().x(), X.translation().y(), X.translation().z()));
}

}  // namespace youbot::test
