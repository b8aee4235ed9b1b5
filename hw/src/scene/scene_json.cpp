#include "youbot/hw/scene_json.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <utility>

#include "scene_overlap.hpp"
#include "youbot/core/frames.hpp"

namespace youbot::hw {
namespace {

using core::ErrorCode;
using core::MakeError;
using nlohmann::json;

constexpr double kDefaultDensity = 500.0;  // [kg/m³]

template <typename T>
using Ex = core::Expected<T>;

tl::unexpected<core::Error> Invalid(const std::string& message) {
  return MakeError(ErrorCode::kInvalidArgument, message);
}

std::string Num(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

Ex<void> CheckInRange(double x, double lo, double hi, const std::string& where) {
  if (x < lo || x > hi) {
    return Invalid(where + " = " + Num(x) + ": must be in [" + Num(lo) + ", " + Num(hi) + "]");
  }
  return {};
}

Ex<void> CheckInWorld(const Eigen::Vector3d& p, const std::string& where) {
  if (std::abs(p.x()) > kWorldHalfWidth || std::abs(p.y()) > kWorldHalfWidth || p.z() < -kWorldHalfWidth ||
      p.z() > kWorldHeight) {
    return Invalid(where + " = [" + Num(p.x()) + ", " + Num(p.y()) + ", " + Num(p.z()) + "]: outside the world (|x|, |y| <= " +
                   Num(kWorldHalfWidth) + " m, z <= " + Num(kWorldHeight) + " m)");
  }
  return {};
}

Ex<void> CheckKeys(const json& j, const std::string& where,
                   std::initializer_list<const char*> allowed) {
  if (!j.is_object()) return Invalid(where + ": must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const bool known =
        std::any_of(allowed.begin(), allowed.end(), [&](const char* k) { return it.key() == k; });
    if (!known) return Invalid(where + "." + it.key() + ": unknown key");
  }
  return {};
}

Ex<double> ReadNumber(const json& j, const std::string& where) {
  if (!j.is_number()) return Invalid(where + ": must be a number");
  const double x = j.get<double>();
  if (!std::isfinite(x)) return Invalid(where + ": must be finite");
  return x;
}

/// Optional number at j[key]; `fallback` when absent.
Ex<double> ReadOptional(const json& j, const char* key, const std::string& where, double fallback) {
  if (!j.contains(key)) return fallback;
  return ReadNumber(j.at(key), where + "." + key);
}

Ex<double> ReadPositive(const json& j, const char* key, const std::string& where) {
  const std::string field = where + "." + key;
  if (!j.contains(key)) return Invalid(field + ": missing");
  const Ex<double> x = ReadNumber(j.at(key), field);
  if (!x) return x;
  if (*x <= 0) return Invalid(field + " = " + Num(*x) + ": must be > 0");
  return x;
}

Ex<Eigen::Vector3d> ReadVector3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) return Invalid(where + ": must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    const Ex<double> x = ReadNumber(j.at(i), where + "[" + std::to_string(i) + "]");
    if (!x) return tl::unexpected(x.error());
    v[i] = *x;
  }
  return v;
}

Ex<Eigen::Vector3d> ReadColour(const json& j, const std::string& where) {
  if (!j.is_string()) return Invalid(where + ": must be a string \"#rrggbb\"");
  const std::string s = j.get<std::string>();
  const bool hex = s.size() == 7 && s[0] == '#' &&
                   std::all_of(s.begin() + 1, s.end(), [](char c) { return std::isxdigit(c); });
  if (!hex) return Invalid(where + " = \"" + s + "\": must be \"#rrggbb\"");
  Eigen::Vector3d c;
  for (int i = 0; i < 3; ++i) c[i] = std::stoi(s.substr(1 + 2 * i, 2), nullptr, 16) / 255.0;
  return c;
}

Ex<core::ShapeKind> ReadShape(const json& j, const std::string& where, bool allow_compound) {
  if (!j.is_string()) return Invalid(where + ": must be a string");
  const std::string s = j.get<std::string>();
  if (s == "box") return core::ShapeKind::kBox;
  if (s == "sphere") return core::ShapeKind::kSphere;
  if (s == "cylinder") return core::ShapeKind::kCylinder;
  if (s == "prism") return core::ShapeKind::kPrism;
  if (s == "compound" && allow_compound) return core::ShapeKind::kCompound;
  return Invalid(where + " = \"" + s + "\": unknown shape (box, sphere, cylinder, prism" +
                 (allow_compound ? ", compound)" : "; parts cannot be compound)"));
}

const char* ShapeName(core::ShapeKind kind) {
  switch (kind) {
    case core::ShapeKind::kBox:
      return "box";
    case core::ShapeKind::kSphere:
      return "sphere";
    case core::ShapeKind::kCylinder:
      return "cylinder";
    case core::ShapeKind::kPrism:
      return "prism";
    case core::ShapeKind::kCompound:
      return "compound";
  }
  return "box";
}

/// Pose from optional "position" and "rpy".
Ex<Eigen::Isometry3d> ReadPose(const json& j, const std::string& where, bool position_required) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  if (j.contains("position")) {
    const Ex<Eigen::Vector3d> p = ReadVector3(j.at("position"), where + ".position");
    if (!p) return tl::unexpected(p.error());
    X.translation() = *p;
  } else if (position_required) {
    return Invalid(where + ".position: missing");
  }
  if (j.contains("rpy")) {
    const Ex<Eigen::Vector3d> rpy = ReadVector3(j.at("rpy"), where + ".rpy");
    if (!rpy) return tl::unexpected(rpy.error());
    X.linear() = core::MakeRotationFromRpy(*rpy);
  }
  return X;
}

