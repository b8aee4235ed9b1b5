#include "youbot/server/api/router.hpp"

#include <exception>
#include <iostream>
#include <sstream>

#include "youbot/server/api/error_response.hpp"

namespace youbot::server {
namespace {

std::vector<std::string> Split(const std::string& path) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(path);
  while (std::getline(in, part, '/')) {
    if (!part.empty()) parts.push_back(part);
  }
  return parts;
}

bool Match(const std::vector<std::string>& pattern, const std::vector<std::string>& path,
           std::map<std::string, std::string>* captures) {
  if (pattern.size() != path.size()) return false;
  for (size_t i = 0; i < pattern.size(); ++i) {
    const std::string& p = pattern[i];
    if (p.size() > 2 && p.front() == '{' && p.back() == '}') {
      if (captures) (*captures)[p.substr(1, p.size() - 2)] = path[i];
    } else if (p != path[i]) {
      return false;
    }
  }
  return true;
}

}  // namespace

void Router::Add(http::verb method, const std::string& pattern, Access access, Handler handler) {
  routes_.push_back({method, Split(pattern), pattern, access, std::move(handler)});
}

std::vector<Router::RouteInfo> Router::Routes() const {
  std::vector<RouteInfo> out;
  for (const Route& r : routes_) out.push_back({r.method, r.pattern, r.access});
  return out;
}

ApiResponse Router::Dispatch(ApiRequest request) const {
  const std::vector<std::string> segments = Split(request.path);
  bool path_known = false;
  for (const Route& route : routes_) {
    std::map<std::string, std::string> captures;
    if (!Match(route.segments, segments, &captures)) continue;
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
    request.path_params = std::move(captures);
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
