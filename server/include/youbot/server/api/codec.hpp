#pragma once
#include <initializer_list>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <tl/expected.hpp>

#include "youbot/core/types.hpp"
#include "youbot/server/api/router.hpp"

namespace youbot::server::codec {

/// A value read from a request, or the ready error response (400 invalid_json, or 422
/// invalid_request with details.field naming the offending field).
template <typename T>
using Read = tl::expected<T, ApiResponse>;

/// Largest nesting of arrays/objects accepted in a request body.
inline constexpr int kMaxJsonDepth = 32;
/// Nesting depth of a JSON text, counted outside strings: a cheap guard before the real parse.
int JsonDepth(const std::string& text);

/// Parses a request body that must be a JSON object (an empty body reads as {} when
/// `empty_ok`). Malformed JSON, invalid UTF-8 and nesting deeper than kMaxJsonDepth → 400
/// invalid_json; valid JSON that is not an object → 422.
Read<nlohmann::json> ParseObject(const std::string& body, bool empty_ok = false);

/// 422 invalid_request naming `field`.
ApiResponse InvalidField(const std::string& field, const std::string& message);

/// 422 when `object` has a key outside `allowed` (typos must not be silently ignored).
std::optional<ApiResponse> RejectUnknownKeys(const nlohmann::json& object, const std::string& where,
                                             std::initializer_list<const char*> allowed);

/// A finite number in [lo, hi]; absent → `fallback` when given, else 422.
Read<double> ReadNumber(const nlohmann::json& object, const std::string& key,
                        std::optional<double> fallback, double lo = -1e9, double hi = 1e9,
                        const std::string& where = "");

/// An array of exactly n finite numbers.
Read<Eigen::VectorXd> ReadArray(const nlohmann::json& object, const std::string& key, int n,
                                const std::string& where = "");

/// {"position":[3] [m], "rpy":[3] [rad]} or {"position", "rotation":[[3],[3],[3]]} (a proper
/// rotation within 1e-6).
Read<Eigen::Isometry3d> ReadPose(const nlohmann::json& object, const std::string& key);

/// {"x","y","yaw"} [m, m, rad]; absent → identity.
Read<core::Pose2d> ReadPose2d(const nlohmann::json& object, const std::string& key);

/// {"position":[3], "rotation":[[3],[3],[3]], "rpy":[3]}.
nlohmann::json ToJson(const Eigen::Isometry3d& X);
nlohmann::json ToJson(const core::Pose2d& X);
nlohmann::json ToJson(const Eigen::VectorXd& v);

/// The response for a JSON body.
ApiResponse Ok(nlohmann::json body, http::status status = http::status::ok);

/// Query parameter as a finite number, or 422 naming it.
Read<std::optional<double>> QueryNumber(const ApiRequest& request, const std::string& key, double lo,
                                        double hi);

}  // namespace youbot::server::codec
