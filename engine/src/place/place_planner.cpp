#include "youbot/perception/place/place_planner.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/Vertices.h>
#include <pcl/common/eigen.h>
#include <pcl/geometry/polygon_operations.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <pcl/surface/concave_hull.h>
#include <pcl/surface/convex_hull.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <unordered_set>

namespace youbot::perception {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using Polygon = std::vector<Vector2d>;

constexpr double kPi = 3.14159265358979323846;
constexpr double kLaidTilt = 1.2;  // CalcTiltedPlacing: beyond this the object is laid on a side

double SignedArea(const Polygon& p) {
  double a = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const Vector2d& u = p[i];
    const Vector2d& v = p[(i + 1) % p.size()];
    a += u.x() * v.y() - v.x() * u.y();
  }
  return 0.5 * a;
}

double PointSegmentDistance(const Vector2d& p, const Vector2d& a, const Vector2d& b) {
  const Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Signed distance to the polygon boundary: positive inside [m].
double SignedDistance(const Vector2d& p, const Polygon& poly) {
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < poly.size(); ++i) {
    d = std::min(d, PointSegmentDistance(p, poly[i], poly[(i + 1) % poly.size()]));
  }
  return IsInsidePolygon(p, poly) ? d : -d;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const Eigen::Matrix3Xd& p, bool flatten) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(p.cols());
  for (int i = 0; i < p.cols(); ++i) {
    cloud->push_back(pcl::PointXYZ(static_cast<float>(p(0, i)), static_cast<float>(p(1, i)),
                                   flatten ? 0.0f : static_cast<float>(p(2, i))));
  }
  return cloud;
}

// Object points in x, y, thinned to one per grid cell.
std::vector<Vector2d> ThinXy(const Eigen::Matrix3Xd& p, double cell) {
  std::unordered_set<long long> seen;
  std::vector<Vector2d> out;
  for (int i = 0; i < p.cols(); ++i) {
    const long long ix = static_cast<long long>(std::floor(p(0, i) / cell));
    const long long iy = static_cast<long long>(std::floor(p(1, i) / cell));
    // Unsigned arithmetic: shifting a negative index is undefined behaviour (UBSan).
    const auto key = static_cast<long long>((static_cast<unsigned long long>(ix) << 32) ^
                                            (static_cast<unsigned long long>(iy) & 0xffffffffu));
    if (seen.insert(key).second) out.emplace_back(p(0, i), p(1, i));
  }
  return out;
}

struct Score {
  int inside = 0;        // points at least edge_margin inside
  double clearance = 0;  // smallest signed distance of any point [m]
  double value() const { return inside + 0.4 * std::clamp(clearance, -1.0, 1.0); }
};

Score Evaluate(const std::vector<Vector2d>& q, double theta, const Vector2d& offset,
               const Polygon& hull, double margin) {
  const double c = std::cos(theta), s = std::sin(theta);
  Score score;
  score.clearance = std::numeric_limits<double>::infinity();
  for (const Vector2d& p : q) {
    const Vector2d r(c * p.x() - s * p.y() + offset.x(), s * p.x() + c * p.y() + offset.y());
    const double d = SignedDistance(r, hull);
    if (d >= margin) ++score.inside;
    score.clearance = std::min(score.clearance, d);
  }
  return score;
}

bool AllFinite(const Eigen::Matrix3Xd& p) { return p.allFinite(); }

}  // namespace

