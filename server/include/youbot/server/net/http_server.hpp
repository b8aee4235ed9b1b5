#pragma once
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>

#include "youbot/core/error.hpp"
#include "youbot/server/api/auth.hpp"
#include "youbot/server/api/router.hpp"

namespace youbot::server {

struct HttpServerConfig {
  std::string host = "127.0.0.1";
  std::uint16_t port = 8080;  ///< 0 = any free port
  std::string web_dir;        ///< static dashboard files ("" = none)
  std::size_t body_limit = 1 << 20;    ///< [bytes] larger → 413
  std::size_t header_limit = 16 << 10; ///< [bytes] larger → 431
  std::chrono::seconds read_timeout{15};  ///< a request must arrive whole within this
  std::chrono::seconds idle_timeout{60};  ///< keep-alive connection closed after this idle time
  std::vector<std::string> allowed_origins;  ///< browser Origins allowed besides the server's own
};

/// Called for a WebSocket upgrade of /api/v1/stream after authentication; takes the socket.
using UpgradeHandler = std::function<void(boost::beast::tcp_stream&& stream,
                                          boost::beast::http::request<boost::beast::http::string_body>&& req,
                                          Role role)>;

/// Observer of every answered request (metrics): method, route-less path, status, seconds.
using RequestObserver = std::function<void(const std::string& method, const std::string& path,
                                           unsigned status, double seconds)>;

/// The Beast HTTP listener and sessions (chat-multi shape: one strand per session). The REST
/// logic is in Router; this class only moves bytes, enforces limits and authenticates.
class HttpServer {
 public:
  HttpServer(boost::asio::io_context& ioc, HttpServerConfig config, const Router& router, Auth& auth);
  ~HttpServer();

  void set_upgrade_handler(UpgradeHandler handler);
  void set_request_observer(RequestObserver observer);

  /// Binds and starts accepting. @returns the bound port, or kHardwareFault naming the failure.
  core::Expected<std::uint16_t> Listen();

  /// Stops accepting (open sessions finish their current request).
  void Stop();

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

/// Splits "a=1&b=x%20y" into decoded pairs.
std::map<std::string, std::string> ParseQuery(const std::string& query);

}  // namespace youbot::server
