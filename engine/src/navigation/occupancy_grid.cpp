#include "youbot/engine/navigation/occupancy_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace youbot::engine {

Eigen::Vector2i OccupancyGrid::CellOf(const Eigen::Vector2d& p_W) const {
  return {static_cast<int>(std::floor((p_W.x() - origin.x()) / resolution)),
          static_cast<int>(std::floor((p_W.y() - origin.y()) / resolution))};
}

Eigen::Vector2d OccupancyGrid::CentreOf(int ix, int iy) const {
  return origin + resolution * Eigen::Vector2d(ix + 0.5, iy + 0.5);
}

OccupancyGrid MakeOccupancyGrid(const OccupancyGridParams& params,
                                const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                                const Eigen::Vector2d& p_WStart, const Eigen::Vector2d& p_WGoal) {
  Eigen::Vector2d lo = p_WStart.cwiseMin(p_WGoal);
  Eigen::Vector2d hi = p_WStart.cwiseMax(p_WGoal);
  if (p_W.cols() > 0) {
    lo = lo.cwiseMin(p_W.rowwise().minCoeff());
    hi = hi.cwiseMax(p_W.rowwise().maxCoeff());
  }
  lo -= Eigen::Vector2d::Constant(params.border);
  hi += Eigen::Vector2d::Constant(params.border);
  OccupancyGrid grid;
  grid.resolution = params.resolution;
  grid.near_cost = params.near_cost;
  const Eigen::Vector2d extent = hi - lo;
  while ((extent.x() / grid.resolution + 1) * (extent.y() / grid.resolution + 1) >
         params.max_cells) {
    grid.resolution *= 1.25;
  }
  grid.origin = lo;
  grid.nx = static_cast<int>(std::ceil(extent.x() / grid.resolution));
  grid.ny = static_cast<int>(std::ceil(extent.y() / grid.resolution));
  grid.cells.assign(static_cast<size_t>(grid.nx) * grid.ny, OccupancyGrid::kFree);
  const int reach = static_cast<int>(std::ceil(params.soft_radius / grid.resolution)) + 1;
  const double hard2 = params.hard_radius * params.hard_radius;
  const double soft2 = params.soft_radius * params.soft_radius;
  for (int i = 0; i < p_W.cols(); ++i) {
    const Eigen::Vector2d p = p_W.col(i);
    const Eigen::Vector2i c = grid.CellOf(p);
    for (int iy = std::max(0, c.y() - reach); iy <= std::min(grid.ny - 1, c.y() + reach); ++iy) {
      for (int ix = std::max(0, c.x() - reach); ix <= std::min(grid.nx - 1, c.x() + reach); ++ix) {
        const double d2 = (grid.CentreOf(ix, iy) - p).squaredNorm();
        std::uint8_t& cell = grid.cells[static_cast<size_t>(ix + grid.nx * iy)];
        if (d2 < hard2) {
          cell = OccupancyGrid::kBlocked;
        } else if (d2 < soft2 && cell == OccupancyGrid::kFree) {
          cell = OccupancyGrid::kNear;
        }
      }
    }
  }
  return grid;
}

bool IsSegmentClear(const OccupancyGrid& grid, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                    std::uint8_t worst) {
  const double length = (b - a).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(length / (0.5 * grid.resolution))));
  for (int k = 0; k <= steps; ++k) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / steps);
    const Eigen::Vector2i c = grid.CellOf(p);
    if (!grid.Contains(c.x(), c.y())) continue;  // outside the grid: nothing perceived there
    if (grid.at(c.x(), c.y()) > worst) return false;
  }
  return true;
}

core::Expected<std::vector<Eigen::Vector2d>> SolveGridPath(const OccupancyGrid& grid,
                                                           const Eigen::Vector2d& p_WStart,
                                                           const Eigen::Vector2d& p_WGoal) {
  const Eigen::Vector2i s = grid.CellOf(p_WStart);
  const Eigen::Vector2i g = grid.CellOf(p_WGoal);
  if (!grid.Contains(s.x(), s.y()) || !grid.Contains(g.x(), g.y())) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "start or goal outside the grid");
  }
  if (grid.at(g.x(), g.y()) == OccupancyGrid::kBlocked) {
    return core::MakeError(core::ErrorCode::kNoPathFound,
                           "the goal is closer to a perceived obstacle than the robot radius",
                           core::Condition::kGoalBlocked);
  }
  const int n = grid.nx * grid.ny;
  const int start = s.x() + grid.nx * s.y();
  const int goal = g.x() + grid.nx * g.y();
  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  auto heuristic = [&](int i) {
    const double dx = std::abs(i % grid.nx - g.x());
    const double dy = std::abs(i / grid.nx - g.y());
    return grid.resolution * (std::max(dx, dy) + (std::sqrt(2.0) - 1) * std::min(dx, dy));
  };
  cost[start] = 0;
  open.push({heuristic(start), start});
  // While the robot still stands in blocked cells next to the start it may move through them.
  auto passable = [&](int i, int from) {
    const std::uint8_t c = grid.cells[static_cast<size_t>(i)];
    if (c != OccupancyGrid::kBlocked) return true;
    return grid.cells[static_cast<size_t>(from)] == OccupancyGrid::kBlocked &&
           (grid.CentreOf(i % grid.nx, i / grid.nx) - p_WStart).norm() < 0.5;
  };
  const double near_cost = grid.near_cost;
  while (!open.empty()) {
    const int i = open.top().second;
    open.pop();
    if (closed[i]) continue;
    closed[i] = 1;
    if (i == goal) break;
    const int ix = i % grid.nx, iy = i / grid.nx;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const int jx = ix + dx, jy = iy + dy;
        if (!grid.Contains(jx, jy)) continue;
        const int j = jx + grid.nx * jy;
        if (closed[j] || !passable(j, i)) continue;
        const double step =
            grid.resolution * ((dx != 0 && dy != 0) ? std::sqrt(2.0) : 1.0) *
            (grid.cells[static_cast<size_t>(j)] == OccupancyGrid::kFree ? 1.0 : near_cost);
        if (cost[i] + step < cost[j]) {
          cost[j] = cost[i] + step;
          parent[j] = i;
          open.push({cost[j] + heuristic(j), j});
        }
      }
    }
  }
  if (!closed[goal]) {
    return core::MakeError(core::ErrorCode::kNoPathFound,
                           "no collision-free path to the goal on the occupancy grid",
                           "goal_enclosed");
  }
  std::vector<Eigen::Vector2d> cells_path;
  for (int i = goal; i != -1; i = parent[i])
    cells_path.push_back(grid.CentreOf(i % grid.nx, i / grid.nx));
  std::reverse(cells_path.begin(), cells_path.end());
  cells_path.front() = p_WStart;
  cells_path.back() = p_WGoal;
  // Line-of-sight shortening over cells no worse than those the A* path itself crossed.
  std::vector<Eigen::Vector2d> path{cells_path.front()};
  size_t k = 0;
  while (k + 1 < cells_path.size()) {
    size_t far = k + 1;
    while (far + 1 < cells_path.size() &&
           IsSegmentClear(grid, cells_path[k], cells_path[far + 1], OccupancyGrid::kFree)) {
      ++far;
    }
    path.push_back(cells_path[far]);
    k = far;
  }
  return path;
}

}  // namespace youbot::engine
