#include "youbot/server/net/http_server.hpp"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <boost/asio/ip/tcp.hpp>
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

std::string UrlDecode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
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

std::string BearerToken(const http::request<http::string_body>& req,
                        const std::map<std::string, std::string>& query) {
  const auto it = req.find(http::field::authorization);
  if (it != req.end()) {
    const std::string value(it->value());
    const std::string prefix = "Bearer ";
    if (value.size() > prefix.size() && std::equal(prefix.begin(), prefix.end(), value.begin(),
                                                   [](char a, char b) { return std::tolower(a) == std::tolower(b); })) {
      return value.substr(prefix.size());
    }
    return value;  // malformed header: treated as a (wrong) token
  }
  const auto q = query.find("token");
  return q == query.end() ? std::string() : q->second;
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

struct HttpServer::Impl : std::enable_shared_from_this<HttpServer::Impl> {
  Impl(net::io_context& ioc, HttpServerConfig config, const Router& router, Auth& auth)
      : ioc(ioc), config(std::move(config)), router(router), auth(auth), acceptor(net::make_strand(ioc)) {}

  net::io_context& ioc;
  HttpServerConfig config;
  const Router& router;
  Auth& auth;
  tcp::acceptor acceptor;
  UpgradeHandler upgrade;
  RequestObserver observer;
  std::atomic<bool> stopped{false};

  void Accept();
  http::response<http::string_body> Handle(http::request<http::string_body>& req, const std::string& client,
                                           bool* upgrade_ok, Role* role_out);
  http::response<http::string_body> ServeStatic(const http::request<http::string_body>& req,
                                                const std::string& path);
};

namespace {

http::response<http::string_body> ToBeast(const ApiResponse& r, unsigned version, bool keep_alive) {
  http::response<http::string_body> res{r.status, version};
  res.set(http::field::server, "youbot-server");
  if (!r.content_type.empty()) {
    res.set(http::field::content_type, r.content_type);
    res.body() = r.raw;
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

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, std::shared_ptr<HttpServer::Impl> server)
      : stream_(std::move(socket)), server_(std::move(server)) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    client_ = ec ? "unknown" : ep.address().to_string();
  }

  void Run() { net::dispatch(stream_.get_executor(), beast::bind_front_handler(&Session::Read, shared_from_this())); }

 private:
  void Read() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(server_->config.header_limit));
    parser_->body_limit(server_->config.body_limit);
    stream_.expires_after(first_ ? server_->config.read_timeout : server_->config.idle_timeout);
    first_ = false;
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
          Write(ToBeast(ErrorResponse(http::status::bad_request, "bad_request", "malformed HTTP request"), 11, false));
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
    if (server_->observer) {
      const std::string target(req.target());
      server_->observer(std::string(req.method_string()), target.substr(0, target.find('?')),
                        res.result_int(),
                        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    if (upgrade_ok && server_->upgrade) {
      stream_.expires_never();
      server_->upgrade(std::move(stream_), std::move(req), role);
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
  std::string client_;
  bool first_ = true;
};

}  // namespace

http::response<http::string_body> HttpServer::Impl::ServeStatic(const http::request<http::string_body>& req,
                                                                 const std::string& path) {
  namespace fs = std::filesystem;
  auto not_found = [&] {
    return ToBeast(ErrorResponse(http::status::not_found, "not_found", "no such file: " + path), req.version(),
                   req.keep_alive());
  };
  if (config.web_dir.empty() || path.find("..") != std::string::npos || path.find('\0') != std::string::npos) {
    return not_found();
  }
  fs::path file = fs::path(config.web_dir) / (path == "/" ? "index.html" : path.substr(1));
  std::error_code ec;
  if (fs::is_directory(file, ec)) file /= "index.html";
  std::ifstream in(file, std::ios::binary);
  if (!in) return not_found();
  std::ostringstream content;
  content << in.rdbuf();
  ApiResponse r;
  r.content_type = MimeType(file.string());
  r.raw = content.str();
  auto res = ToBeast(r, req.version(), req.keep_alive());
  res.set(http::field::cache_control, "no-cache");
  return res;
}

http::response<http::string_body> HttpServer::Impl::Handle(http::request<http::string_body>& req,
                                                           const std::string& client, bool* upgrade_ok,
                                                           Role* role_out) {
  const std::string target(req.target());
  const size_t qpos = target.find('?');
  ApiRequest api;
  api.method = req.method();
  api.path = target.substr(0, qpos);
  if (qpos != std::string::npos) api.query = ParseQuery(target.substr(qpos + 1));
  api.body = std::move(req.body());
  if (const auto id = req.find("X-Client-Id"); id != req.end() && !id->value().empty()) {
    api.client_id = std::string(id->value()).substr(0, 64);
  } else if (const auto q = api.query.find("client"); q != api.query.end() && !q->second.empty()) {
    api.client_id = q->second.substr(0, 64);
  }

  const bool is_api = api.path.rfind("/api/", 0) == 0 || api.path == "/metrics";
  if (!is_api) {
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      return ToBeast(ErrorResponse(http::status::method_not_allowed, "method_not_allowed", "static files are read-only"),
                     req.version(), req.keep_alive());
    }
    return ServeStatic(req, api.path);
  }

  // Browsers: a cross-site page must not drive the robot with a token it found.
  const auto origin = req.find(http::field::origin);
  if (origin != req.end()) {
    const std::string o(origin->value());
    const auto host = req.find(http::field::host);
    const bool same = host != req.end() && (o == "http://" + std::string(host->value()) ||
                                            o == "https://" + std::string(host->value()));
    const bool listed = std::find(config.allowed_origins.begin(), config.allowed_origins.end(), o) !=
                        config.allowed_origins.end();
    if (!same && !listed) {
      return ToBeast(ErrorResponse(http::status::forbidden, "origin_not_allowed",
                                   "Origin " + o + " is not allowed (start the server with --allow-origin)"),
                     req.version(), false);
    }
  }

  const auto now = std::chrono::steady_clock::now();
  const std::string token = BearerToken(req, api.query);
  if (!token.empty()) {
    api.role = auth.Authenticate(token);
    if (api.role == Role::kNone) {
      // A throttled address gets 429 for every wrong token; a right one still passes, so that
      // a misbehaving script on the same host cannot lock the operator out of the e-stop.
      if (auth.IsThrottled(client, now)) {
        ApiResponse r = ErrorResponse(http::status::too_many_requests, "too_many_requests",
                                      "too many failed logins from this address; retry later");
        r.headers.push_back({"Retry-After", std::to_string(Auth::kWindow.count())});
        return ToBeast(r, req.version(), false);
      }
      auth.RecordFailure(client, now);
    }
  }
  if (!token.empty() && api.role == Role::kNone && api.path != "/api/v1/health") {
    ApiResponse r = ErrorResponse(http::status::unauthorized, "unauthorized", "the token is not valid");
    r.headers.push_back({"WWW-Authenticate", "Bearer error=\"invalid_token\""});
    return ToBeast(r, req.version(), req.keep_alive());
  }
  *role_out = api.role;

  if (beast::websocket::is_upgrade(req)) {
    if (api.path != "/api/v1/stream" || !upgrade) {
      return ToBeast(ErrorResponse(http::status::not_found, "not_found", "no WebSocket at " + api.path),
                     req.version(), false);
    }
    if (api.role == Role::kNone) {  // rejected before the handshake completes
      return ToBeast(ErrorResponse(http::status::unauthorized, "unauthorized", "a valid token is required"),
                     req.version(), false);
    }
    req.body() = std::move(api.body);
    *upgrade_ok = true;
    return {};
  }
  const ApiResponse r = router.Dispatch(std::move(api));
  return ToBeast(r, req.version(), req.keep_alive());
}

void HttpServer::Impl::Accept() {
  acceptor.async_accept(net::make_strand(ioc), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    if (self->stopped) return;
    if (ec) {
      Fail(ec, "accept");
    } else {
      std::make_shared<Session>(std::move(socket), self)->Run();
    }
    self->Accept();
  });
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
  });
}

}  // namespace youbot::server
