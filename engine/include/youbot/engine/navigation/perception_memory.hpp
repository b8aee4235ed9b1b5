#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "youbot/core/types.hpp"

namespace youbot::engine {

/// How long and how densely obstacle perceptions are remembered (seed end of 4.2: each
/// perception gets a time-to-live so that moving obstacles leave the memory).
struct PerceptionMemoryParams {
  double cell_size =
      0.03;  ///< one remembered point per cell of this side: newer replaces older [m]
  double reactive_ttl = 3.0;  ///< perceptions older than this no longer act on the field [s]
  double map_ttl = 30.0;      ///< older than this they leave the memory and the occupancy grid [s]
  bool clear_rays = true;     ///< a ray that passes through a remembered cell before its hit
                              ///< erases it (the obstacle moved away)
};

/// One remembered obstacle point.
struct RememberedPoint {
  Eigen::Vector2d p_W = Eigen::Vector2d::Zero();  ///< position in W [m]
  double time = 0;                                ///< when it was last seen [s]
};

/// The perception set S_o with time stamps, hashed by cell. Data half (mutable, per robot).
struct PerceptionMemory {
  std::vector<RememberedPoint> points;
  std::unordered_map<std::int64_t, int> cell_index;  ///< cell key → index into points
};

/// One proximity ray expressed in W.
struct RayPerception {
  Eigen::Vector2d p_WS = Eigen::Vector2d::Zero();  ///< sensor origin in W [m]
  Eigen::Vector2d u_W = Eigen::Vector2d::UnitX();  ///< unit direction in W
  double range = 0;                                ///< distance to the hit, or max range [m]
  bool hit = false;                                ///< false: nothing within range
};

/// A disc in W whose points are never remembered (the object to be grasped, seed 4.2).
struct ExclusionDisc {
  Eigen::Vector2d p_W = Eigen::Vector2d::Zero();  ///< centre in W [m]
  double radius = 0;                              ///< [m]
};

/// The proximity readings of the base (sensor origins and directions in B) as rays in W, for
/// base pose X_WB.
std::vector<RayPerception> ToRayPerceptions(const std::vector<core::ProximityReading>& readings,
                                            const core::Pose2d& X_WB);

/// Obstacle points on the floor plan from a depth camera's obstacle cloud (3×N in W [m]): the
/// (x, y) of the points between z_min and z_max, i.e. above the floor and below the height the
/// base cannot pass under [m].
Eigen::Matrix2Xd CalcObstaclePoints2d(const Eigen::Matrix3Xd& p_W, double z_min = 0.02,
                                      double z_max = 0.60);

/// Adds perceived points (2×N, in W [m]) seen at `time` [s]; points in `exclude` are skipped.
void RememberPoints(const PerceptionMemoryParams& params, double time,
                    const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                    const std::optional<ExclusionDisc>& exclude, PerceptionMemory* memory);

/// Adds the hits of proximity rays seen at `time` [s], and (params.clear_rays) erases remembered
/// points in the free part of every ray.
void RememberRays(const PerceptionMemoryParams& params, double time,
                  const std::vector<RayPerception>& rays,
                  const std::optional<ExclusionDisc>& exclude, PerceptionMemory* memory);

/// Drops the points older than params.map_ttl at `time` [s].
void ForgetExpired(const PerceptionMemoryParams& params, double time, PerceptionMemory* memory);

/// The remembered points seen at most `max_age` [s] before `time` [s], 2×N in W [m].
Eigen::Matrix2Xd CalcRecentPoints(const PerceptionMemory& memory, double time, double max_age);

}  // namespace youbot::engine
