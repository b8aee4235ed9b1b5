#include "youbot/hw/raycast_camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace youbot::hw {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = 1e-9;
constexpr int kTile = 16;

// Counter-based random numbers: every pixel of every frame has its own reproducible stream,
// independent of the order in which pixels are visited.
std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

struct PixelRng {
  std::uint64_t state;
  PixelRng(std::uint64_t seed, std::uint64_t frame, std::uint64_t pixel)
      : state(SplitMix64(seed ^ SplitMix64(frame * 0xD1B54A32D192ED03ull ^ SplitMix64(pixel)))) {}
  double Uniform() {  // [0, 1)
    state = SplitMix64(state);
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  }
  // ≈ N(0, 1): Irwin–Hall sum of eight 16-bit uniforms (tails cut at ±4.9σ), no libm call.
  double Gaussian() {
    double sum = 0;
    for (int k = 0; k < 2; ++k) {
      state = SplitMix64(state);
      const std::uint64_t s = state;
      sum += static_cast<double>((s & 0xFFFF) + ((s >> 16) & 0xFFFF) + ((s >> 32) & 0xFFFF) +
                                 (s >> 48));
    }
    return (sum * (1.0 / 65536.0) - 4.0) * 1.2247448713915890;  // var 8/12 → 1
  }
};

// Convex polytope {x : n_k·x ≤ c_k} against the ray o + t·d; the entering plane's normal.
template <int N>
bool IntersectPolytope(const Vector3d (&n)[N], const double (&c)[N], const Vector3d& o,
                       const Vector3d& d, double t_max, double* t, Vector3d* n_S) {
  double t_enter = -kInf, t_exit = kInf;
  int enter_plane = -1;
  for (int k = 0; k < N; ++k) {
    const double denom = n[k].dot(d);
    const double dist = c[k] - n[k].dot(o);
    if (std::abs(denom) < 1e-15) {
      if (dist < 0) return false;
      continue;
    }
    const double tk = dist / denom;
    if (denom < 0) {
      if (tk > t_enter) {
        t_enter = tk;
        enter_plane = k;
      }
    } else if (tk < t_exit) {
      t_exit = tk;
    }
    if (t_enter > t_exit) return false;
  }
  if (enter_plane < 0 || t_enter <= kEps || t_enter > t_max) return false;
  *t = t_enter;
  *n_S = n[enter_plane];
  return true;
}

bool IntersectBox(const Vector3d& half, const Vector3d& o, const Vector3d& d, double t_max,
                  double* t, Vector3d* n_S) {
  double t_enter = -kInf, t_exit = kInf;
  int axis = -1;
  double sign = 1;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-15) {
      if (o[k] < -half[k] || o[k] > half[k]) return false;
      continue;
    }
    const double inv = 1.0 / d[k];
    double t0 = (-half[k] - o[k]) * inv;
    double t1 = (half[k] - o[k]) * inv;
    double s = -1;  // entering through the −half face when d > 0
    if (t0 > t1) {
      std::swap(t0, t1);
      s = 1;
    }
    if (t0 > t_enter) {
      t_enter = t0;
      axis = k;
      sign = s;
    }
    t_exit = std::min(t_exit, t1);
    if (t_enter > t_exit) return false;
  }
  if (axis < 0 || t_enter <= kEps || t_enter > t_max) return false;
  *t = t_enter;
  *n_S = Vector3d::Zero();
  (*n_S)[axis] = sign;
  return true;
}

bool IntersectPrism(const Vector3d& half, const Vector3d& o, const Vector3d& d, double t_max,
                    double* t, Vector3d* n_S) {
  // Base width 2·hx along x at z = −hz, apex ridge along y at (x = 0, z = +hz).
  const double hx = half.x(), hy = half.y(), hz = half.z();
  const Vector3d left = Vector3d(-2 * hz, 0, hx).normalized();
  const Vector3d right = Vector3d(2 * hz, 0, hx).normalized();
  const Vector3d n[5] = {Vector3d(0, 0, -1), Vector3d(0, 1, 0), Vector3d(0, -1, 0), left, right};
  const double c[5] = {hz, hy, hy, left.dot(Vector3d(0, 0, hz)), right.dot(Vector3d(0, 0, hz))};
  return IntersectPolytope<5>(n, c, o, d, t_max, t, n_S);
}

