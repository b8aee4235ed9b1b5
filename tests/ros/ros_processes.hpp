#pragma once
// Child processes for the ROS tests: Debian's rosmaster on a free port (one per test process, so
// parallel ctest runs never share a master), the youbot-ros-sim stand-in and youbot-server.
// Every child runs in its own process group and is killed (TERM, then KILL) by its destructor,
// so a failing assertion leaves nothing behind.
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/server_process.hpp"

namespace youbot::test {

inline double SteadyNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// A TCP port nobody listens on right now (bind to 0, read it back, close).
inline int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

inline bool CanConnect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  ::close(fd);
  return ok;
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// One child process, stdout and stderr to files.
class Child {
 public:
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() { Stop(); }

  bool Start(const std::vector<std::string>& argv, const std::string& out, const std::string& err) {
    out_ = out;
    pid_ = ::fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      ::setpgid(0, 0);
      if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) std::_Exit(126);
      std::vector<std::string> copy = argv;
      std::vector<char*> args;
      for (auto& a : copy) args.push_back(a.data());
      args.push_back(nullptr);
      ::execvp(args[0], args.data());
      std::_Exit(127);
    }
    ::setpgid(pid_, pid_);
    return true;
  }

  /// Waits until stdout contains `text` (false on timeout or exit).
  bool WaitForOutput(const std::string& text, double timeout_s) {
    const double end = SteadyNow() + timeout_s;
    while (SteadyNow() < end) {
      if (ReadFile(out_).find(text) != std::string::npos) return true;
      if (!Running()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  bool Running() {
    if (pid_ <= 0) return false;
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      pid_ = -1;
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
      return false;
    }
    return true;
  }

  /// Waits for the exit up to timeout_s; returns the exit status, or nullopt (still running).
  std::optional<int> Wait(double timeout_s) {
    const double end = SteadyNow() + timeout_s;
    while (Running()) {
      if (SteadyNow() > end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return status_;
  }

  /// SIGTERM to the group, up to 10 s for a clean exit, then SIGKILL. Returns the exit status.
  int Stop(double timeout_s = 10) {
    if (Running()) {
      ::kill(-pid_, SIGTERM);
      if (!Wait(timeout_s)) {
        ::kill(-pid_, SIGKILL);
        Wait(5);
      }
    }
    return status_;
  }

  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int status_ = -1;
  std::string out_;
};

/// rosmaster --core on a free port; ROS_MASTER_URI (and ROS_HOME, ROS_LOG_DIR, ROS_IP) of this
/// process point at it, so every child and every roscpp node of this process use it.
class RosMaster {
 public:
  RosMaster() {
    dir_ = MakeTempDir("youbot-ros");
    port_ = FreePort();
    const std::string uri = "http://127.0.0.1:" + std::to_string(port_);
    ::setenv("ROS_MASTER_URI", uri.c_str(), 1);
    ::setenv("ROS_HOME", dir_.c_str(), 1);
    ::setenv("ROS_LOG_DIR", (dir_ + "/log").c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);
    ::unsetenv("ROS_HOSTNAME");
    ::unsetenv("ROS_NAMESPACE");
    // Debian's rosmaster is a Python program: run it with Debian's Python, whatever PATH says.
    master_.Start({"/usr/bin/python3", "/usr/bin/rosmaster", "--core", "-p", std::to_string(port_)},
                  dir_ + "/master.out", dir_ + "/master.err");
    const double end = SteadyNow() + 20;
    while (SteadyNow() < end && !CanConnect(port_) && master_.Running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ok_ = CanConnect(port_);
  }
  bool ok() const { return ok_; }
  const std::string& dir() const { return dir_; }
  int port() const { return port_; }

 private:
  std::string dir_;
  int port_ = 0;
  bool ok_ = false;
  Child master_;
};

/// The process's one master (roscpp reads ROS_MASTER_URI once per process).
inline RosMaster& Master() {
  static RosMaster master;
  return master;
}

/// Starts youbot-ros-sim with `args` and waits for its "ready" line.
inline bool StartStandIn(Child& child, const std::vector<std::string>& args, const std::string& name) {
  std::vector<std::string> argv = {std::string(YOUBOT_BINARY_DIR) + "/bin/youbot-ros-sim"};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string base = Master().dir() + "/" + name;
  if (!child.Start(argv, base + ".out", base + ".err")) return false;
  return child.WaitForOutput("ready", 30);
}

/// Lines of a whitespace-separated numeric log (youbot-ros-sim --cmd-vel-log / --arm-log).
inline std::vector<std::vector<double>> ReadNumbers(const std::string& path) {
  std::vector<std::vector<double>> rows;
  std::istringstream in(ReadFile(path));
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::vector<double> row;
    double d;
    while (l >> d) row.push_back(d);
    if (!row.empty()) rows.push_back(row);
  }
  return rows;
}

}  // namespace youbot::test
