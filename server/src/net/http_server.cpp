#include "youbot/server/net/http_server.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <list>
#include <optional>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "youbot/server/api/error_response.hpp"

namespace youbot::server {

namespace beast = boost::beast;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

void Fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == beast::errc::not_connected ||
      ec == http::error::end_of_stream || ec == beast::error::timeout || ec == net::error::eof ||
      ec == net::error::connection_reset) {
    return;  // normal ends of a connection
  }
  std::cerr << "{\"level\":\"warn\",\"msg\":\"net\",\"what\":\"" << what << "\",\"error\":\""
            << ec.message() << "\"}" << std::endl;
}

// Percent-decoding; '+' is a space in a query string, a plain '+' in a path.
std::string UrlDecode(const std::string& s, bool plus_is_space = true) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+' && plus_is_space) {
      out += ' ';
    } else if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
               std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

std::string MimeType(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".yaml") return "application/yaml";
  return "application/octet-stream";
}

// The presented token: "Bearer TOKEN" (scheme case-insensitive, RFC 7235), ?token=, or for a
// WebSocket upgrade the offered subprotocol "bearer.TOKEN" (a browser cannot set headers on a
// WebSocket, and a token in its URL is printed in the console when the connection fails); ""
// when none; nullopt when an Authorization header is there but is not a bearer token.
std::optional<std::string> BearerToken(const http::request<http::string_body>& req,
                                       const std::map<std::string, std::string>& query) {
  const auto it = req.find(http::field::authorization);
  if (it != req.end()) {
    const std::string value(it->value());
    const std::string prefix = "Bearer ";
    if (value.size() > prefix.size() && std::equal(prefix.begin(), prefix.end(), value.begin(),
                                                   [](char a, char b) { return std::tolower(a) == std::tolower(b); })) {
      return value.substr(prefix.size());
    }
    return std::nullopt;
  }
  const auto q = query.find("token");
  if (q != query.end()) return q->second;
  if (const auto p = req.find(http::field::sec_websocket_protocol); p != req.end()) {
    const std::string offered(p->value());
    for (size_t at = 0; at <= offered.size();) {
      size_t end = offered.find(',', at);
      if (end == std::string::npos) end = offered.size();
      std::string item = offered.substr(at, end - at);
      item.erase(0, item.find_first_not_of(" \t"));
      item.erase(item.find_last_not_of(" \t") + 1);
      if (item.rfind("bearer.", 0) == 0 && item.size() > 7) return item.substr(7);
      at = end + 1;
    }
  }
  return std::string();
}

}  // namespace

std::map<std::string, std::string> ParseQuery(const std::string& query) {
  std::map<std::string, std::string> out;
  std::istringstream in(query);
  std::string pair;
  while (std::getline(in, pair, '&')) {
    if (pair.empty()) continue;
    const size_t eq = pair.find('=');
    if (eq == std::string::npos) out[UrlDecode(pair)] = "";
    else out[UrlDecode(pair.substr(0, eq))] = UrlDecode(pair.substr(eq + 1));
  }
  return out;
}

// ---------------------------------------------------------------- static files, host, framing

StaticFiles::StaticFiles(const std::string& dir, std::size_t file_limit, std::size_t total_limit) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path root = fs::canonical(dir, ec);
  if (ec || !fs::is_directory(root, ec)) return;
  // The iterator follows no directory symlink; symlink_status sees links as links.
  fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end;
  std::size_t visited = 0;
  for (; !ec && it != end && ++visited < 100000; it.increment(ec)) {
    const fs::file_status st = it->symlink_status(ec);
    if (ec || !fs::is_regular_file(st)) continue;
    const std::uintmax_t size = it->file_size(ec);
    if (ec || size > file_limit || bytes_ + size > total_limit) {
      std::cerr << "{\"level\":\"warn\",\"msg\":\"static file not served (size limit)\",\"bytes\":" << size << "}"
                << std::endl;
      continue;
    }
    std::ifstream in(it->path(), std::ios::binary);
    if (!in) continue;
    std::string content(static_cast<std::size_t>(size), '\0');
    in.read(content.data(), static_cast<std::streamsize>(size));
    if (in.gcount() != static_cast<std::streamsize>(size)) continue;
    const std::string rel = it->path().lexically_relative(root).generic_string();
    bytes_ += content.size();
    files_[rel] = File{std::make_shared<const std::string>(std::move(content)), MimeType(rel)};
  }
}