bool IntersectSphere(double r, const Vector3d& o, const Vector3d& d, double t_max, double* t,
                     Vector3d* n_S) {
  const double a = d.squaredNorm();
  const double b = o.dot(d);
  const double c = o.squaredNorm() - r * r;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double tk = (-b - std::sqrt(disc)) / a;
  if (tk <= kEps || tk > t_max) return false;
  *t = tk;
  *n_S = (o + tk * d) / r;
  return true;
}

bool IntersectCylinder(double r, double hl, const Vector3d& o, const Vector3d& d, double t_max,
                       double* t, Vector3d* n_S) {
  double best = kInf;
  Vector3d best_n = Vector3d::Zero();
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-18) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double tk = (-b - std::sqrt(disc)) / a;
      const double z = o.z() + tk * d.z();
      if (tk > kEps && std::abs(z) <= hl) {
        best = tk;
        best_n = Vector3d(o.x() + tk * d.x(), o.y() + tk * d.y(), 0) / r;
      }
    }
  }
  if (std::abs(d.z()) > 1e-15) {
    for (double s : {-1.0, 1.0}) {
      const double tk = (s * hl - o.z()) / d.z();
      if (tk <= kEps || tk >= best) continue;
      if (s * d.z() > 0) continue;  // leaving through this cap
      const double x = o.x() + tk * d.x(), y = o.y() + tk * d.y();
      if (x * x + y * y <= r * r) {
        best = tk;
        best_n = Vector3d(0, 0, s);
      }
    }
  }
  if (best > t_max) return false;
  *t = best;
  *n_S = best_n;
  return true;
}

RaycastCamera::Primitive MakePrimitive(const core::ShapePart& part, const Isometry3d& X_WO,
                                       const Vector3d& colour, int object, int index) {
  RaycastCamera::Primitive p;
  const Isometry3d X_WS = X_WO * part.X_OS;
  p.kind = part.kind;
  p.R_SW = X_WS.linear().transpose();
  p.p_WS = X_WS.translation();
  p.colour = colour;
  p.object = object;
  p.part = index;
  switch (part.kind) {
    case core::ShapeKind::kBox:
    case core::ShapeKind::kPrism:
      p.half = 0.5 * part.size;
      p.bound_radius = p.half.norm();
      break;
    case core::ShapeKind::kSphere:
      p.radius = part.radius;
      p.bound_radius = part.radius;
      break;
    case core::ShapeKind::kCylinder:
      p.radius = part.radius;
      p.half_length = 0.5 * part.length;
      p.bound_radius = std::hypot(part.radius, p.half_length);
      break;
    case core::ShapeKind::kCompound:
      YOUBOT_THROW_UNLESS(part.kind != core::ShapeKind::kCompound);  // parts are primitives
      break;
  }
  return p;
}

RaycastCamera::Primitive MakeBoxPrimitive(const ExtraBox& box, int index) {
  core::ShapePart part;
  part.kind = core::ShapeKind::kBox;
  part.size = box.size;
  return MakePrimitive(part, box.X_WS, box.colour, RayHit::kExtraBox, index);
}

// The parts of an object; a primitive object with no parts is taken from its kind — but the
// scene format always fills `parts`, so that is only a guard.
const std::vector<core::ShapePart>& PartsOf(const core::SceneObject& object) {
  return object.parts;
}

std::uint8_t ToByte(double v) {
  return static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0) + 0.5);
}

}  // namespace

core::CameraIntrinsics MakeCameraIntrinsics(int width, int height, double hfov, double vfov) {
  YOUBOT_THROW_UNLESS(width > 0 && height > 0 && hfov > 0 && hfov < 3.1 && vfov > 0 && vfov < 3.1);
  core::CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = 0.5 * width / std::tan(0.5 * hfov);
  k.fy = 0.5 * height / std::tan(0.5 * vfov);
  k.cx = 0.5 * (width - 1);
  k.cy = 0.5 * (height - 1);
  return k;
}

core::CameraIntrinsics MakeDefaultCameraIntrinsics() {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  return MakeCameraIntrinsics(320, 240, 58 * kDeg, 45 * kDeg);
}

