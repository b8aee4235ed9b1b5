#pragma once
#include <optional>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "youbot/core/error.hpp"

namespace youbot::perception {

/// Which polygon approximates the top surface (seed 6.4, erratum 12).
enum class HullKind {
  kAuto,     ///< convex, unless the surface is clearly not convex (the area its points occupy
             ///< and the concave hull's both below concavity_ratio × the convex hull's)
  kConvex,   ///< PCL ConvexHull (2-D)
  kConcave,  ///< PCL ConcaveHull (2-D, alpha shape)
};

/// Tuning of the placing algorithm (seed 6.4).
struct PlaceParams {
  HullKind hull = HullKind::kAuto;
  double concave_alpha = 0.05;     ///< alpha of the concave hull [m] (≈ 2–3 × point spacing)
  double concavity_ratio = 0.92;   ///< kAuto: concave when area_concave < ratio · area_convex
  double occupancy_cell = 0.025;   ///< kAuto: cells of the occupied-area test [m]
  double hull_grid = 0.02;         ///< top points thinned to one per cell of this for the hulls [m]
  double hull_simplify = 0.003;    ///< Douglas–Peucker tolerance of the hull [m]
  double plane_distance = 0.006;   ///< RANSAC inlier distance of the top plane [m]
  double max_surface_tilt = 0.17;  ///< top plane normal within this of +z [rad]
  int min_surface_points = 30;     ///< fewer inliers is no surface
  int ransac_iterations = 200;     ///< per plane
  int ransac_points = 1000;        ///< RANSAC on an even subsample of this many points
  int max_planes = 3;              ///< horizontal planes peeled off before the highest is taken
  double object_grid = 0.01;       ///< object points are thinned to one per cell of this [m]
  int rotation_samples = 72;       ///< θ_max: rotations tried over 2π
  int translation_trials = 200;    ///< K_max: random directions of the hill climb at most …
  int climb_patience = 24;         ///< … it stops after this many directions in a row fail
  double translation_step = 0.005;  ///< ε of the hill climb [m]
  double edge_margin = 0.01;        ///< every object point at least this far inside the hull [m]
  double release_height = 0.005;    ///< object bottom this far above the surface at release [m]
  unsigned seed = 42;               ///< hill-climb directions
};

/// Result: where the grasped object goes and where the gripper opens.
struct PlacingPose {
  Eigen::Isometry3d X_WO;   ///< object frame at release (O at grasp: the object cloud's
                            ///< centroid, axes of W)
  Eigen::Isometry3d X_WE;   ///< TCP (gripper) pose at release
  Eigen::Isometry3d X_WWp;  ///< the rigid motion applied to the object (rotation about z
                            ///< + translation): X_WE = X_WWp · X_WE_grasp
  double theta = 0;         ///< θ_T [rad]
  Eigen::Vector2d p_WT = Eigen::Vector2d::Zero();  ///< object centroid on the surface, W [m]
  double surface_height = 0;                       ///< z_T of the top plane [m]
  double inside_fraction = 0;  ///< share of object points inside the hull (1 when returned)
  double clearance = 0;        ///< smallest distance from an object point to the hull edge [m]
  bool concave = false;        ///< the concave hull was used
  std::vector<Eigen::Vector2d> hull;  ///< the surface polygon in W (x, y) [m]
};

/// Top surface of a support from its cloud: the highest near-horizontal plane found by RANSAC
/// (PCL SACSegmentation, perpendicular-plane model). @returns its inlier points (3×M, in W) and
/// its height, or kNoPathFound when no horizontal plane has min_surface_points.
struct TopSurface {
  Eigen::Matrix3Xd points;
  double height = 0;  ///< [m]
};
core::Expected<TopSurface> SolveTopSurface(const PlaceParams& params,
                                           const Eigen::Matrix3Xd& p_WSupport);

/// 2-D hull (x, y) of points (their z ignored), counter-clockwise. concave = alpha shape [m];
/// simplify > 0: Douglas–Peucker with this tolerance [m] (PCL approximatePolygon2D).
std::vector<Eigen::Vector2d> CalcHull2d(const Eigen::Matrix3Xd& p_W, bool concave, double alpha,
                                        double simplify = 0);

/// Ray-casting point-in-polygon test (seed 6.4, insidePolygon).
bool IsInsidePolygon(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& polygon);

/// Placing pose of a grasped object on a support (seed 6.4 with erratum 12): top surface by
/// plane segmentation, hull, rotation sampling around the centroids, then a random-direction
/// hill climb of the translation; the score is the number of object points inside the hull,
/// then their clearance from its edge. The object's bottom (lowest point) lands
/// release_height above the surface.
/// @param p_WObject the grasped object's cloud, seen before the pick (3×N, W) [m].
/// @param X_WE_grasp TCP pose with which it was grasped.
/// @param p_WSupport the release object's cloud (3×M, W) [m].
/// @returns kInvalidArgument for empty or non-finite input; kNoPathFound (condition
///          "no_top_surface") without a horizontal top, ("object_larger_than_surface") when the
///          object's footprint cannot lie fully inside the surface with edge_margin.
core::Expected<PlacingPose> SolvePlacingPose(const PlaceParams& params,
                                             const Eigen::Matrix3Xd& p_WObject,
                                             const Eigen::Isometry3d& X_WE_grasp,
                                             const Eigen::Matrix3Xd& p_WSupport);

/// A placing pose with the tool tilted about its closing axis, from a vertical one (a vertical
/// tool's TCP cannot rise above about 0.22 m, youbot-reference.md joint 4; tilted by 0.25 rad it
/// reaches 0.26 m, by 0.45 rad 0.29 m). The arm's plane then holds the tilted approach, so the
/// object is first turned about the vertical through its centre until the tilt points along
/// `toward` (horizontal, from the robot over the surface); then tilted by `tilt` about a line
/// through its centre parallel to the closing axis, and raised so that its lowest point is
/// release_height above the surface. Let go there, it lands on that point and falls back flat.
/// A tilt above 1.2 rad (π/2: the tool horizontal) lays the object on a side instead, which
/// must be flat (a box's face, not a can's side) and lie inside the hull.
struct TiltedPlacing {
  Eigen::Isometry3d X_WE;   ///< TCP at release
  Eigen::Isometry3d X_WO;   ///< object frame at release (tilted)
  double yaw = 0;           ///< the turn about the vertical [rad]
  double clearance = 0;     ///< the turned (flat) footprint's distance from the hull edge [m]
  double tip_margin = 0;    ///< how far the centroid lies on the bottom face's side of the
                            ///< lowest point, horizontally [m] (0 when laid on a side)
};
/// @param placing a vertical-tool placing pose of SolvePlacingPose (its hull and X_WWp)
/// @param p_WObject as given to SolvePlacingPose
/// @returns nullopt when the grasp is not vertical, the footprint it lands on comes closer than
///          edge_margin to the hull's edge, the object would topple (tip_margin below
///          min_tip_margin) [m], or, laid, the side it is laid on is not flat.
std::optional<TiltedPlacing> CalcTiltedPlacing(const PlaceParams& params,
                                               const PlacingPose& placing,
                                               const Eigen::Matrix3Xd& p_WObject,
                                               const Eigen::Vector2d& toward, double tilt,
                                               double min_tip_margin = 0.004);

/// A placing pose for a grasp whose approach is not vertical (a side or inclined grasp): the
/// arm's plane holds the approach, so the stand must lie on the side the approach comes from.
/// SolvePlacingPose turns the object only to fit the hull; this turns it further about the
/// vertical through its centre until the approach, horizontally, points along `toward`
/// (horizontal, from the robot over the surface). Heights are kept.
/// @returns nullopt for a vertical approach, or when the turned footprint comes closer than
///          edge_margin to the hull's edge.
std::optional<TiltedPlacing> CalcTurnedPlacing(const PlaceParams& params, const PlacingPose& placing,
                                               const Eigen::Matrix3Xd& p_WObject,
                                               const Eigen::Vector2d& toward);

}  // namespace youbot::perception