/// The size fields of a primitive (object or part): fills kind/size/radius/length.
Ex<void> ReadPrimitiveSize(const json& j, const std::string& where, core::ShapePart* part) {
  switch (part->kind) {
    case core::ShapeKind::kBox:
    case core::ShapeKind::kPrism: {
      if (!j.contains("size")) return Invalid(where + ".size: missing");
      const Ex<Eigen::Vector3d> size = ReadVector3(j.at("size"), where + ".size");
      if (!size) return tl::unexpected(size.error());
      for (int i = 0; i < 3; ++i) {
        if ((*size)[i] <= 0) {
          return Invalid(where + ".size[" + std::to_string(i) + "] = " + Num((*size)[i]) +
                         ": must be > 0");
        }
        if (Ex<void> ok = CheckInRange((*size)[i], kMinSize, kMaxSize, where + ".size[" + std::to_string(i) + "]");
            !ok) {
          return ok;
        }
      }
      part->size = *size;
      return {};
    }
    case core::ShapeKind::kSphere: {
      const Ex<double> r = ReadPositive(j, "radius", where);
      if (!r) return tl::unexpected(r.error());
      if (Ex<void> ok = CheckInRange(*r, kMinSize, kMaxSize, where + ".radius"); !ok) return ok;
      part->radius = *r;
      return {};
    }
    case core::ShapeKind::kCylinder: {
      const Ex<double> r = ReadPositive(j, "radius", where);
      if (!r) return tl::unexpected(r.error());
      const Ex<double> l = ReadPositive(j, "length", where);
      if (!l) return tl::unexpected(l.error());
      if (Ex<void> ok = CheckInRange(*r, kMinSize, kMaxSize, where + ".radius"); !ok) return ok;
      if (Ex<void> ok = CheckInRange(*l, kMinSize, kMaxSize, where + ".length"); !ok) return ok;
      part->radius = *r;
      part->length = *l;
      return {};
    }
    case core::ShapeKind::kCompound:
      break;
  }
  return Invalid(where + ": compound has no size");
}

double Volume(const core::ShapePart& p) {
  switch (p.kind) {
    case core::ShapeKind::kBox:
      return p.size.prod();
    case core::ShapeKind::kPrism:
      return 0.5 * p.size.prod();
    case core::ShapeKind::kSphere:
      return 4.0 / 3.0 * core::kPi * std::pow(p.radius, 3);
    case core::ShapeKind::kCylinder:
      return core::kPi * p.radius * p.radius * p.length;
    case core::ShapeKind::kCompound:
      return 0;
  }
  return 0;
}

