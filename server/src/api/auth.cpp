#include "youbot/server/api/auth.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

namespace youbot::server {

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  volatile unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

Auth::Auth(std::string operator_token, std::string viewer_token)
    : operator_token_(std::move(operator_token)), viewer_token_(std::move(viewer_token)) {}

Role Auth::Authenticate(std::string_view token) const {
  if (token.empty()) return Role::kNone;
  // Both comparisons always run, so timing does not tell which role a guess was near.
  const bool is_operator = ConstantTimeEquals(token, operator_token_);
  const bool is_viewer = !viewer_token_.empty() && ConstantTimeEquals(token, viewer_token_);
  if (is_operator) return Role::kOperator;
  if (is_viewer) return Role::kViewer;
  return Role::kNone;
}

bool Auth::IsThrottled(const std::string& client, std::chrono::steady_clock::time_point now) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = failures_.find(client);
  if (it == failures_.end()) return false;
  return it->second.count >= kMaxFailures && now - it->second.first < kWindow;
}

void Auth::RecordFailure(const std::string& client, std::chrono::steady_clock::time_point now) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (failures_.size() > 10000) failures_.clear();  // bounded memory under a spray of addresses
  Failures& f = failures_[client];
  if (f.count == 0 || now - f.first >= kWindow) {
    f.count = 0;
    f.first = now;
  }
  ++f.count;
}

std::string MakeRandomToken() {
  std::random_device device;  // /dev/urandom on Linux
  static const char* kHex = "0123456789abcdef";
  std::string token;
  for (int i = 0; i < 32; ++i) {
    const unsigned byte = device() & 0xff;
    token += kHex[byte >> 4];
    token += kHex[byte & 0xf];
  }
  return token;
}

std::string LoadOrCreateToken(const std::string& given, const std::string& data_dir, std::string* error) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // The data dir holds the database too: made whether or not the token is given (with
  // --token and a new --data-dir the server refused to start, "cannot create …/youbot.db").
  fs::create_directories(data_dir, ec);
  if (ec) {
    *error = "cannot create data dir " + data_dir + ": " + ec.message();
    return {};
  }
  if (!given.empty()) return given;
  const fs::path path = fs::path(data_dir) / "token";
  {
    std::ifstream in(path);
    std::string stored;
    if (in && std::getline(in, stored) && stored.size() >= 16) return stored;
  }
  const std::string token = MakeRandomToken();
  const fs::path tmp = fs::path(data_dir) / "token.tmp";
  {
    const mode_t old = ::umask(077);
    std::ofstream out(tmp, std::ios::trunc);
    ::umask(old);
    out << token << "\n";
    out.flush();
    if (!out) {
      *error = "cannot write " + tmp.string();
      return {};
    }
  }
  ::chmod(tmp.c_str(), 0600);
  fs::rename(tmp, path, ec);
  if (ec) {
    *error = "cannot write " + path.string() + ": " + ec.message();
    return {};
  }
  return token;
}

}  // namespace youbot::server
