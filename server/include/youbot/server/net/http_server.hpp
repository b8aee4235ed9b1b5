#pragma once
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string_view>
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
  std::vector<std::string> allowed_hosts;    ///< Host names allowed besides IP literals, localhost,
                                             ///< `host` and the hosts of allowed_origins (DNS rebinding)
  std::size_t static_file_limit = 8 << 20;   ///< [bytes] larger files of web_dir are not served
  std::size_t static_total_limit = 64 << 20; ///< [bytes] of web_dir held in memory at most
  /// Open connections (HTTP and WebSocket) at most; 0 = the descriptor limit less
  /// `connection_reserve`. At the cap the oldest idle unauthenticated connection is closed first.
  std::size_t max_connections = 0;
  std::size_t connection_reserve = 64;       ///< descriptors kept free for files, the database, logs
};

/// The dashboard's files, read once at start into memory: regular files under the web dir only
/// (no symlinks, devices or FIFOs; none above the size limits). Lookups by URL path can only
/// find what was loaded, so no path reaches outside it.
class StaticFiles {
 public:
  StaticFiles() = default;
  StaticFiles(const std::string& dir, std::size_t file_limit, std::size_t total_limit);
  struct File {
    std::shared_ptr<const std::string> content;
    std::string mime;
  };
  /// "/" → index.html; "/a/" and "/a" (a directory) → a/index.html; percent-decoded.
  const File* Find(const std::string& url_path) const;
  std::size_t size() const { return files_.size(); }
  std::size_t bytes() const { return bytes_; }

 private:
  std::map<std::string, File> files_;  // key: relative path with '/' separators, no leading '/'
  std::size_t bytes_ = 0;
};

/// Whether a Host header value may reach this server (DNS-rebinding guard): IP literals,
/// `localhost`, the listening host and the configured names are allowed; a missing Host is too.
bool HostAllowed(const std::string& host_header, const HttpServerConfig& config);

/// Ambiguous message framing (request smuggling): a Transfer-Encoding that is not exactly
/// "chunked", or one together with Content-Length. Returns the reason, or empty when fine.
std::string FramingError(const boost::beast::http::request_header<>& header);

/// Called for a WebSocket upgrade of /api/v1/stream after authentication; takes the socket.
/// `slot` counts the connection against the cap until the session drops it.
using UpgradeHandler = std::function<void(boost::beast::tcp_stream&& stream,
                                          boost::beast::http::request<boost::beast::http::string_body>&& req,
                                          Role role, std::shared_ptr<void> slot)>;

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

  /// Parses `bytes` as one connection's requests with the server's limits and framing rules and
  /// answers each as a session would (without a socket; upgrades get no answer). For fuzzing.
  std::string AnswerBytes(std::string_view bytes);

  struct Stats {
    std::size_t open = 0, cap = 0;
    std::uint64_t evicted = 0, refused = 0, accept_errors = 0;
  };
  Stats stats() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

/// Splits "a=1&b=x%20y" into decoded pairs.
std::map<std::string, std::string> ParseQuery(const std::string& query);

}  // namespace youbot::server
