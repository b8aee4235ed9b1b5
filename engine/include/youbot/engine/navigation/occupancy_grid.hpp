#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "youbot/core/error.hpp"

namespace youbot::engine {

/// Short-term 2-D occupancy grid in W built from remembered perceptions, already inflated by the
/// robot disc: a cell is kBlocked when the robot centred there would come closer than
/// `hard_radius` to a point, kNear when closer than `soft_radius` (allowed, at a cost).
struct OccupancyGrid {
  enum Cell : std::uint8_t { kFree = 0, kNear = 1, kBlocked = 2 };
  Eigen::Vector2d origin =
      Eigen::Vector2d::Zero();  ///< W position of the corner of cell (0, 0) [m]
  double resolution = 0.05;     ///< cell side [m]
  double near_cost = 4.0;       ///< path cost factor of a kNear cell
  int nx = 0, ny = 0;
  std::vector<std::uint8_t> cells;  ///< row-major, index ix + nx·iy

  bool Contains(int ix, int iy) const { return ix >= 0 && iy >= 0 && ix < nx && iy < ny; }
  std::uint8_t at(int ix, int iy) const { return cells[static_cast<size_t>(ix + nx * iy)]; }
  /// Cell holding p_W (may be outside the grid).
  Eigen::Vector2i CellOf(const Eigen::Vector2d& p_W) const;
  /// W position of the centre of a cell [m].
  Eigen::Vector2d CentreOf(int ix, int iy) const;
};

struct OccupancyGridParams {
  double resolution = 0.05;    ///< [m]
  double hard_radius = 0.386;  ///< robot radius + safety margin [m]
  double soft_radius = 0.50;   ///< cells closer than this to a point are kNear [m]
  double near_cost = 4.0;      ///< path cost factor of a kNear cell (1 = no penalty)
  double border = 2.0;         ///< the grid spans start, goal and points plus this border [m]
  int max_cells = 250000;      ///< cap on nx·ny (resolution is coarsened to fit)
};

/// Grid covering p_WStart, p_WGoal and the points (2×N in W [m]), inflated as described above.
OccupancyGrid MakeOccupancyGrid(const OccupancyGridParams& params,
                                const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                                const Eigen::Vector2d& p_WStart, const Eigen::Vector2d& p_WGoal);

/// A* (8-connected, octile heuristic) from p_WStart to p_WGoal through non-blocked cells, then
/// shortened by line-of-sight over free cells. The start cell may be blocked (the robot is
/// allowed to leave it). @returns the waypoints in W [m], start first and p_WGoal last;
/// kNoPathFound when the goal is blocked or enclosed.
core::Expected<std::vector<Eigen::Vector2d>> SolveGridPath(const OccupancyGrid& grid,
                                                           const Eigen::Vector2d& p_WStart,
                                                           const Eigen::Vector2d& p_WGoal);

/// True when the straight segment a→b [m, in W] crosses only cells whose state is ≤ worst.
bool IsSegmentClear(const OccupancyGrid& grid, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                    std::uint8_t worst = OccupancyGrid::kFree);

}  // namespace youbot::engine