const StaticFiles::File* StaticFiles::Find(const std::string& url_path) const {
  std::string rel = UrlDecode(url_path, /*plus_is_space=*/false);
  if (rel.empty() || rel[0] != '/') return nullptr;
  rel.erase(0, 1);
  auto find = [&](const std::string& key) -> const File* {
    const auto it = files_.find(key);
    return it == files_.end() ? nullptr : &it->second;
  };
  if (rel.empty()) return find("index.html");
  if (rel.back() == '/') return find(rel + "index.html");
  if (const File* f = find(rel)) return f;
  return find(rel + "/index.html");
}

bool HostAllowed(const std::string& host_header, const HttpServerConfig& config) {
  if (host_header.empty()) return true;  // HTTP/1.0: no browser sends a request without Host
  std::string name;
  if (host_header[0] == '[') {  // [v6]:port
    const size_t close = host_header.find(']');
    if (close == std::string::npos) return false;
    name = host_header.substr(1, close - 1);
  } else {
    name = host_header.substr(0, host_header.rfind(':') == std::string::npos ? host_header.size()
                                                                              : host_header.rfind(':'));
  }
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
  if (name.empty()) return false;
  beast::error_code ec;
  (void)net::ip::make_address(name, ec);
  if (!ec) return true;  // an IP literal cannot be rebound
  if (name == "localhost" || name == config.host) return true;
  for (const std::string& h : config.allowed_hosts) {
    if (name == h) return true;
  }
  for (const std::string& o : config.allowed_origins) {  // scheme://name[:port]
    const size_t scheme = o.find("://");
    if (scheme == std::string::npos) continue;
    std::string rest = o.substr(scheme + 3);
    rest = rest.substr(0, rest.find('/'));
    rest = rest.substr(0, rest.find(':'));
    std::transform(rest.begin(), rest.end(), rest.begin(), [](unsigned char c) { return std::tolower(c); });
    if (name == rest) return true;
  }
  return false;
}

std::string FramingError(const http::request_header<>& header) {
  const auto te = header.find(http::field::transfer_encoding);
  if (te == header.end()) return {};
  std::string v(te->value());
  v.erase(0, v.find_first_not_of(" \t"));
  v.erase(v.find_last_not_of(" \t") + 1);
  std::transform(v.begin(), v.end(), v.begin(), [](unsigned char c) { return std::tolower(c); });
  if (v != "chunked") return "Transfer-Encoding must be exactly \"chunked\"";
  if (header.count(http::field::transfer_encoding) > 1) return "Transfer-Encoding given twice";
  if (header.find(http::field::content_length) != header.end()) {
    return "Transfer-Encoding together with Content-Length";
  }
  return {};
}

// ---------------------------------------------------------------- the server

class Session;

/// Rate-limited warning: at most one line a second, with the count of those held back.
class LogLimiter {
 public:
  void Warn(const std::string& what, const std::string& error) {
    const auto now = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> lock(mutex_);
    if (now - last_ < std::chrono::seconds(1)) {
      ++suppressed_;
      return;
    }
    std::cerr << "{\"level\":\"warn\",\"msg\":\"net\",\"what\":\"" << what << "\",\"error\":\"" << error
              << "\",\"suppressed\":" << suppressed_ << "}" << std::endl;
    suppressed_ = 0;
    last_ = now;
  }

 private:
  std::mutex mutex_;
  std::chrono::steady_clock::time_point last_{};
  std::uint64_t suppressed_ = 0;
};

