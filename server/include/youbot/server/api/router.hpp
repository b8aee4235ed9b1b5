#pragma once
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <boost/beast/http/status.hpp>
#include <boost/beast/http/verb.hpp>
#include <nlohmann/json.hpp>

namespace youbot::server {

namespace http = boost::beast::http;

/// Who is calling (from the bearer token).
enum class Role { kNone, kViewer, kOperator };

/// Transport-free view of one REST call; http_session converts to and from Beast.
struct ApiRequest {
  http::verb method = http::verb::get;
  std::string path;                                 ///< without the query string
  std::map<std::string, std::string> query;         ///< decoded ?k=v pairs
  std::map<std::string, std::string> path_params;   ///< {id} captures, filled by Dispatch
  std::string body;                                 ///< raw body (JSON parsed by the handler)
  Role role = Role::kNone;
  std::string client_id = "anonymous";              ///< X-Client-Id header (control lease owner)
  std::string if_none_match;                        ///< If-None-Match header ("" = none)
  std::chrono::steady_clock::time_point received = std::chrono::steady_clock::now();  ///< request parsed
};

struct ApiResponse {
  http::status status = http::status::ok;
  nlohmann::json body;        ///< sent as JSON unless content_type is set
  std::string content_type;   ///< non-empty: `raw` is sent with this type (images, clouds)
  std::string raw;
  std::shared_ptr<const std::string> shared;  ///< if set, sent instead of `raw` (bytes kept elsewhere)
  std::vector<std::pair<std::string, std::string>> headers;
  bool close = false;         ///< close the connection after this answer
};

using Handler = std::function<ApiResponse(const ApiRequest&)>;

/// Who may call a route. Open: no token (health). Viewer: any valid token. Operator: the
/// operator token only (control). EStop: any valid token (safety beats roles).
enum class Access { kOpen, kViewer, kOperator };

class Router {
 public:
  /// `pattern` is an exact path whose segments may be `{name}` captures.
  void Add(http::verb method, const std::string& pattern, Access access, Handler handler);

  /// 404 if no pattern matches, 405 if only the verb differs, 401/403 by Access. Catches
  /// std::exception from a handler and answers 500 "internal": the only catch of handler code.
  ApiResponse Dispatch(ApiRequest request) const;

  /// Every (method, pattern, access) registered, for the auth-matrix test and the docs.
  struct RouteInfo {
    http::verb method;
    std::string pattern;
    Access access;
  };
  std::vector<RouteInfo> Routes() const;

 private:
  struct Route {
    http::verb method;
    std::vector<std::string> segments;
    std::string pattern;
    Access access;
    Handler handler;
  };
  std::vector<Route> routes_;
};

}  // namespace youbot::server
