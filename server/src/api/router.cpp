#include "youbot/server/api/router.hpp"

#include <exception>
#include <iostream>
#include <string_view>

#include "youbot/server/api/error_response.hpp"

namespace youbot::server {
namespace {

// The non-empty segments between slashes (views into `path`: no copies on the request's way).
std::vector<std::string_view> Split(std::string_view path) {
  std::vector<std::string_view> parts;
  std::size_t at = 0;
  while (at < path.size()) {
    std::size_t end = path.find('/', at);
    if (end == std::string_view::npos) end = path.size();
    if (end > at) parts.push_back(path.substr(at, end - at));
    at = end + 1;
  }
  return parts;
}

bool IsCapture(const std::string& p) { return p.size() > 2 && p.front() == '{' && p.back() == '}'; }

bool Match(const std::vector<std::string>& pattern, const std::vector<std::string_view>& path) {
  if (pattern.size() != path.size()) return false;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (!IsCapture(pattern[i]) && pattern[i] != path[i]) return false;
  }
  return true;
}

std::map<std::string, std::string> Captures(const std::vector<std::string>& pattern,
                                            const std::vector<std::string_view>& path) {
  std::map<std::string, std::string> captures;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (IsCapture(pattern[i])) captures[pattern[i].substr(1, pattern[i].size() - 2)] = std::string(path[i]);
  }
  return captures;
}

}  // namespace

void Router::Add(http::verb method, const std::string& pattern, Access access, Handler handler) {
  std::vector<std::string> segments;
  for (std::string_view part : Split(pattern)) segments.emplace_back(part);
  routes_.push_back({method, std::move(segments), pattern, access, std::move(handler)});
}

std::vector<Router::RouteInfo> Router::Routes() const {
  std::vector<RouteInfo> out;
  for (const Route& r : routes_) out.push_back({r.method, r.pattern, r.access});
  return out;
}

ApiResponse Router::Dispatch(ApiRequest request) const {
  const std::vector<std::string_view> segments = Split(request.path);
  bool path_known = false;
  for (const Route& route : routes_) {
    if (!Match(route.segments, segments)) continue;
    path_known = true;
    if (route.method != request.method) continue;
    if (route.access != Access::kOpen && request.role == Role::kNone) {
      ApiResponse r = ErrorResponse(http::status::unauthorized, "unauthorized",
                                    "a valid token is required (Authorization: Bearer TOKEN)");
      r.headers.push_back({"WWW-Authenticate", "Bearer"});
      return r;
    }
    if (route.access == Access::kOperator && request.role != Role::kOperator) {
      return ErrorResponse(http::status::forbidden, "forbidden",
                           "this operation needs the operator token; the viewer token is read-only");
    }
    request.path_params = Captures(route.segments, segments);
    try {
      return route.handler(request);
    } catch (const std::exception& e) {
      std::cerr << "{\"level\":\"error\",\"msg\":\"handler threw\",\"path\":\"" << route.pattern
                << "\",\"what\":" << nlohmann::json(std::string(e.what())).dump(-1, ' ', false,
                                                   nlohmann::json::error_handler_t::replace)
                << "}" << std::endl;
      return ErrorResponse(http::status::internal_server_error, "internal",
                           "internal error; the server log has the details");
    }
  }
  if (path_known) {
    return ErrorResponse(http::status::method_not_allowed, "method_not_allowed",
                         std::string(http::to_string(request.method)) + " is not allowed on " +
                             request.path);
  }
  return ErrorResponse(http::status::not_found, "not_found", "no such resource: " + request.path);
}

}  // namespace youbot::server