struct HttpServer::Impl : std::enable_shared_from_this<HttpServer::Impl> {
  Impl(net::io_context& ioc, HttpServerConfig cfg, const Router& router, Auth& auth)
      : ioc(ioc),
        config(std::move(cfg)),
        router(router),
        auth(auth),
        acceptor(net::make_strand(ioc)),
        backoff(acceptor.get_executor()),
        files(config.web_dir.empty() ? StaticFiles() : StaticFiles(config.web_dir, config.static_file_limit,
                                                                   config.static_total_limit)) {
    cap = config.max_connections;
    if (cap == 0) {
      rlimit rl{};
      const std::size_t limit = ::getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY
                                    ? static_cast<std::size_t>(rl.rlim_cur)
                                    : 65536;
      cap = limit > config.connection_reserve + 16 ? limit - config.connection_reserve : 16;
    }
  }

  net::io_context& ioc;
  HttpServerConfig config;
  const Router& router;
  Auth& auth;
  tcp::acceptor acceptor;
  net::steady_timer backoff;
  std::chrono::milliseconds backoff_delay{0};
  StaticFiles files;
  UpgradeHandler upgrade;
  RequestObserver observer;
  std::atomic<bool> stopped{false};
  LogLimiter log;

  // Connections: every HTTP session is listed (oldest first) so that the cap can evict; a
  // WebSocket keeps its slot (counted in `open`) after the session hands it over.
  std::size_t cap = 0;
  std::atomic<std::size_t> open{0};
  std::atomic<std::uint64_t> evicted{0}, refused{0}, accept_errors{0};
  std::mutex sessions_mutex;
  std::list<std::weak_ptr<Session>> sessions;

  void Accept();
  void OnAccept(beast::error_code ec, tcp::socket socket);
  bool MakeRoom();  // evicts one connection; false when none can go
  http::response<http::string_body> Handle(http::request<http::string_body>& req, const std::string& client,
                                           bool* upgrade_ok, Role* role_out);
  http::response<http::string_body> ServeStatic(const http::request<http::string_body>& req,
                                                const std::string& path);
  // The stages of Handle: a refusal, or nullopt to go on.
  std::optional<ApiResponse> CheckHost(const http::request<http::string_body>& req) const;
  std::optional<ApiResponse> CheckOrigin(const http::request<http::string_body>& req) const;
  std::optional<ApiResponse> Authenticate(const http::request<http::string_body>& req,
                                          const std::string& client, ApiRequest* api);
};

namespace {

http::response<http::string_body> ToBeast(const ApiResponse& r, unsigned version, bool keep_alive) {
  http::response<http::string_body> res{r.status, version};
  res.set(http::field::server, "youbot-server");
  if (!r.content_type.empty()) {
    res.set(http::field::content_type, r.content_type);
    res.body() = r.shared ? *r.shared : r.raw;
  } else {
    res.set(http::field::content_type, "application/json");
    res.body() = r.body.is_null() ? std::string("{}")
                                  : r.body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  }
  res.set(http::field::cache_control, "no-store");
  for (const auto& [k, v] : r.headers) res.set(k, v);
  res.keep_alive(keep_alive);
  res.prepare_payload();
  return res;
}

http::response<http::string_body> Refusal(http::status status, const std::string& code, const std::string& message,
                                          unsigned version) {
  return ToBeast(ErrorResponse(status, code, message), version, false);
}

// HEAD: the headers of the GET answer, Content-Length included, and no body.
void StripBodyForHead(http::verb method, http::response<http::string_body>& res) {
  if (method != http::verb::head) return;
  const std::size_t n = res.body().size();
  res.body().clear();
  res.content_length(n);
}

}  // namespace

