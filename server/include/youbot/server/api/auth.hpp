#pragma once
#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>

#include "youbot/server/api/router.hpp"

namespace youbot::server {

/// Bearer tokens with two roles. Tokens are compared in constant time and never logged.
class Auth {
 public:
  Auth(std::string operator_token, std::string viewer_token);

  /// Role of a presented token; kNone when it matches neither.
  Role Authenticate(std::string_view token) const;

  /// Failed-login throttle per client address: after kMaxFailures failures within kWindow the
  /// client is refused (429) until the window has passed. `now` injectable for tests.
  bool IsThrottled(const std::string& client, std::chrono::steady_clock::time_point now) const;
  void RecordFailure(const std::string& client, std::chrono::steady_clock::time_point now);

  static constexpr int kMaxFailures = 20;
  static constexpr std::chrono::seconds kWindow{60};

  const std::string& operator_token() const { return operator_token_; }

 private:
  std::string operator_token_;
  std::string viewer_token_;
  struct Failures {
    int count = 0;
    std::chrono::steady_clock::time_point first;
  };
  mutable std::mutex mutex_;
  std::map<std::string, Failures> failures_;
};

/// Constant-time equality (length leaks, content does not).
bool ConstantTimeEquals(std::string_view a, std::string_view b);

/// 32 random bytes as 64 hex characters, from the OS's random device.
std::string MakeRandomToken();

/// The operator token: `given` if non-empty, else the one stored in `data_dir`/token, else a new
/// random one written there with mode 0600. @returns empty on an I/O failure (message in *error).
std::string LoadOrCreateToken(const std::string& given, const std::string& data_dir, std::string* error);

}  // namespace youbot::server