Isometry3d CalcCameraPose(const CameraMount& mount) {
  Matrix3d R0;  // optical axes in B when looking straight ahead: x_C = −y_B, y_C = −z_B, z_C = x_B
  R0 << 0, 0, 1,
       -1, 0, 0,
       0, -1, 0;
  Isometry3d X_BC = Isometry3d::Identity();
  X_BC.linear() = (Eigen::AngleAxisd(mount.yaw, Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(mount.pitch, Vector3d::UnitY()))
                      .toRotationMatrix() *
                  R0;
  X_BC.translation() = Vector3d(mount.forward, mount.lateral, mount.height);
  return X_BC;
}

Isometry3d CalcCameraPose(const core::Pose2d& X_WB, const CameraMount& mount) {
  Isometry3d X_WB3 = Isometry3d::Identity();
  X_WB3.linear() = Eigen::AngleAxisd(X_WB.yaw, Vector3d::UnitZ()).toRotationMatrix();
  X_WB3.translation() = Vector3d(X_WB.x, X_WB.y, 0);
  return X_WB3 * CalcCameraPose(mount);
}

bool RaycastCamera::Intersect(const Primitive& p, const Vector3d& p_W, const Vector3d& u_W,
                              double t_max, double* t, Vector3d* n_W) {
  // Bounding-sphere rejection first (cheap, in W).
  const Vector3d oc = p_W - p.p_WS;
  const double a = u_W.squaredNorm();
  const double b = oc.dot(u_W);
  const double c = oc.squaredNorm() - p.bound_radius * p.bound_radius;
  if (c > 0 && (b > 0 || b * b < a * c)) return false;

  const Vector3d o = p.R_SW * oc;
  const Vector3d d = p.R_SW * u_W;
  Vector3d n_S;
  bool hit = false;
  switch (p.kind) {
    case core::ShapeKind::kBox: hit = IntersectBox(p.half, o, d, t_max, t, &n_S); break;
    case core::ShapeKind::kPrism: hit = IntersectPrism(p.half, o, d, t_max, t, &n_S); break;
    case core::ShapeKind::kSphere: hit = IntersectSphere(p.radius, o, d, t_max, t, &n_S); break;
    case core::ShapeKind::kCylinder:
      hit = IntersectCylinder(p.radius, p.half_length, o, d, t_max, t, &n_S);
      break;
    case core::ShapeKind::kCompound: break;
  }
  if (hit) *n_W = p.R_SW.transpose() * n_S;
  return hit;
}

RaycastCamera::RaycastCamera(core::Scene scene, RaycastCameraConfig config)
    : scene_(std::move(scene)), config_(std::move(config)) {
  RebuildPrimitives();
}

void RaycastCamera::SetScene(core::Scene scene) {
  scene_ = std::move(scene);
  RebuildPrimitives();
}

void RaycastCamera::RebuildPrimitives() {
  primitives_.clear();
  object_first_.clear();
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    const core::SceneObject& object = scene_.objects[i];
    object_first_.push_back(primitives_.size());
    const auto& parts = PartsOf(object);
    for (std::size_t k = 0; k < parts.size(); ++k) {
      primitives_.push_back(MakePrimitive(parts[k], object.X_WO, object.colour,
                                          static_cast<int>(i), static_cast<int>(k)));
    }
  }
  object_first_.push_back(primitives_.size());
}

void RaycastCamera::UpdateObject(std::size_t index) {
  const core::SceneObject& object = scene_.objects[index];
  const auto& parts = PartsOf(object);
  YOUBOT_THROW_UNLESS(object_first_[index + 1] - object_first_[index] == parts.size());
  for (std::size_t k = 0; k < parts.size(); ++k) {
    primitives_[object_first_[index] + k] = MakePrimitive(
        parts[k], object.X_WO, object.colour, static_cast<int>(index), static_cast<int>(k));
  }
}

void RaycastCamera::SetObjectPose(std::size_t index, const Isometry3d& X_WO) {
  YOUBOT_THROW_UNLESS(index < scene_.objects.size());
  scene_.objects[index].X_WO = X_WO;
  UpdateObject(index);
}

core::Expected<void> RaycastCamera::SetObjectPose(const std::string& id, const Isometry3d& X_WO) {
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    if (scene_.objects[i].id == id) {
      SetObjectPose(i, X_WO);
      return {};
    }
  }
  return core::MakeError(core::ErrorCode::kNotFound, "no object with id \"" + id + "\"");
}

std::optional<RayHit> RaycastCamera::CastRay(const Vector3d& p_W, const Vector3d& u_W,
                                             double max_range, const std::vector<ExtraBox>& extra,
                                             bool hit_floor) const {
  YOUBOT_THROW_UNLESS(u_W.squaredNorm() > 0);
  const Vector3d u = u_W.normalized();
  double best = max_range;
  std::optional<RayHit> out;
  auto consider = [&](const Primitive& p) {
    double t;
    Vector3d n;
    if (Intersect(p, p_W, u, best, &t, &n)) {
      best = t;
      out = RayHit{t, p_W + t * u, n, p.object, p.part};
    }
  };
  for (const Primitive& p : primitives_) consider(p);
  for (std::size_t k = 0; k < extra.size(); ++k) consider(MakeBoxPrimitive(extra[k], int(k)));
  if (hit_floor && u.z() < 0 && p_W.z() > 0) {
    const double t = -p_W.z() / u.z();
    if (t <= best) out = RayHit{t, p_W + t * u, Vector3d::UnitZ(), RayHit::kFloor, 0};
  }
  return out;
}

