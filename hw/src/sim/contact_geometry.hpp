#pragma once
// Private to hw/src/sim: the narrow phase of the simulation's contact model.
//
// Why not FCL or Simbody: Simbody 3.7 silently skips brick–brick/brick–sphere pairs, and FCL's
// GJK/EPA pairs return one contact point, which lets a resting cylinder or prism rock. Each
// shape here has an exact (box, sphere, cylinder) or conservative (prism) signed distance and a
// set of surface samples; a contact is a sample of one shape inside the other (or a sphere's
// centre closer than its radius). That gives multi-point manifolds for resting contact and is
// deterministic and cheap for the few primitives of a scene.

#include <Eigen/Geometry>
#include <vector>

#include "youbot/core/scene.hpp"

namespace youbot::hw::internal {

/// One convex primitive fixed in a body.
struct ContactShape {
  core::ShapeKind kind = core::ShapeKind::kBox;            ///< never kCompound
  Eigen::Vector3d half = Eigen::Vector3d::Zero();          ///< box/prism half extents [m]
  double radius = 0;                                       ///< sphere/cylinder [m]
  double half_length = 0;                                  ///< cylinder [m]
  Eigen::Isometry3d X_BS = Eigen::Isometry3d::Identity();  ///< shape S in its body B
  std::vector<Eigen::Vector3d> samples_S;  ///< surface points in S (empty for a sphere)
  double bound_radius = 0;                 ///< bounding sphere about S's origin [m]
};

/// A shape from a scene part (samples spaced at most `spacing` [m] along each face).
ContactShape MakeContactShape(const core::ShapePart& part, double spacing = 0.015);

/// A box shape of full extents `size` at X_BS.
ContactShape MakeBoxShape(const Eigen::Vector3d& size, const Eigen::Isometry3d& X_BS,
                          double spacing = 0.015);

/// Signed distance [m] of p_S to the shape (< 0 inside) and its outward normal n_S.
/// Exact for box, sphere, cylinder; for the prism exact inside, a lower bound outside.
double CalcSignedDistance(const ContactShape& shape, const Eigen::Vector3d& p_S,
                          Eigen::Vector3d* n_S);

/// One contact: point p_W, unit normal n_W along which the first shape (A) must move to
/// separate, penetration depth [m] ≥ 0.
struct ContactPoint {
  Eigen::Vector3d p_W;
  Eigen::Vector3d n_W;
  double depth = 0;
};

/// Appends the contacts of A (at X_WA) against B (at X_WB): samples of A inside B, samples of
/// B inside A, sphere centres. Pair culling by bounding spheres is the caller's job.
void CalcContacts(const ContactShape& a, const Eigen::Isometry3d& X_WA, const ContactShape& b,
                  const Eigen::Isometry3d& X_WB, std::vector<ContactPoint>* out);

/// Appends the contacts of A against the floor half-space z ≤ 0 (normal +z).
void CalcFloorContacts(const ContactShape& a, const Eigen::Isometry3d& X_WA,
                       std::vector<ContactPoint>* out);

}  // namespace youbot::hw::internal
