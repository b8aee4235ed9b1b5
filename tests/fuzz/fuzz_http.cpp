// The HTTP request path: raw bytes of one connection → Beast's parser with the server's limits
// and framing rules → Host/Origin checks → authentication → the router and the codec (the
// kinematics routes parse every kind of body field) or the static files, as a session answers.
// Invariant: every answer is an HTTP/1.x response; nothing crashes, hangs or reads outside web/.
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>
#include <string_view>

#include <boost/asio/io_context.hpp>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/server/api/auth.hpp"
#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/kinematics_handlers.hpp"
#include "youbot/server/api/router.hpp"
#include "youbot/server/net/http_server.hpp"

namespace {

using namespace youbot::server;

HttpServer& Server() {
  static boost::asio::io_context ioc;
  static const youbot::engine::ArmModel arm = youbot::engine::MakeYoubotArmModel();
  static Router router = [] {
    Router r;
    r.Add(http::verb::get, "/api/v1/health", Access::kOpen,
          [](const ApiRequest&) { return codec::Ok({{"status", "ok"}}); });
    RegisterKinematicsRoutes(r, arm);
    return r;
  }();
  static Auth auth("fuzz-operator-token", "fuzz-viewer-token");
  static HttpServer* server = [] {
    HttpServerConfig config;
    config.web_dir = YOUBOT_WEB_DIR;
    config.allowed_origins = {"http://allowed.example"};
    return new HttpServer(ioc, config, router, auth);  // lives as long as the process
  }();
  return *server;
}

}  // namespace

// A line of a file outside web/ that no answer may hold unless the request itself did (an error
// message may echo the path it was asked for).
const std::string& Secret() {
  static const std::string line = [] {
    std::ifstream in("/etc/passwd");
    std::string first;
    std::getline(in, first);
    return first;
  }();
  return line;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const std::string out = Server().AnswerBytes(in);
  if (!out.empty() && out.rfind("HTTP/1.", 0) != 0) std::abort();
  if (!Secret().empty() && out.find(Secret()) != std::string::npos && in.find(Secret()) == std::string_view::npos) {
    std::abort();  // /etc/passwd came out
  }
  return 0;
}