core::RgbdFrame RaycastCamera::Render(const Isometry3d& X_WC, double time,
                                      const std::vector<ExtraBox>& extra, LabelImage* labels) {
  const core::CameraIntrinsics& K = config_.intrinsics;
  YOUBOT_THROW_UNLESS(K.width > 0 && K.height > 0 && K.fx > 0 && K.fy > 0);
  const int W = K.width, H = K.height;
  const std::size_t n_pixels = static_cast<std::size_t>(W) * H;
  const std::uint64_t frame = frame_count_++;

  // All primitives of this call: the scene's, then the extra boxes.
  std::vector<Primitive> extra_prims;
  extra_prims.reserve(extra.size());
  for (std::size_t k = 0; k < extra.size(); ++k) {
    extra_prims.push_back(MakeBoxPrimitive(extra[k], static_cast<int>(k)));
  }
  const std::size_t n_prims = primitives_.size() + extra_prims.size();
  auto prim = [&](std::size_t i) -> const Primitive& {
    return i < primitives_.size() ? primitives_[i] : extra_prims[i - primitives_.size()];
  };

  // Screen-space culling: bounding sphere → conservative pixel rectangle → 16×16 tiles.
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
  std::vector<std::vector<int>>& tile_prims = scratch_.tile_prims;
  tile_prims.resize(static_cast<std::size_t>(tiles_x) * tiles_y);
  for (auto& list : tile_prims) list.clear();
  const Matrix3d R_CW = X_WC.linear().transpose();
  const Vector3d p_WC = X_WC.translation();
  constexpr double kNear = 1e-3;
  for (std::size_t i = 0; i < n_prims; ++i) {
    const Primitive& p = prim(i);
    const Vector3d c = R_CW * (p.p_WS - p_WC);
    const double r = p.bound_radius;
    if (c.z() + r < kNear) continue;  // entirely behind the camera
    int u0 = 0, u1 = W - 1, v0 = 0, v1 = H - 1;
    if (c.z() - r > kNear) {
      auto lo = [&](double x) { return (x - r) / ((x - r) < 0 ? c.z() - r : c.z() + r); };
      auto hi = [&](double x) { return (x + r) / ((x + r) > 0 ? c.z() - r : c.z() + r); };
      const double umin = K.fx * lo(c.x()) + K.cx, umax = K.fx * hi(c.x()) + K.cx;
      const double vmin = K.fy * lo(c.y()) + K.cy, vmax = K.fy * hi(c.y()) + K.cy;
      if (umax < -1 || vmax < -1 || umin > W || vmin > H) continue;
      u0 = std::max(0, static_cast<int>(std::floor(umin)) - 1);
      u1 = std::min(W - 1, static_cast<int>(std::ceil(umax)) + 1);
      v0 = std::max(0, static_cast<int>(std::floor(vmin)) - 1);
      v1 = std::min(H - 1, static_cast<int>(std::ceil(vmax)) + 1);
    }
    for (int ty = v0 / kTile; ty <= v1 / kTile; ++ty) {
      for (int tx = u0 / kTile; tx <= u1 / kTile; ++tx) {
        tile_prims[static_cast<std::size_t>(ty) * tiles_x + tx].push_back(static_cast<int>(i));
      }
    }
  }

  // Ideal pass. The ray direction R_WC·((u − cx)/fx, (v − cy)/fy, 1) is not normalised, so the
  // ray parameter t is the depth z in C.
  std::vector<double>& z_ideal = scratch_.z;  // 0 = nothing hit
  std::vector<double>& cos_inc = scratch_.cos_incidence;
  std::vector<int>& label = scratch_.label;
  std::vector<Vector3d>& colour = scratch_.colour;
  z_ideal.assign(n_pixels, 0.0);
  cos_inc.assign(n_pixels, 1.0);
  label.assign(n_pixels, LabelImage::kNothing);
  colour.resize(n_pixels);
  const core::SceneLighting& light = scene_.lighting;
  const Vector3d to_sun = -light.sun_direction.normalized();
  const Vector3d sky(0.70, 0.78, 0.88);
  const Matrix3d& R_WC = X_WC.linear();
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      const std::vector<int>& cand = tile_prims[static_cast<std::size_t>(ty) * tiles_x + tx];
      const int v_end = std::min(H, (ty + 1) * kTile), u_end = std::min(W, (tx + 1) * kTile);
      for (int v = ty * kTile; v < v_end; ++v) {
        const Vector3d ray_v = R_WC.col(2) + ((v - K.cy) / K.fy) * R_WC.col(1);
        for (int u = tx * kTile; u < u_end; ++u) {
          const Vector3d d_W = ray_v + ((u - K.cx) / K.fx) * R_WC.col(0);
          double best = kInf;
          Vector3d n_best = Vector3d::UnitZ();
          int hit_label = LabelImage::kNothing;
          Vector3d hit_colour = sky;
          if (config_.draw_floor && d_W.z() < 0 && p_WC.z() > 0) {
            best = -p_WC.z() / d_W.z();
            hit_label = RayHit::kFloor;
            hit_colour = scene_.floor_colour;
          }
          for (int i : cand) {
            const Primitive& p = prim(static_cast<std::size_t>(i));
            double t;
            Vector3d n;
            if (Intersect(p, p_WC, d_W, best, &t, &n)) {
              best = t;
              n_best = n;
              hit_label = p.object;
              hit_colour = p.colour;
            }
          }
          const std::size_t idx = static_cast<std::size_t>(v) * W + u;
          label[idx] = hit_label;
          if (hit_label == LabelImage::kNothing) {
            colour[idx] = sky;
            continue;
          }
          z_ideal[idx] = best;
          cos_inc[idx] = std::abs(n_best.dot(d_W)) / d_W.norm();
          colour[idx] = hit_colour * std::min(1.0, light.ambient + light.sun_intensity *
                                                              std::max(0.0, n_best.dot(to_sun)));
        }
      }
    }
  }

  core::RgbdFrame out;
  out.time = time;
  out.intrinsics = K;
  out.X_WC = X_WC;
  out.rgb.resize(3 * n_pixels);
  out.depth.assign(n_pixels, 0.0f);
  const DepthNoiseModel& nm = config_.noise;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t idx = static_cast<std::size_t>(v) * W + u;
      PixelRng rng(config_.seed, frame, idx);
      const Vector3d& col = colour[idx];
      for (int ch = 0; ch < 3; ++ch) {
        double value = 255.0 * col[ch];
        if (nm.enabled && nm.rgb_sigma > 0) value += nm.rgb_sigma * rng.Gaussian();
        out.rgb[3 * idx + ch] = ToByte(value);
      }
      double z = z_ideal[idx];
      if (z <= 0) continue;
      if (nm.enabled) {
        // Edge: a 4-neighbour much farther away (or nothing there).
        double z_far = 0;
        bool edge = false;
        const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
        for (int k = 0; k < 4; ++k) {
          const int uu = u + du[k], vv = v + dv[k];
          if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
          const double zn = z_ideal[static_cast<std::size_t>(vv) * W + uu];
          if (zn <= 0 || std::abs(zn - z) > nm.edge_jump * z) {
            edge = true;
            if (zn > z_far) z_far = zn;
          }
        }
        const double r_edge = rng.Uniform();
        if (edge) {
          if (r_edge < nm.edge_dropout_probability) continue;
          if (z_far > z && r_edge < nm.edge_dropout_probability + nm.flying_pixel_probability) {
            z += rng.Uniform() * (z_far - z);
          }
        }
        if (rng.Uniform() < nm.random_dropout_probability) continue;
        if (cos_inc[idx] < nm.grazing_cos) continue;
        z += nm.sigma_coefficient * z * z * rng.Gaussian();
        const double step = nm.disparity_step_coefficient * z * z;
        if (step > 0) z = static_cast<double>(static_cast<long>(z / step + 0.5)) * step;
        if (nm.output_resolution > 0) {
          z = static_cast<double>(static_cast<long>(z / nm.output_resolution + 0.5)) *
              nm.output_resolution;
        }
      }
      if (z < nm.min_range || z > nm.max_range) continue;
      out.depth[idx] = static_cast<float>(z);
    }
  }
  if (labels) {
    labels->width = W;
    labels->height = H;
    labels->labels = label;
  }
  return out;
}

core::RgbdFrame RenderScene(const core::Scene& scene, const Isometry3d& X_WC,
                            const RaycastCameraConfig& config, LabelImage* labels) {
  RaycastCamera camera(scene, config);
  return camera.Render(X_WC, 0, {}, labels);
}

}  // namespace youbot::hw