std::initializer_list<const char*> PrimitiveKeys(core::ShapeKind kind, bool is_part) {
  static const std::initializer_list<const char*> kObjBox = {
      "id", "shape", "size", "position", "rpy", "colour", "fixed", "mass", "friction"};
  static const std::initializer_list<const char*> kObjSphere = {
      "id", "shape", "radius", "position", "rpy", "colour", "fixed", "mass", "friction"};
  static const std::initializer_list<const char*> kObjCyl = {
      "id", "shape", "radius", "length", "position", "rpy", "colour", "fixed", "mass", "friction"};
  static const std::initializer_list<const char*> kObjCompound = {
      "id", "shape", "parts", "position", "rpy", "colour", "fixed", "mass", "friction"};
  static const std::initializer_list<const char*> kPartBox = {"shape", "size", "position", "rpy"};
  static const std::initializer_list<const char*> kPartSphere = {"shape", "radius", "position",
                                                                 "rpy"};
  static const std::initializer_list<const char*> kPartCyl = {"shape", "radius", "length",
                                                              "position", "rpy"};
  switch (kind) {
    case core::ShapeKind::kBox:
    case core::ShapeKind::kPrism:
      return is_part ? kPartBox : kObjBox;
    case core::ShapeKind::kSphere:
      return is_part ? kPartSphere : kObjSphere;
    case core::ShapeKind::kCylinder:
      return is_part ? kPartCyl : kObjCyl;
    case core::ShapeKind::kCompound:
      return kObjCompound;
  }
  return kObjBox;
}

Ex<core::SceneObject> ReadObject(const json& j, const std::string& where) {
  if (!j.is_object()) return Invalid(where + ": must be a JSON object");
  if (!j.contains("shape")) return Invalid(where + ".shape: missing");
  const Ex<core::ShapeKind> kind = ReadShape(j.at("shape"), where + ".shape", true);
  if (!kind) return tl::unexpected(kind.error());
  if (Ex<void> keys = CheckKeys(j, where, PrimitiveKeys(*kind, false)); !keys) {
    return tl::unexpected(keys.error());
  }
  core::SceneObject object;
  object.kind = *kind;
  if (j.contains("id")) {
    if (!j.at("id").is_string() || j.at("id").get<std::string>().empty()) {
      return Invalid(where + ".id: must be a non-empty string");
    }
    object.id = j.at("id").get<std::string>();
  }
  const Ex<Eigen::Isometry3d> X_WO = ReadPose(j, where, true);
  if (!X_WO) return tl::unexpected(X_WO.error());
  if (Ex<void> ok = CheckInWorld(X_WO->translation(), where + ".position"); !ok) return tl::unexpected(ok.error());
  object.X_WO = *X_WO;
  if (j.contains("colour")) {
    const Ex<Eigen::Vector3d> c = ReadColour(j.at("colour"), where + ".colour");
    if (!c) return tl::unexpected(c.error());
    object.colour = *c;
  }
  if (j.contains("fixed")) {
    if (!j.at("fixed").is_boolean()) return Invalid(where + ".fixed: must be true or false");
    object.fixed = j.at("fixed").get<bool>();
  }
  const Ex<double> friction = ReadOptional(j, "friction", where, object.friction);
  if (!friction) return tl::unexpected(friction.error());
  if (Ex<void> ok = CheckInRange(*friction, 0, 10, where + ".friction"); !ok) return tl::unexpected(ok.error());
  object.friction = *friction;

  if (*kind == core::ShapeKind::kCompound) {
    if (!j.contains("parts")) return Invalid(where + ".parts: missing");
    const json& parts = j.at("parts");
    if (!parts.is_array() || parts.empty()) {
      return Invalid(where + ".parts: must be a non-empty array");
    }
    if (parts.size() > kMaxParts) {
      return Invalid(where + ".parts: " + std::to_string(parts.size()) + " parts (at most " +
                     std::to_string(kMaxParts) + ")");
    }
    for (std::size_t i = 0; i < parts.size(); ++i) {
      const std::string pw = where + ".parts[" + std::to_string(i) + "]";
      const json& pj = parts.at(i);
      if (!pj.is_object()) return Invalid(pw + ": must be a JSON object");
      if (!pj.contains("shape")) return Invalid(pw + ".shape: missing");
      core::ShapePart part;
      const Ex<core::ShapeKind> pk = ReadShape(pj.at("shape"), pw + ".shape", false);
      if (!pk) return tl::unexpected(pk.error());
      part.kind = *pk;
      if (Ex<void> keys = CheckKeys(pj, pw, PrimitiveKeys(*pk, true)); !keys) {
        return tl::unexpected(keys.error());
      }
      if (Ex<void> s = ReadPrimitiveSize(pj, pw, &part); !s) return tl::unexpected(s.error());
      const Ex<Eigen::Isometry3d> X_OS = ReadPose(pj, pw, false);
      if (!X_OS) return tl::unexpected(X_OS.error());
      if (X_OS->translation().cwiseAbs().maxCoeff() > kMaxSize) {
        return Invalid(pw + ".position: more than " + Num(kMaxSize) + " m from the compound's origin");
      }
      part.X_OS = *X_OS;
      object.parts.push_back(part);
    }
  } else {
    core::ShapePart part;
    part.kind = *kind;
    if (Ex<void> s = ReadPrimitiveSize(j, where, &part); !s) return tl::unexpected(s.error());
    object.parts.push_back(part);
  }

  if (object.fixed) {
    object.mass = 0;  // static: mass is meaningless (accepted and ignored)
    if (j.contains("mass")) {
      const Ex<double> m = ReadNumber(j.at("mass"), where + ".mass");
      if (!m) return tl::unexpected(m.error());
    }
  } else if (j.contains("mass")) {
    const Ex<double> m = ReadPositive(j, "mass", where);
    if (!m) return tl::unexpected(m.error());
    if (Ex<void> ok = CheckInRange(*m, kMinMass, kMaxMass, where + ".mass"); !ok) return tl::unexpected(ok.error());
    object.mass = *m;
  } else {
    double volume = 0;
    for (const core::ShapePart& p : object.parts) volume += Volume(p);
    object.mass = kDefaultDensity * volume;
    if (object.mass > kMaxMass) {
      return Invalid(where + ": a free object of " + Num(object.mass) + " kg at 500 kg/m³ (at most " + Num(kMaxMass) +
                     " kg: give its mass, or make it fixed)");
    }
    object.mass = std::max(object.mass, kMinMass);
  }
  return object;
}