bool IsInsidePolygon(const Vector2d& p, const Polygon& polygon) {
  bool inside = false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Vector2d& a = polygon[i];
    const Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

std::vector<Vector2d> CalcHull2d(const Eigen::Matrix3Xd& p_W, bool concave, double alpha,
                                 double simplify) {
  const pcl::PointCloud<pcl::PointXYZ>::Ptr flat = ToPcl(p_W, true);
  pcl::PointCloud<pcl::PointXYZ> hull_points;
  std::vector<pcl::Vertices> polygons;
  if (concave) {
    pcl::ConcaveHull<pcl::PointXYZ> hull;
    hull.setInputCloud(flat);
    hull.setAlpha(alpha);
    hull.setDimension(2);
    hull.reconstruct(hull_points, polygons);
  } else {
    pcl::ConvexHull<pcl::PointXYZ> hull;
    hull.setInputCloud(flat);
    hull.setDimension(2);
    hull.reconstruct(hull_points, polygons);
  }
  Polygon best;
  for (const pcl::Vertices& v : polygons) {
    Polygon poly;
    for (std::uint32_t i : v.vertices) poly.emplace_back(hull_points[i].x, hull_points[i].y);
    if (std::abs(SignedArea(poly)) > std::abs(SignedArea(best))) best = std::move(poly);
  }
  if (simplify > 0 && best.size() > 4) {
    // Douglas–Peucker (PCL): noise and sampling put hundreds of vertices on straight edges.
    pcl::PointCloud<pcl::PointXYZ>::VectorType in, out;
    for (const Vector2d& v : best)
      in.emplace_back(static_cast<float>(v.x()), static_cast<float>(v.y()), 0.0f);
    pcl::approximatePolygon2D<pcl::PointXYZ>(in, out, static_cast<float>(simplify), false, true);
    if (out.size() >= 3) {
      Polygon simplified;
      for (const pcl::PointXYZ& v : out) simplified.emplace_back(v.x, v.y);
      best = std::move(simplified);
    }
  }
  if (SignedArea(best) < 0) std::reverse(best.begin(), best.end());
  return best;
}

core::Expected<TopSurface> SolveTopSurface(const PlaceParams& params,
                                           const Eigen::Matrix3Xd& p_WSupport) {
  if (p_WSupport.cols() < params.min_surface_points || !AllFinite(p_WSupport)) {
    return core::MakeError(
        core::ErrorCode::kInvalidArgument,
        "support cloud has " + std::to_string(p_WSupport.cols()) + " points or non-finite ones");
  }
  // RANSAC runs on an even subsample of at most ransac_points; a plane's points are then
  // collected from the whole cloud.
  const int stride = std::max<int>(1, static_cast<int>(p_WSupport.cols() / params.ransac_points));
  std::vector<int> rest_index;
  for (int i = 0; i < p_WSupport.cols(); i += stride) rest_index.push_back(i);
  Eigen::Matrix3Xd sub(3, static_cast<Eigen::Index>(rest_index.size()));
  for (size_t k = 0; k < rest_index.size(); ++k)
    sub.col(static_cast<Eigen::Index>(k)) = p_WSupport.col(rest_index[k]);
  pcl::PointCloud<pcl::PointXYZ>::Ptr rest = ToPcl(sub, false);
  pcl::SACSegmentation<pcl::PointXYZ> seg;  // deterministic seed (random = false)
  seg.setOptimizeCoefficients(true);
  seg.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setAxis(Eigen::Vector3f::UnitZ());
  seg.setEpsAngle(params.max_surface_tilt);
  seg.setDistanceThreshold(params.plane_distance);
  seg.setMaxIterations(params.ransac_iterations);
  // Peel horizontal planes off (top, then e.g. a shelf or the floor) and keep the highest.
  TopSurface best;
  bool found = false;
  const int stop_below =
      std::max(params.min_surface_points / stride, static_cast<int>(0.1 * rest->size()));
  for (int round = 0; round < params.max_planes && static_cast<int>(rest->size()) >= stop_below;
       ++round) {
    pcl::PointIndices inliers;
    pcl::ModelCoefficients coefficients;
    seg.setInputCloud(rest);
    seg.segment(inliers, coefficients);
    if (inliers.indices.size() < 3 || coefficients.values.size() != 4) break;
    const Vector3d n(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
    const double d = coefficients.values[3] / n.norm();
    const Vector3d u = n / n.norm();
    std::vector<int> members;
    for (int i = 0; i < p_WSupport.cols(); ++i) {
      if (std::abs(u.dot(p_WSupport.col(i)) + d) < params.plane_distance) members.push_back(i);
    }
    if (static_cast<int>(members.size()) < params.min_surface_points) break;
    Eigen::Matrix3Xd plane(3, static_cast<Eigen::Index>(members.size()));
    for (size_t k = 0; k < members.size(); ++k) {
      plane.col(static_cast<Eigen::Index>(k)) = p_WSupport.col(members[k]);
    }
    const double height = plane.row(2).mean();
    if (!found || height > best.height) {
      best.points = plane;
      best.height = height;
      found = true;
    }
    // Remove the inliers from the rest.
    std::vector<char> is_inlier(rest->size(), 0);
    for (int i : inliers.indices) is_inlier[i] = 1;
    pcl::PointCloud<pcl::PointXYZ>::Ptr next(new pcl::PointCloud<pcl::PointXYZ>);
    std::vector<int> next_index;
    for (size_t i = 0; i < rest->size(); ++i) {
      if (!is_inlier[i]) {
        next->push_back((*rest)[i]);
        next_index.push_back(rest_index[i]);
      }
    }
    rest = next;
    rest_index = std::move(next_index);
  }
  if (!found) {
    return core::MakeError(core::ErrorCode::kNoPathFound,
                           "the support has no horizontal top surface", core::Condition::kNoTopSurface);
  }
  return best;
}

core::Expected<PlacingPose> SolvePlacingPose(const PlaceParams& params,
                                             const Eigen::Matrix3Xd& p_WObject,
                                             const Eigen::Isometry3d& X_WE_grasp,
                                             const Eigen::Matrix3Xd& p_WSupport) {
  if (p_WObject.cols() < 3 || !AllFinite(p_WObject) || !X_WE_grasp.matrix().allFinite()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "object cloud has " + std::to_string(p_WObject.cols()) +
                               " points (need 3) or non-finite values");
  }
  core::Expected<TopSurface> top = SolveTopSurface(params, p_WSupport);
  if (!top) return tl::unexpected(top.error());

  PlacingPose out;
  out.surface_height = top->height;
  // Hulls of the top thinned to one point per hull_grid cell (a camera gives mm spacing).
  const std::vector<Vector2d> top_xy = ThinXy(top->points, params.hull_grid);
  Eigen::Matrix3Xd top_thin = Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(top_xy.size()));
  for (size_t k = 0; k < top_xy.size(); ++k)
    top_thin.col(static_cast<Eigen::Index>(k)).head<2>() = top_xy[k];
  const Polygon convex = CalcHull2d(top_thin, false, 0, params.hull_simplify);
  out.hull = convex;
  // kAuto: a cheap test first. The area of the cells (occupancy_cell) the top's points occupy,
  // against the convex hull's: a convex top fills its hull (edge cells even overfill it).
  bool maybe_concave = params.hull == HullKind::kConcave;
  if (params.hull == HullKind::kAuto) {
    const double cell = params.occupancy_cell;
    const double occupied = static_cast<double>(ThinXy(top->points, cell).size()) * cell * cell;
    maybe_concave = occupied < params.concavity_ratio * SignedArea(convex);
  }
  if (maybe_concave) {
    Polygon concave = CalcHull2d(top_thin, true, params.concave_alpha, params.hull_simplify);
    const bool use =
        params.hull == HullKind::kConcave ||
        (concave.size() >= 3 && SignedArea(concave) < params.concavity_ratio * SignedArea(convex));
    if (use && concave.size() >= 3) {
      out.hull = std::move(concave);
      out.concave = true;
    }
  }
  if (out.hull.size() < 3) {
    return core::MakeError(core::ErrorCode::kNoPathFound, "degenerate top surface",
                           "no_top_surface");
  }
  const double surface_area = SignedArea(out.hull);
  const double object_area = std::abs(SignedArea(CalcHull2d(p_WObject, false, 0, 0)));
  if (object_area > surface_area) {
    return core::MakeError(core::ErrorCode::kNoPathFound,
                           "object footprint " + std::to_string(object_area) +
                               " m² is larger than the surface " + std::to_string(surface_area) +
                               " m²",
                           core::Condition::kObjectLargerThanSurface);
  }

  // Centroids: p̂_G of the object's points, p̂_T of the top surface's points (6.5).
  const std::vector<Vector2d> thin = ThinXy(p_WObject, params.object_grid);
  Vector2d c_G = Vector2d::Zero();
  for (const Vector2d& p : thin) c_G += p;
  c_G /= static_cast<double>(thin.size());
  const Vector2d c_T = top->points.topRows<2>().rowwise().mean();
  std::vector<Vector2d> q;  // object points relative to their centroid
  q.reserve(thin.size());
  for (const Vector2d& p : thin) q.push_back(p - c_G);

  // Rotation sampling at centred translation (lines 1–8; erratum 12: f is computed), keeping
  // the best few rotations to climb from.
  struct Candidate {
    double theta;
    Vector2d t;
    Score score;
  };
  std::vector<Candidate> rotations;
  for (int k = 0; k < params.rotation_samples; ++k) {
    const double theta = 2 * kPi * k / params.rotation_samples;
    rotations.push_back(
        {theta, Vector2d::Zero(), Evaluate(q, theta, c_T, out.hull, params.edge_margin)});
  }
  std::stable_sort(rotations.begin(), rotations.end(), [](const Candidate& a, const Candidate& b) {
    return a.score.value() > b.score.value();
  });
  // Translation hill climb in random directions with step ε (lines 9–22).
  std::mt19937 rng(params.seed);
  std::uniform_real_distribution<double> angle(0, 2 * kPi);
  const int starts = std::min<int>(4, static_cast<int>(rotations.size()));
  Candidate best = rotations.front();
  const int n = static_cast<int>(q.size());
  for (int s = 0; s < starts; ++s) {
    Candidate c = rotations[s];
    int failures = 0;  // consecutive directions without improvement (erratum 12: stop then)
    for (int k = 0; k < params.translation_trials && failures < params.climb_patience; ++k) {
      const double a = angle(rng);
      const Vector2d d(std::cos(a), std::sin(a));
      bool improved = false;
      while (true) {
        const Vector2d t = c.t + params.translation_step * d;
        const Score f = Evaluate(q, c.theta, c_T + t, out.hull, params.edge_margin);
        if (f.value() <= c.score.value()) break;
        c.t = t;
        c.score = f;
        improved = true;
      }
      failures = improved ? 0 : failures + 1;
    }
    if (c.score.value() > best.score.value()) best = c;
  }
  out.theta = best.theta;
  out.inside_fraction = static_cast<double>(best.score.inside) / n;
  out.clearance = best.score.clearance;
  if (best.score.inside < n) {
    return core::MakeError(core::ErrorCode::kNoPathFound,
                           "the object does not fit on the surface: at best " +
                               std::to_string(best.score.inside) + " of " + std::to_string(n) +
                               " points lie " + std::to_string(params.edge_margin) +
                               " m inside its edge",
                           core::Condition::kObjectLargerThanSurface);
  }
  // The rigid motion of the object: rotation θ about z through (c_G, bottom), then onto
  // (c_T + t, surface + release height) (line 24, with the height made explicit).
  const double bottom = p_WObject.row(2).minCoeff();
  const Vector3d from(c_G.x(), c_G.y(), bottom);
  out.p_WT = c_T + best.t;
  const Vector3d to(out.p_WT.x(), out.p_WT.y(), top->height + params.release_height);
  out.X_WWp = Eigen::Isometry3d::Identity();
  out.X_WWp.linear() = Eigen::AngleAxisd(best.theta, Vector3d::UnitZ()).toRotationMatrix();
  out.X_WWp.translation() = to - out.X_WWp.linear() * from;
  Eigen::Isometry3d X_WO_grasp = Eigen::Isometry3d::Identity();
  X_WO_grasp.translation() = p_WObject.rowwise().mean();
  out.X_WO = out.X_WWp * X_WO_grasp;
  out.X_WE = out.X_WWp * X_WE_grasp;
  return out;
}