/// Releases its connection's place under the cap when the last owner (session or WebSocket) ends.
struct ConnectionSlot {
  explicit ConnectionSlot(std::shared_ptr<HttpServer::Impl> s) : server(std::move(s)) { server->open++; }
  ~ConnectionSlot() { server->open--; }
  std::shared_ptr<HttpServer::Impl> server;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, std::shared_ptr<HttpServer::Impl> server)
      : stream_(std::move(socket)), server_(std::move(server)), slot_(std::make_shared<ConnectionSlot>(server_)) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    client_ = ec ? "unknown" : ep.address().to_string();
  }

  void Run() {
    {
      std::lock_guard<std::mutex> lock(server_->sessions_mutex);
      server_->sessions.push_back(weak_from_this());
      self_it_ = std::prev(server_->sessions.end());
      listed_ = true;
    }
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&Session::Read, shared_from_this()));
  }

  ~Session() { Unlist(); }

  /// Whether the cap may close this connection now: it waits for a request (or is unauthenticated).
  bool idle() const { return waiting_; }
  bool authenticated() const { return authenticated_; }

  /// Closes the socket from any thread (eviction). False when it is being evicted already.
  bool Evict() {
    if (evicting_.exchange(true)) return false;
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
      self->stream_.socket().close(ignored);
    });
    return true;
  }

 private:
  void Unlist() {
    std::lock_guard<std::mutex> lock(server_->sessions_mutex);
    if (listed_) {
      server_->sessions.erase(self_it_);
      listed_ = false;
    }
  }

  void Read() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(server_->config.header_limit));
    parser_->body_limit(server_->config.body_limit);
    stream_.expires_after(first_ ? server_->config.read_timeout : server_->config.idle_timeout);
    first_ = false;
    waiting_ = true;
    http::async_read_header(stream_, buffer_, *parser_,
                            beast::bind_front_handler(&Session::OnHeader, shared_from_this()));
  }

  void OnHeader(beast::error_code ec, std::size_t) {
    waiting_ = false;
    if (ec) return OnRead(ec, 0);
    const std::string framing = FramingError(parser_->get().base());
    if (!framing.empty()) {  // smuggling: answer once and close, never read the body as a request
      return Write(Refusal(http::status::bad_request, "bad_request", framing, 11));
    }
    stream_.expires_after(server_->config.read_timeout);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&Session::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t) {
    if (ec == http::error::header_limit || ec == http::error::body_limit) {
      const bool header = ec == http::error::header_limit;
      ApiResponse r = ErrorResponse(header ? http::status::request_header_fields_too_large
                                           : http::status::payload_too_large,
                                    header ? "header_too_large" : "payload_too_large",
                                    header ? "request headers exceed " + std::to_string(server_->config.header_limit) + " bytes"
                                           : "request body exceeds " + std::to_string(server_->config.body_limit) + " bytes");
      Write(ToBeast(r, 11, false));
      return;
    }
    if (ec) {
      if (ec != http::error::end_of_stream && ec != beast::error::timeout) {
        if (ec.category() == http::make_error_code(http::error::bad_target).category()) {
          // Malformed HTTP: answer once and close.
          Write(Refusal(http::status::bad_request, "bad_request", "malformed HTTP request", 11));
          return;
        }
        Fail(ec, "read");
      }
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    http::request<http::string_body> req = parser_->release();
    const auto start = std::chrono::steady_clock::now();
    bool upgrade_ok = false;
    Role role = Role::kNone;
    http::response<http::string_body> res = server_->Handle(req, client_, &upgrade_ok, &role);
    if (role != Role::kNone) authenticated_ = true;
    if (server_->observer) {
      const std::string target(req.target());
      server_->observer(std::string(req.method_string()), target.substr(0, target.find('?')),
                        res.result_int(),
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    if (upgrade_ok && server_->upgrade) {
      Unlist();
      stream_.expires_never();
      server_->upgrade(std::move(stream_), std::move(req), role, slot_);
      return;
    }
    Write(std::move(res));
  }

  void Write(http::response<http::string_body>&& res) {
    auto sp = std::make_shared<http::response<http::string_body>>(std::move(res));
    res_ = sp;
    stream_.expires_after(server_->config.read_timeout);
    http::async_write(stream_, *sp, beast::bind_front_handler(&Session::OnWrite, shared_from_this(), sp->need_eof()));
  }

  void OnWrite(bool close, beast::error_code ec, std::size_t) {
    if (ec) return Fail(ec, "write");
    if (close) {
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      return;
    }
    res_.reset();
    Read();
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<void> res_;
  std::shared_ptr<HttpServer::Impl> server_;
  std::shared_ptr<ConnectionSlot> slot_;
  std::string client_;
  bool first_ = true;
  std::atomic<bool> waiting_{false}, authenticated_{false}, evicting_{false};
  std::list<std::weak_ptr<Session>>::iterator self_it_;
  bool listed_ = false;
};

http::response<http::string_body> HttpServer::Impl::ServeStatic(const http::request<http::string_body>& req,
                                                                 const std::string& path) {
  const StaticFiles::File* f = files.Find(path);
  if (!f) {
    return ToBeast(ErrorResponse(http::status::not_found, "not_found", "no such file: " + path.substr(0, 200)),
                   req.version(), req.keep_alive());
  }
  ApiResponse r;
  r.content_type = f->mime;
  r.shared = f->content;
  auto res = ToBeast(r, req.version(), req.keep_alive());
  res.set(http::field::cache_control, "no-cache");
  return res;
}

// The request pipeline, in this order, each stage answering or passing on:
//   CheckHost → CheckOrigin → ServeStatic (anything outside /api and /metrics) → Authenticate
//   (token → role) → Upgrade (the stream) | Router (which checks the route's access level).
// Host and Origin come first so that a page of another site reaches neither files nor the API.

std::optional<ApiResponse> HttpServer::Impl::CheckHost(const http::request<http::string_body>& req) const {
  const auto host = req.find(http::field::host);
  const std::string value = host == req.end() ? std::string() : std::string(host->value());
  if (HostAllowed(value, config)) return std::nullopt;
  ApiResponse r = ErrorResponse(http::status::forbidden, "host_not_allowed",
                                "Host " + value.substr(0, 100) + " is not allowed (start the server with --allow-host)");
  r.close = true;
  return r;
}

std::optional<ApiResponse> HttpServer::Impl::CheckOrigin(const http::request<http::string_body>& req) const {
  const auto origin = req.find(http::field::origin);
  if (origin == req.end()) return std::nullopt;  // not a browser's cross-site request
  const auto host = req.find(http::field::host);
  const std::string o(origin->value());
  const std::string h = host == req.end() ? std::string() : std::string(host->value());
  const bool same = host != req.end() && (o == "http://" + h || o == "https://" + h);
  const bool listed = std::find(config.allowed_origins.begin(), config.allowed_origins.end(), o) !=
                      config.allowed_origins.end();
  if (same || listed) return std::nullopt;
  ApiResponse r = ErrorResponse(http::status::forbidden, "origin_not_allowed",
                                "Origin " + o.substr(0, 100) + " is not allowed (start the server with --allow-origin)");
  r.close = true;
  return r;
}

std::optional<ApiResponse> HttpServer::Impl::Authenticate(const http::request<http::string_body>& req,
                                                          const std::string& client, ApiRequest* api) {
  const auto now = std::chrono::steady_clock::now();
  const std::optional<std::string> token = BearerToken(req, api->query);
  if (!token) {
    ApiResponse r = ErrorResponse(http::status::unauthorized, "unauthorized",
                                  "the Authorization header must be \"Bearer TOKEN\"");
    r.headers.push_back({"WWW-Authenticate", "Bearer error=\"invalid_request\""});
    return r;
  }
  if (token->empty()) return std::nullopt;  // no token: role none (the router admits open routes)
  api->role = auth.Authenticate(*token);
  if (api->role != Role::kNone) return std::nullopt;
  // A throttled address gets 429 for every wrong token; a right one still passes, so that a
  // misbehaving script on the same host cannot lock the operator out of the e-stop.
  if (auth.IsThrottled(client, now)) {
    ApiResponse r = ErrorResponse(http::status::too_many_requests, "too_many_requests",
                                  "too many failed logins from this address; retry later");
    r.headers.push_back({"Retry-After", std::to_string(Auth::kWindow.count())});
    r.close = true;
    return r;
  }
  auth.RecordFailure(client, now);
  if (api->path == "/api/v1/health") return std::nullopt;  // health answers anyone
  ApiResponse r = ErrorResponse(http::status::unauthorized, "unauthorized", "the token is not valid");
  r.headers.push_back({"WWW-Authenticate", "Bearer error=\"invalid_token\""});
  return r;
}

http::response<http::string_body> HttpServer::Impl::Handle(http::request<http::string_body>& req,
                                                           const std::string& client, bool* upgrade_ok,
                                                           Role* role_out) {
  auto answer = [&](const ApiResponse& r) {
    auto res = ToBeast(r, req.version(), req.keep_alive() && !r.close);
    StripBodyForHead(req.method(), res);
    return res;
  };
  const std::string target(req.target());
  const size_t qpos = target.find('?');
  ApiRequest api;
  api.method = req.method() == http::verb::head ? http::verb::get : req.method();
  api.path = target.substr(0, qpos);
  if (qpos != std::string::npos) api.query = ParseQuery(target.substr(qpos + 1));
  api.body = std::move(req.body());
  if (const auto id = req.find("X-Client-Id"); id != req.end() && !id->value().empty()) {
    api.client_id = std::string(id->value()).substr(0, 64);
  } else if (const auto q = api.query.find("client"); q != api.query.end() && !q->second.empty()) {
    api.client_id = q->second.substr(0, 64);
  }

  if (const auto inm = req.find(http::field::if_none_match); inm != req.end()) {
    api.if_none_match = std::string(inm->value()).substr(0, 1024);
  }
  if (auto refused = CheckHost(req)) return answer(*refused);
  if (auto refused = CheckOrigin(req)) return answer(*refused);
  const bool is_api = api.path.rfind("/api/", 0) == 0 || api.path == "/metrics";
  if (!is_api) {
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      return answer(ErrorResponse(http::status::method_not_allowed, "method_not_allowed", "static files are read-only"));
    }
    auto res = ServeStatic(req, api.path);
    StripBodyForHead(req.method(), res);
    return res;
  }
  if (auto refused = Authenticate(req, client, &api)) return answer(*refused);
  *role_out = api.role;

  if (beast::websocket::is_upgrade(req)) {
    if (api.path != "/api/v1/stream" || !upgrade) {
      ApiResponse r = ErrorResponse(http::status::not_found, "not_found", "no WebSocket at " + api.path);
      r.close = true;
      return answer(r);
    }
    if (api.role == Role::kNone) {  // rejected before the handshake completes
      ApiResponse r = ErrorResponse(http::status::unauthorized, "unauthorized", "a valid token is required");
      r.close = true;
      return answer(r);
    }
    req.body() = std::move(api.body);
    *upgrade_ok = true;
    return {};
  }
  return answer(router.Dispatch(std::move(api)));
}

bool HttpServer::Impl::MakeRoom() {
  std::vector<std::weak_ptr<Session>> listed;
  {
    std::lock_guard<std::mutex> lock(sessions_mutex);
    listed.assign(sessions.begin(), sessions.end());
  }
  // Locked outside the mutex: the last reference to a session may drop here, and its destructor
  // takes the mutex. Oldest first: idle unauthenticated, then idle authenticated (keep-alive),
  // then any unauthenticated one. A new connection is the newest, so a flood evicts its own oldest.
  std::vector<std::shared_ptr<Session>> alive;
  alive.reserve(listed.size());
  for (const auto& w : listed) {
    if (auto s = w.lock()) alive.push_back(std::move(s));
  }
  for (int pass = 0; pass < 3; ++pass) {
    for (const auto& s : alive) {
      const bool fits = pass == 0 ? s->idle() && !s->authenticated()
                        : pass == 1 ? s->idle()
                                    : !s->authenticated();
      if (!fits || !s->Evict()) continue;
      evicted++;
      return true;
    }
  }
  return false;
}

void HttpServer::Impl::Accept() {
  acceptor.async_accept(net::make_strand(ioc), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    self->OnAccept(ec, std::move(socket));
  });
}

void HttpServer::Impl::OnAccept(beast::error_code ec, tcp::socket socket) {
  if (stopped) return;
  if (ec) {
    accept_errors++;
    log.Warn("accept", ec.message());
    // Out of descriptors (or another error): make room and retry later, not in a busy loop.
    if (ec == net::error::no_descriptors || ec.value() == ENFILE || ec.value() == ENOBUFS || ec.value() == ENOMEM) {
      MakeRoom();
    }
    backoff_delay = std::min(std::chrono::milliseconds(1000), std::max(std::chrono::milliseconds(10), backoff_delay * 2));
    backoff.expires_after(backoff_delay);
    backoff.async_wait([self = shared_from_this()](beast::error_code) {
      if (!self->stopped) self->Accept();
    });
    return;
  }
  backoff_delay = std::chrono::milliseconds(0);
  if (open >= cap && !MakeRoom()) {
    refused++;
    log.Warn("accept", "connection cap reached; refused");
    beast::error_code ignored;
    socket.close(ignored);
  } else {
    std::make_shared<Session>(std::move(socket), shared_from_this())->Run();
  }
  Accept();
}

HttpServer::HttpServer(net::io_context& ioc, HttpServerConfig config, const Router& router, Auth& auth)
    : impl_(std::make_shared<Impl>(ioc, std::move(config), router, auth)) {}

HttpServer::~HttpServer() { Stop(); }

void HttpServer::set_upgrade_handler(UpgradeHandler handler) { impl_->upgrade = std::move(handler); }
void HttpServer::set_request_observer(RequestObserver observer) { impl_->observer = std::move(observer); }

core::Expected<std::uint16_t> HttpServer::Listen() {
  beast::error_code ec;
  const auto address = net::ip::make_address(impl_->config.host, ec);
  if (ec) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "--host " + impl_->config.host + ": " + ec.message());
  }
  const tcp::endpoint endpoint(address, impl_->config.port);
  auto& a = impl_->acceptor;
  a.open(endpoint.protocol(), ec);
  if (!ec) a.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) a.bind(endpoint, ec);
  if (!ec) a.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    return core::MakeError(core::ErrorCode::kHardwareFault,
                           "cannot listen on " + impl_->config.host + ":" + std::to_string(impl_->config.port) +
                               ": " + ec.message());
  }
  impl_->Accept();
  return a.local_endpoint().port();
}