std::string ColourToHex(const Eigen::Vector3d& c) {
  char buf[8];
  const auto q = [](double x) {
    return static_cast<int>(std::lround(std::clamp(x, 0.0, 1.0) * 255.0));
  };
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", q(c.x()), q(c.y()), q(c.z()));
  return buf;
}

nlohmann::ordered_json ToJson(const Eigen::Vector3d& v) {
  const auto clean = [](double x) { return x == 0 ? 0.0 : x; };  // no "-0.0"
  return nlohmann::ordered_json::array({clean(v.x()), clean(v.y()), clean(v.z())});
}

void WriteSize(const core::ShapePart& p, nlohmann::ordered_json* j) {
  switch (p.kind) {
    case core::ShapeKind::kBox:
    case core::ShapeKind::kPrism:
      (*j)["size"] = ToJson(p.size);
      break;
    case core::ShapeKind::kSphere:
      (*j)["radius"] = p.radius;
      break;
    case core::ShapeKind::kCylinder:
      (*j)["radius"] = p.radius;
      (*j)["length"] = p.length;
      break;
    case core::ShapeKind::kCompound:
      break;
  }
}

void WritePose(const Eigen::Isometry3d& X, nlohmann::ordered_json* j) {
  (*j)["position"] = ToJson(X.translation());
  const Eigen::Vector3d rpy = core::CalcRpy(X.linear());
  if (!rpy.isZero(0)) (*j)["rpy"] = ToJson(rpy);
}

}  // namespace

