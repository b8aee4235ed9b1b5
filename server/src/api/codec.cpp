#include "youbot/server/api/codec.hpp"

#include <cmath>
#include <set>

#include "youbot/core/frames.hpp"
#include "youbot/server/api/error_response.hpp"

namespace youbot::server::codec {
namespace {

using nlohmann::json;

std::string Join(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

}  // namespace

int JsonDepth(const std::string& text) {
  int depth = 0, max_depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') max_depth = std::max(max_depth, ++depth);
    else if (c == ']' || c == '}') --depth;
  }
  return max_depth;
}

ApiResponse InvalidField(const std::string& field, const std::string& message) {
  return ErrorResponse(http::status::unprocessable_entity, "invalid_request", field + ": " + message,
                       {{"field", field}});
}

Read<json> ParseObject(const std::string& body, bool empty_ok) {
  if (body.empty() && empty_ok) return json::object();
  if (JsonDepth(body) > kMaxJsonDepth) {
    return tl::unexpected(ErrorResponse(http::status::bad_request, "invalid_json",
                                        "JSON nested deeper than " + std::to_string(kMaxJsonDepth)));
  }
  json parsed = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) {
    return tl::unexpected(ErrorResponse(http::status::bad_request, "invalid_json",
                                        "the body is not valid JSON (UTF-8)"));
  }
  if (!parsed.is_object()) {
    return tl::unexpected(InvalidField("body", "must be a JSON object"));
  }
  return parsed;
}

std::optional<ApiResponse> RejectUnknownKeys(const json& object, const std::string& where,
                                             std::initializer_list<const char*> allowed) {
  const std::set<std::string> ok(allowed.begin(), allowed.end());
  for (const auto& item : object.items()) {
    if (!ok.count(item.key())) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      return InvalidField(Join(where, item.key()), "unknown field (expected one of: " + list + ")");
    }
  }
  return std::nullopt;
}

Read<double> ReadNumber(const json& object, const std::string& key, std::optional<double> fallback,
                        double lo, double hi, const std::string& where) {
  const auto it = object.find(key);
  if (it == object.end()) {
    if (fallback) return *fallback;
    return tl::unexpected(InvalidField(Join(where, key), "required"));
  }
  if (!it->is_number()) return tl::unexpected(InvalidField(Join(where, key), "must be a number"));
  const double v = it->get<double>();
  if (!std::isfinite(v)) return tl::unexpected(InvalidField(Join(where, key), "must be finite"));
  if (v < lo || v > hi) {
    return tl::unexpected(InvalidField(Join(where, key), "must be within [" + std::to_string(lo) +
                                                             ", " + std::to_string(hi) + "]"));
  }
  return v;
}

Read<Eigen::VectorXd> ReadArray(const json& object, const std::string& key, int n,
                                const std::string& where) {
  const auto it = object.find(key);
  const std::string field = Join(where, key);
  if (it == object.end()) return tl::unexpected(InvalidField(field, "required"));
  if (!it->is_array() || static_cast<int>(it->size()) != n) {
    return tl::unexpected(InvalidField(field, "must be an array of " + std::to_string(n) + " numbers"));
  }
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) {
    const json& e = (*it)[i];
    if (!e.is_number() || !std::isfinite(e.get<double>())) {
      return tl::unexpected(InvalidField(field + "[" + std::to_string(i) + "]", "must be a finite number"));
    }
    v[i] = e.get<double>();
  }
  return v;
}

Read<Eigen::Isometry3d> ReadPose(const json& object, const std::string& key) {
  const auto it = object.find(key);
  if (it == object.end()) return tl::unexpected(InvalidField(key, "required"));
  if (!it->is_object()) return tl::unexpected(InvalidField(key, "must be an object"));
  if (auto bad = RejectUnknownKeys(*it, key, {"position", "rpy", "rotation"})) {
    return tl::unexpected(*bad);
  }
  const auto position = ReadArray(*it, "position", 3, key);
  if (!position) return tl::unexpected(position.error());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = *position;
  if (it->contains("rotation")) {
    const json& rows = (*it)["rotation"];
    if (!rows.is_array() || rows.size() != 3) {
      return tl::unexpected(InvalidField(key + ".rotation", "must be 3 rows of 3 numbers"));
    }
    for (int r = 0; r < 3; ++r) {
      json row_holder = {{"row", rows[r]}};
      const auto row = ReadArray(row_holder, "row", 3, key + ".rotation[" + std::to_string(r) + "]");
      if (!row) return tl::unexpected(row.error());
      X.linear().row(r) = row->transpose();
    }
    const Eigen::Matrix3d& R = X.linear();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
        R.determinant() < 0) {
      return tl::unexpected(InvalidField(key + ".rotation", "must be a rotation matrix (orthonormal, det +1)"));
    }
  } else {
    const auto rpy = ReadArray(*it, "rpy", 3, key);
    if (!rpy) return tl::unexpected(rpy.error());
    X.linear() = core::MakeRotationFromRpy(*rpy);
  }
  return X;
}

Read<core::Pose2d> ReadPose2d(const json& object, const std::string& key) {
  const auto it = object.find(key);
  if (it == object.end()) return core::Pose2d{};
  if (!it->is_object()) return tl::unexpected(InvalidField(key, "must be an object {x, y, yaw}"));
  if (auto bad = RejectUnknownKeys(*it, key, {"x", "y", "yaw"})) return tl::unexpected(*bad);
  core::Pose2d p;
  const auto x = ReadNumber(*it, "x", 0.0, -1e4, 1e4, key);
  if (!x) return tl::unexpected(x.error());
  const auto y = ReadNumber(*it, "y", 0.0, -1e4, 1e4, key);
  if (!y) return tl::unexpected(y.error());
  const auto yaw = ReadNumber(*it, "yaw", 0.0, -100, 100, key);
  if (!yaw) return tl::unexpected(yaw.error());
  p.x = *x;
  p.y = *y;
  p.yaw = *yaw;
  return p;
}

json ToJson(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d& R = X.linear();
  json rotation = json::array();
  for (int r = 0; r < 3; ++r) rotation.push_back({R(r, 0), R(r, 1), R(r, 2)});
  const Eigen::Vector3d rpy = core::CalcRpy(R);
  const Eigen::Vector3d& p = X.translation();
  return {{"position", {p.x(), p.y(), p.z()}}, {"rotation", rotation}, {"rpy", {rpy.x(), rpy.y(), rpy.z()}}};
}

json ToJson(const core::Pose2d& X) { return {{"x", X.x}, {"y", X.y}, {"yaw", X.yaw}}; }

json ToJson(const Eigen::VectorXd& v) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

ApiResponse Ok(json body, http::status status) {
  ApiResponse r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

Read<std::optional<double>> QueryNumber(const ApiRequest& request, const std::string& key, double lo,
                                        double hi) {
  const auto it = request.query.find(key);
  if (it == request.query.end()) return std::optional<double>{};
  try {
    size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used != it->second.size() || !std::isfinite(v) || v < lo || v > hi) throw std::invalid_argument("");
    return std::optional<double>(v);
  } catch (const std::exception&) {
    return tl::unexpected(InvalidField(key, "query parameter must be a number within [" +
                                               std::to_string(lo) + ", " + std::to_string(hi) + "]"));
  }
}

}  // namespace youbot::server::codec