namespace {

// The object at release (placing.X_WWp · p_WObject) and the turn about the vertical through its
// centre of mass — taken as the middle of its extent: the camera sees the top of an object best,
// so the points' centroid lies too high — that sends the horizontal direction `from` onto
// `toward`.
struct Turn {
  Eigen::Matrix3Xd p_flat;
  Vector3d c;
  Eigen::Isometry3d T;
  double yaw = 0;  // wrapped [rad]
};
Turn CalcTurn(const PlacingPose& placing, const Eigen::Matrix3Xd& p_WObject, const Vector2d& from,
              const Vector2d& toward) {
  Turn t;
  t.p_flat = placing.X_WWp * p_WObject;
  t.c = 0.5 * (t.p_flat.rowwise().minCoeff() + t.p_flat.rowwise().maxCoeff());
  const double yaw = std::atan2(toward.y(), toward.x()) - std::atan2(from.y(), from.x());
  t.T = Eigen::Translation3d(t.c) * Eigen::AngleAxisd(yaw, Vector3d::UnitZ()) * Eigen::Translation3d(-t.c);
  t.yaw = std::atan2(std::sin(yaw), std::cos(yaw));
  return t;
}

// The smallest distance of the points (thinned to object_grid) inside the hull's edge [m].
double CalcHullClearance(const PlaceParams& params, const std::vector<Vector2d>& hull,
                         const Eigen::Matrix3Xd& p) {
  double d = std::numeric_limits<double>::infinity();
  for (const Vector2d& q : ThinXy(p, params.object_grid)) d = std::min(d, SignedDistance(q, hull));
  return d;
}

}  // namespace