core::Expected<core::Scene> ParseScene(const std::string& json_text) {
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e999
    return Invalid(std::string("scene: malformed JSON: ") + e.what());
  }
  if (Ex<void> keys = CheckKeys(j, "scene", {"name", "robot", "objects", "lighting", "floor"});
      !keys) {
    return tl::unexpected(keys.error());
  }
  core::Scene scene;
  if (j.contains("name")) {
    if (!j.at("name").is_string()) return Invalid("scene.name: must be a string");
    scene.name = j.at("name").get<std::string>();
  }
  if (j.contains("robot")) {
    const json& r = j.at("robot");
    if (Ex<void> keys = CheckKeys(r, "robot", {"x", "y", "yaw", "gripper_offset"}); !keys) {
      return tl::unexpected(keys.error());
    }
    const Ex<double> x = ReadOptional(r, "x", "robot", 0);
    const Ex<double> y = ReadOptional(r, "y", "robot", 0);
    const Ex<double> yaw = ReadOptional(r, "yaw", "robot", 0);
    const Ex<double> offset = ReadOptional(r, "gripper_offset", "robot", scene.gripper_offset);
    for (const Ex<double>* e : {&x, &y, &yaw, &offset}) {
      if (!*e) return tl::unexpected(e->error());
    }
    if (Ex<void> ok = CheckInRange(*x, -kWorldHalfWidth, kWorldHalfWidth, "robot.x"); !ok) return tl::unexpected(ok.error());
    if (Ex<void> ok = CheckInRange(*y, -kWorldHalfWidth, kWorldHalfWidth, "robot.y"); !ok) return tl::unexpected(ok.error());
    if (Ex<void> ok = CheckInRange(*yaw, -100, 100, "robot.yaw"); !ok) return tl::unexpected(ok.error());
    if (Ex<void> ok = CheckInRange(*offset, 0.0, 0.1, "robot.gripper_offset"); !ok) {
      return tl::unexpected(ok.error());
    }
    scene.robot = core::Pose2d{*x, *y, *yaw};
    scene.gripper_offset = *offset;
  }
  if (j.contains("lighting")) {
    const json& l = j.at("lighting");
    if (Ex<void> keys = CheckKeys(l, "lighting", {"ambient", "sun"}); !keys) {
      return tl::unexpected(keys.error());
    }
    const Ex<double> ambient = ReadOptional(l, "ambient", "lighting", scene.lighting.ambient);
    if (!ambient) return tl::unexpected(ambient.error());
    if (Ex<void> ok = CheckInRange(*ambient, 0, 1, "lighting.ambient"); !ok) {
      return tl::unexpected(ok.error());
    }
    scene.lighting.ambient = *ambient;
    if (l.contains("sun")) {
      const json& s = l.at("sun");
      if (Ex<void> keys = CheckKeys(s, "lighting.sun", {"direction", "intensity"}); !keys) {
        return tl::unexpected(keys.error());
      }
      if (s.contains("direction")) {
        const Ex<Eigen::Vector3d> d = ReadVector3(s.at("direction"), "lighting.sun.direction");
        if (!d) return tl::unexpected(d.error());
        if (d->norm() < 1e-9) return Invalid("lighting.sun.direction: must be non-zero");
        scene.lighting.sun_direction = d->normalized();
      }
      const Ex<double> intensity =
          ReadOptional(s, "intensity", "lighting.sun", scene.lighting.sun_intensity);
      if (!intensity) return tl::unexpected(intensity.error());
      if (Ex<void> ok = CheckInRange(*intensity, 0, 1, "lighting.sun.intensity"); !ok) {
        return tl::unexpected(ok.error());
      }
      scene.lighting.sun_intensity = *intensity;
    }
  }
  if (j.contains("floor")) {
    const json& f = j.at("floor");
    if (Ex<void> keys = CheckKeys(f, "floor", {"colour"}); !keys) {
      return tl::unexpected(keys.error());
    }
    if (f.contains("colour")) {
      const Ex<Eigen::Vector3d> c = ReadColour(f.at("colour"), "floor.colour");
      if (!c) return tl::unexpected(c.error());
      scene.floor_colour = *c;
    }
  }
  if (j.contains("objects")) {
    const json& objects = j.at("objects");
    if (!objects.is_array()) return Invalid("objects: must be an array");
    if (objects.size() > kMaxObjects) {
      return Invalid("objects: " + std::to_string(objects.size()) + " objects (at most " + std::to_string(kMaxObjects) +
                     ")");
    }
    for (std::size_t i = 0; i < objects.size(); ++i) {
      Ex<core::SceneObject> o = ReadObject(objects.at(i), "objects[" + std::to_string(i) + "]");
      if (!o) return tl::unexpected(o.error());
      scene.objects.push_back(std::move(*o));
    }
  }

  // Ids: unique; missing ones become "<shape>_<index>" (with a suffix if that is taken).
  std::set<std::string> ids;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const std::string& id = scene.objects[i].id;
    if (id.empty()) continue;
    if (!ids.insert(id).second) {
      return Invalid("objects[" + std::to_string(i) + "].id = \"" + id + "\": duplicate id");
    }
  }
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    core::SceneObject& o = scene.objects[i];
    if (!o.id.empty()) continue;
    std::string id = std::string(ShapeName(o.kind)) + "_" + std::to_string(i);
    while (ids.count(id)) id += "_";
    o.id = id;
    ids.insert(id);
  }

  // Geometry: above the floor, no overlaps, robot free.
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const double z_min = internal::CalcLowestPoint(scene.objects[i]);
    if (z_min < -internal::kOverlapTolerance) {
      return Invalid("objects[" + std::to_string(i) + "] (\"" + scene.objects[i].id +
                     "\"): reaches " + Num(-z_min) + " m below the floor");
    }
  }
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    for (std::size_t k = i + 1; k < scene.objects.size(); ++k) {
      // Fixed objects may touch or overlap (walls meet, a shelf's board rests in its sides):
      // only a free body must not start inside another one.
      if (scene.objects[i].fixed && scene.objects[k].fixed) continue;
      if (internal::ObjectsOverlap(scene.objects[i], scene.objects[k])) {
        return Invalid("objects[" + std::to_string(i) + "] (\"" + scene.objects[i].id +
                       "\") and objects[" + std::to_string(k) + "] (\"" + scene.objects[k].id +
                       "\"): overlap at their start poses");
      }
    }
    if (internal::ObjectsOverlap(internal::MakeChassisObject(scene.robot), scene.objects[i])) {
      return Invalid("objects[" + std::to_string(i) + "] (\"" + scene.objects[i].id +
                     "\"): the robot at its start pose is inside it");
    }
  }
  return scene;
}