void HttpServer::Stop() {
  if (!impl_ || impl_->stopped.exchange(true)) return;
  net::post(impl_->acceptor.get_executor(), [impl = impl_] {
    beast::error_code ignored;
    impl->acceptor.close(ignored);
    impl->backoff.cancel();
  });
}

HttpServer::Stats HttpServer::stats() const {
  return {impl_->open.load(), impl_->cap, impl_->evicted.load(), impl_->refused.load(), impl_->accept_errors.load()};
}

std::string HttpServer::AnswerBytes(std::string_view bytes) {
  std::string out;
  beast::flat_buffer buffer;
  auto put = [&](std::string_view b) {
    if (b.empty()) return;  // memcpy from a null pointer is undefined even for 0 bytes
    auto mb = buffer.prepare(b.size());
    std::memcpy(mb.data(), b.data(), b.size());
    buffer.commit(b.size());
  };
  put(bytes);
  auto serialize = [&](http::response<http::string_body>& res) {
    std::ostringstream os;
    os << res;
    out += os.str();
  };
  for (int n = 0; n < 64 && buffer.size() > 0; ++n) {
    http::request_parser<http::string_body> parser;
    parser.header_limit(static_cast<std::uint32_t>(impl_->config.header_limit));
    parser.body_limit(impl_->config.body_limit);
    parser.eager(false);
    beast::error_code ec;
    std::size_t used = parser.put(buffer.data(), ec);  // the header
    buffer.consume(used);
    if (ec || !parser.is_header_done()) break;
    if (!FramingError(parser.get().base()).empty()) {
      auto res = Refusal(http::status::bad_request, "bad_request", "framing", 11);
      serialize(res);
      break;
    }
    parser.eager(true);
    while (!ec && !parser.is_done() && buffer.size() > 0) {
      used = parser.put(buffer.data(), ec);
      buffer.consume(used);
      if (used == 0) break;
    }
    if (!ec && !parser.is_done()) parser.put_eof(ec);
    if (ec || !parser.is_done()) break;
    http::request<http::string_body> req = parser.release();
    bool upgrade_ok = false;
    Role role = Role::kNone;
    auto res = impl_->Handle(req, "fuzz", &upgrade_ok, &role);
    if (upgrade_ok) break;
    serialize(res);
    if (res.need_eof()) break;
  }
  return out;
}

}  // namespace youbot::server
