#include "youbot/engine/navigation/perception_memory.hpp"

#include <cmath>
#include <cstdint>

namespace youbot::engine {
namespace {

std::int64_t CellKey(const Eigen::Vector2d& p, double cell) {
  const auto ix = static_cast<std::int64_t>(std::floor(p.x() / cell));
  const auto iy = static_cast<std::int64_t>(std::floor(p.y() / cell));
  // Unsigned arithmetic: shifting a negative index is undefined behaviour (UBSan).
  return static_cast<std::int64_t>((static_cast<std::uint64_t>(ix) << 32) ^
                                   (static_cast<std::uint64_t>(iy) & 0xffffffffu));
}

void Insert(const PerceptionMemoryParams& params, double time, const Eigen::Vector2d& p_W,
            const std::optional<ExclusionDisc>& exclude, PerceptionMemory* memory) {
  if (!p_W.allFinite()) return;
  if (exclude && (p_W - exclude->p_W).squaredNorm() < exclude->radius * exclude->radius) return;
  const std::int64_t key = CellKey(p_W, params.cell_size);
  const auto it = memory->cell_index.find(key);
  if (it != memory->cell_index.end()) {
    memory->points[it->second] = {p_W, time};
  } else {
    memory->cell_index.emplace(key, static_cast<int>(memory->points.size()));
    memory->points.push_back({p_W, time});
  }
}

void EraseAt(const PerceptionMemoryParams& params, int i, PerceptionMemory* memory) {
  const int last = static_cast<int>(memory->points.size()) - 1;
  memory->cell_index.erase(CellKey(memory->points[i].p_W, params.cell_size));
  if (i != last) {
    memory->points[i] = memory->points[last];
    memory->cell_index[CellKey(memory->points[i].p_W, params.cell_size)] = i;
  }
  memory->points.pop_back();
}

}  // namespace

std::vector<RayPerception> ToRayPerceptions(const std::vector<core::ProximityReading>& readings,
                                            const core::Pose2d& X_WB) {
  const double c = std::cos(X_WB.yaw), s = std::sin(X_WB.yaw);
  std::vector<RayPerception> rays;
  rays.reserve(readings.size());
  for (const core::ProximityReading& r : readings) {
    RayPerception ray;
    ray.p_WS = Eigen::Vector2d(X_WB.x + c * r.p_BS.x() - s * r.p_BS.y(),
                               X_WB.y + s * r.p_BS.x() + c * r.p_BS.y());
    const Eigen::Vector2d u(c * r.u_B.x() - s * r.u_B.y(), s * r.u_B.x() + c * r.u_B.y());
    const double horizontal = u.norm();  // a ray tilted out of the floor plane is shortened
    if (horizontal < 1e-9) continue;
    ray.u_W = u / horizontal;
    ray.range = r.range * horizontal;
    ray.hit = r.hit && r.range < r.max_range;
    rays.push_back(ray);
  }
  return rays;
}

Eigen::Matrix2Xd CalcObstaclePoints2d(const Eigen::Matrix3Xd& p_W, double z_min, double z_max) {
  Eigen::Matrix2Xd out(2, p_W.cols());
  Eigen::Index n = 0;
  for (int i = 0; i < p_W.cols(); ++i) {
    if (p_W(2, i) >= z_min && p_W(2, i) <= z_max && p_W.col(i).allFinite()) {
      out.col(n++) = p_W.col(i).head<2>();
    }
  }
  out.conservativeResize(2, n);
  return out;
}

void RememberPoints(const PerceptionMemoryParams& params, double time,
                    const Eigen::Ref<const Eigen::Matrix2Xd>& p_W,
                    const std::optional<ExclusionDisc>& exclude, PerceptionMemory* memory) {
  for (int i = 0; i < p_W.cols(); ++i) Insert(params, time, p_W.col(i), exclude, memory);
}

void RememberRays(const PerceptionMemoryParams& params, double time,
                  const std::vector<RayPerception>& rays,
                  const std::optional<ExclusionDisc>& exclude, PerceptionMemory* memory) {
  if (params.clear_rays) {
    const double step = 0.5 * params.cell_size;
    for (const RayPerception& ray : rays) {
      // Free space ends two cells before the hit, so the hit's own cell survives.
      const double free = ray.range - (ray.hit ? 2.0 * params.cell_size : 0.0);
      for (double s = 0; s < free; s += step) {
        const Eigen::Vector2d p = ray.p_WS + s * ray.u_W;
        const auto it = memory->cell_index.find(CellKey(p, params.cell_size));
        if (it != memory->cell_index.end() && memory->points[it->second].time < time) {
          EraseAt(params, it->second, memory);
        }
      }
    }
  }
  for (const RayPerception& ray : rays) {
    if (ray.hit) Insert(params, time, ray.p_WS + ray.range * ray.u_W, exclude, memory);
  }
}

void ForgetExpired(const PerceptionMemoryParams& params, double time, PerceptionMemory* memory) {
  for (int i = static_cast<int>(memory->points.size()) - 1; i >= 0; --i) {
    if (time - memory->points[i].time > params.map_ttl) EraseAt(params, i, memory);
  }
}

Eigen::Matrix2Xd CalcRecentPoints(const PerceptionMemory& memory, double time, double max_age) {
  Eigen::Matrix2Xd out(2, static_cast<Eigen::Index>(memory.points.size()));
  Eigen::Index n = 0;
  for (const RememberedPoint& p : memory.points) {
    if (time - p.time <= max_age) out.col(n++) = p.p_W;
  }
  out.conservativeResize(2, n);
  return out;
}

}  // namespace youbot::engine
