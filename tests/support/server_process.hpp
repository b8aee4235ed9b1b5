#pragma once
// Starts the real youbot-server binary on an ephemeral loopback port and talks to it over real
// sockets, for integration tests.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

namespace youbot::test {

inline std::string MakeTempDir(const std::string& prefix) {
  std::random_device rd;
  const auto dir = std::filesystem::temp_directory_path() /
                   (prefix + "-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(dir);
  return dir.string();
}

struct HttpReply {
  unsigned status = 0;
  std::string body;
  std::map<std::string, std::string> headers;
  nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
};

/// One HTTP/1.1 request on a fresh connection.
inline HttpReply Request(int port, const std::string& method, const std::string& target,
                         const std::string& body = "", const std::string& token = "",
                         const std::vector<std::pair<std::string, std::string>>& extra = {}) {
  namespace beast = boost::beast;
  namespace http = beast::http;
  boost::asio::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.connect(boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
  stream.expires_after(std::chrono::seconds(30));
  http::request<http::string_body> req{http::string_to_verb(method), target, 11};
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  for (const auto& [k, v] : extra) req.set(k, v);
  if (!body.empty()) req.set(http::field::content_type, "application/json");
  req.body() = body;
  req.prepare_payload();
  // A server that refuses early (413 on an oversized body) answers and closes while the body is
  // still being written: the write then fails with a broken pipe or a reset, and the answer is
  // already waiting to be read.
  beast::error_code write_error;
  http::write(stream, req, write_error);
  if (write_error && write_error != boost::asio::error::broken_pipe &&
      write_error != boost::asio::error::connection_reset) {
    throw beast::system_error(write_error);
  }
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(64 << 20);
  http::read(stream, buffer, parser);
  HttpReply reply;
  reply.status = parser.get().result_int();
  reply.body = parser.get().body();
  for (const auto& field : parser.get()) reply.headers[std::string(field.name_string())] = std::string(field.value());
  beast::error_code ec;
  stream.socket().shutdown(boost::asio::ip::tcp::socket::shutdown_both, ec);
  return reply;
}

/// Sends raw bytes and returns what came back until the server closed (or timeout).
inline std::string RawExchange(int port, const std::string& bytes, int timeout_ms = 5000) {
  boost::asio::io_context ioc;
  boost::beast::tcp_stream stream(ioc);
  stream.connect(boost::asio::ip::tcp::endpoint(boost::asio::ip::make_address("127.0.0.1"), port));
  stream.expires_after(std::chrono::milliseconds(timeout_ms));
  boost::beast::error_code ec;
  boost::asio::write(stream, boost::asio::buffer(bytes), ec);
  std::string out;
  char buf[4096];
  for (;;) {
    const size_t n = stream.read_some(boost::asio::buffer(buf), ec);
    out.append(buf, n);
    if (ec) break;
  }
  return out;
}

/// The youbot-server binary as a child process.
class ServerProcess {
 public:
  ServerProcess() = default;
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;
  ~ServerProcess() { Kill(); }

  /// Starts `youbot-server --port 0 <args>` and waits for its start line.
  bool Start(std::vector<std::string> args, std::chrono::seconds timeout = std::chrono::seconds(60)) {
    int out_pipe[2];
    if (::pipe(out_pipe) != 0) return false;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out_pipe[1], STDOUT_FILENO);
      ::close(out_pipe[0]);
      ::close(out_pipe[1]);
      std::vector<std::string> full = {std::string(YOUBOT_BINARY_DIR) + "/bin/youbot-server", "--port", "0"};
      full.insert(full.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& a : full) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      std::_Exit(127);
    }
    ::close(out_pipe[1]);
    out_fd_ = out_pipe[0];
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string line;
    while (std::chrono::steady_clock::now() < deadline) {
      char c;
      const ssize_t n = ::read(out_fd_, &c, 1);
      if (n <= 0) return false;  // exited before printing
      if (c == '\n') break;
      line += c;
    }
    start_line_ = line;
    const std::string marker = "listening on http://";
    if (line.rfind(marker, 0) != 0) return false;
    const size_t colon = line.find(':', marker.size());
    const size_t slash = line.find('/', colon);
    port_ = std::stoi(line.substr(colon + 1, slash - colon - 1));
    const size_t tok = line.find("?token=");
    if (tok != std::string::npos) token_ = line.substr(tok + 7);
    return true;
  }

  /// Sends a signal and waits for the exit; returns the exit status (or -signal).
  int Stop(int sig = SIGTERM, std::chrono::seconds timeout = std::chrono::seconds(30)) {
    if (pid_ <= 0) return exit_status_;
    ::kill(pid_, sig);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
        if (out_fd_ >= 0) ::close(out_fd_);
        out_fd_ = -1;
        return exit_status_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    Kill();
    return 999;  // did not stop in time
  }

  /// Reads the rest of stdout after the server exited.
  std::string RemainingStdout() {
    std::string out;
    if (out_fd_ < 0) return out;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(out_fd_, buf, sizeof buf)) > 0) out.append(buf, n);
    return out;
  }

  void Kill() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int status;
      ::waitpid(pid_, &status, 0);
      pid_ = -1;
    }
    if (out_fd_ >= 0) ::close(out_fd_);
    out_fd_ = -1;
  }

  int port() const { return port_; }
  const std::string& token() const { return token_; }
  const std::string& start_line() const { return start_line_; }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  int port_ = 0;
  int exit_status_ = -1;
  std::string token_;
  std::string start_line_;
};

}  // namespace youbot::test