core::Expected<void> ValidateObjectPose(const core::SceneObject& object, const Eigen::Isometry3d& X_WO) {
  if (!X_WO.matrix().allFinite()) return Invalid("pose: must be finite");
  if (Ex<void> ok = CheckInWorld(X_WO.translation(), "pose.position"); !ok) return ok;
  core::SceneObject moved = object;
  moved.X_WO = X_WO;
  const double z_min = internal::CalcLowestPoint(moved);
  if (z_min < -internal::kOverlapTolerance) {
    return Invalid("pose: \"" + object.id + "\" would reach " + Num(-z_min) + " m below the floor");
  }
  return {};
}

core::Expected<core::Scene> LoadSceneFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return MakeError(ErrorCode::kNotFound, "scene file \"" + path + "\": cannot be read");
  std::stringstream buffer;
  buffer << in.rdbuf();
  Ex<core::Scene> scene = ParseScene(buffer.str());
  if (!scene) {
    return MakeError(scene.error().code, path + ": " + scene.error().message);
  }
  return scene;
}

std::string SceneToJson(const core::Scene& scene) {
  nlohmann::ordered_json j;
  j["name"] = scene.name;
  j["robot"] = {{"x", scene.robot.x},
                {"y", scene.robot.y},
                {"yaw", scene.robot.yaw},
                {"gripper_offset", scene.gripper_offset}};
  nlohmann::ordered_json objects = nlohmann::ordered_json::array();
  for (const core::SceneObject& o : scene.objects) {
    nlohmann::ordered_json jo;
    if (!o.id.empty()) jo["id"] = o.id;
    jo["shape"] = ShapeName(o.kind);
    if (o.kind != core::ShapeKind::kCompound && !o.parts.empty()) WriteSize(o.parts[0], &jo);
    WritePose(o.X_WO, &jo);
    jo["colour"] = ColourToHex(o.colour);
    jo["fixed"] = o.fixed;
    if (!o.fixed) jo["mass"] = o.mass;
    jo["friction"] = o.friction;
    if (o.kind == core::ShapeKind::kCompound) {
      nlohmann::ordered_json parts = nlohmann::ordered_json::array();
      for (const core::ShapePart& p : o.parts) {
        nlohmann::ordered_json jp;
        jp["shape"] = ShapeName(p.kind);
        WriteSize(p, &jp);
        WritePose(p.X_OS, &jp);
        parts.push_back(jp);
      }
      jo["parts"] = parts;
    }
    objects.push_back(jo);
  }
  j["objects"] = objects;
  j["lighting"] = {{"ambient", scene.lighting.ambient},
                   {"sun",
                    {{"direction", ToJson(scene.lighting.sun_direction)},
                     {"intensity", scene.lighting.sun_intensity}}}};
  j["floor"] = {{"colour", ColourToHex(scene.floor_colour)}};
  return j.dump(2);
}

}  // namespace youbot::hw