std::optional<TiltedPlacing> CalcTiltedPlacing(const PlaceParams& params,
                                               const PlacingPose& placing,
                                               const Eigen::Matrix3Xd& p_WObject,
                                               const Eigen::Vector2d& toward, double tilt,
                                               double min_tip_margin) {
  const Eigen::Matrix3d& R_E = placing.X_WE.linear();
  if (p_WObject.cols() < 3 || R_E.col(2).z() > -1 + 1e-6 || toward.norm() < 1e-9 ||
      placing.hull.size() < 3) {
    return std::nullopt;
  }
  // Turn: x_G (where a tilt about y_G sends the approach) onto `toward`.
  const Turn turn = CalcTurn(placing, p_WObject, R_E.col(0).head<2>(), toward);
  const Eigen::Matrix3Xd& p_flat = turn.p_flat;
  const Vector3d& c = turn.c;
  Eigen::Isometry3d T = turn.T;
  TiltedPlacing out;
  out.yaw = turn.yaw;
  auto clearance = [&](const Eigen::Matrix3Xd& p) { return CalcHullClearance(params, placing.hull, p); };
  const bool laid = tilt > kLaidTilt;
  const Eigen::Matrix3Xd p_turned = T * p_flat;  // where it lands, flat again (not laid)
  if (!laid) {
    out.clearance = clearance(p_turned);
    if (out.clearance < params.edge_margin) return std::nullopt;
  }
  // Tilt about the line through c along the turned closing axis, then up to release height.
  const Vector3d closing = (T.linear() * R_E.col(1)).normalized();
  T = Eigen::Translation3d(c) * Eigen::AngleAxisd(tilt, closing) * Eigen::Translation3d(-c) * T;
  Eigen::Matrix3Xd p_tilted = T * p_flat;
  // Heights robustly: the 1 % quantile (a stray point below the object would fail the tests).
  auto low_quantile = [](const Eigen::Matrix3Xd& p) {
    std::vector<double> z(static_cast<std::size_t>(p.cols()));
    for (Eigen::Index i = 0; i < p.cols(); ++i) z[static_cast<std::size_t>(i)] = p(2, i);
    std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 100), z.end());
    return z[z.size() / 100];
  };
  const double bottom = low_quantile(p_tilted);
  const double raise = placing.surface_height + params.release_height - p_tilted.row(2).minCoeff();
  T.translation().z() += raise;
  p_tilted.row(2).array() += raise;
  if (laid) {
    // Laid on a side: that side must be flat, i.e. the points within 2 mm of the new bottom
    // cover at least 70 % of the object's extent both along the closing axis and across it (a
    // box's face does; a can's side is a 1.5 cm strip of its 3 cm: it would roll).
    out.clearance = clearance(p_tilted);
    if (out.clearance < params.edge_margin) return std::nullopt;
    const Vector3d across = closing.cross(Vector3d::UnitZ()).normalized();
    double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9}, blo[2] = {1e9, 1e9}, bhi[2] = {-1e9, -1e9};
    for (Eigen::Index i = 0; i < p_tilted.cols(); ++i) {
      const Vector3d p = p_tilted.col(i);
      const double u[2] = {p.dot(closing), p.dot(across)};
      const bool on_bottom = p.z() <= bottom + raise + 0.002;
      for (int k = 0; k < 2; ++k) {
        lo[k] = std::min(lo[k], u[k]), hi[k] = std::max(hi[k], u[k]);
        if (on_bottom) blo[k] = std::min(blo[k], u[k]), bhi[k] = std::max(bhi[k], u[k]);
      }
    }
    for (int k = 0; k < 2; ++k) {
      if (bhi[k] - blo[k] < 0.7 * (hi[k] - lo[k])) return std::nullopt;
    }
  } else {
    // Falls back flat when the centre of mass lies beyond the bottom edge that goes down
    // (opposite to where the tilted bottom face looks, n_b): w cos θ − h sin θ > 0 with w the
    // object's half-extent that way and h the centre's height, as for a prism. The extent is
    // taken over all heights: the camera rarely sees a side's foot.
    const Vector2d n_b = (T.linear() * -Vector3d::UnitZ()).head<2>();
    if (n_b.norm() < 1e-9) return std::nullopt;
    double w = 0;
    for (Eigen::Index i = 0; i < p_turned.cols(); ++i) {
      w = std::max(w, (c.head<2>() - p_turned.col(i).head<2>()).dot(n_b.normalized()));
    }
    const double h = c.z() - low_quantile(p_flat);
    out.tip_margin = w * std::cos(tilt) - h * std::sin(tilt);
    if (out.tip_margin < min_tip_margin) return std::nullopt;
    // … and does not tip over the far edge as it lands: what it gains falling back (its centre
    // drops from w sin θ + h cos θ to h about the near edge, and half the release height's
    // drop) stays under what tipping over the far edge takes (√(w_far² + h²) − h). A 6.5 cm can
    // released at 0.2 rad toppled in the simulation (gain 5.0 mm, barrier 3.7 mm); a 3 cm cube
    // at 0.28 rad does not (6.1 mm, 6.2 mm).
    double w_far = 0;
    for (Eigen::Index i = 0; i < p_turned.cols(); ++i) {
      w_far = std::max(w_far, (p_turned.col(i).head<2>() - c.head<2>()).dot(n_b.normalized()));
    }
    const double gain = w * std::sin(tilt) + h * std::cos(tilt) - h + 0.5 * params.release_height;
    if (gain > std::hypot(w_far, h) - h) return std::nullopt;
  }
  out.X_WE = T * placing.X_WE;
  out.X_WO = T * placing.X_WO;
  return out;
}

std::optional<TiltedPlacing> CalcTurnedPlacing(const PlaceParams& params, const PlacingPose& placing,
                                               const Eigen::Matrix3Xd& p_WObject,
                                               const Eigen::Vector2d& toward) {
  const Vector2d a = placing.X_WE.linear().col(2).head<2>();  // the approach, horizontally
  if (p_WObject.cols() < 3 || a.norm() < 1e-6 || toward.norm() < 1e-9 || placing.hull.size() < 3) {
    return std::nullopt;
  }
  const Turn turn = CalcTurn(placing, p_WObject, a, toward);
  TiltedPlacing out;
  out.yaw = turn.yaw;
  out.clearance = CalcHullClearance(params, placing.hull, turn.T * turn.p_flat);
  if (out.clearance < params.edge_margin) return std::nullopt;
  out.X_WE = turn.T * placing.X_WE;
  out.X_WO = turn.T * placing.X_WO;
  return out;
}

}  // namespace youbot::perception
