#pragma once
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "youbot/core/error.hpp"

struct sqlite3;

namespace youbot::server {

/// What persists across restarts, in one SQLite file (`DATA_DIR/youbot.db`, write-ahead log,
/// synchronous=FULL): an acknowledged write survives a crash or kill -9.
/// Values are JSON texts owned by the caller (colour filters, task objects).
class Store {
 public:
  /// Opens (creating) the database. kHardwareFault naming the file on failure.
  static core::Expected<std::unique_ptr<Store>> Open(const std::string& path);
  ~Store();

  core::Expected<void> PutColour(const std::string& name, const std::string& json);
  core::Expected<bool> DeleteColour(const std::string& name);  ///< false when absent
  core::Expected<std::map<std::string, std::string>> Colours();
  /// Whether the default colours were ever installed (so deleting one stays deleted).
  core::Expected<bool> GetFlag(const std::string& key);
  core::Expected<void> SetFlag(const std::string& key, bool value);

  /// Inserts or replaces task `id` (monotonic integer ids, `seq` orders them).
  core::Expected<void> PutTask(long long id, const std::string& json);
  /// Every task, oldest first.
  core::Expected<std::vector<std::pair<long long, std::string>>> Tasks();

 private:
  explicit Store(sqlite3* db) : db_(db) {}
  core::Expected<void> Exec(const std::string& sql);
  std::mutex mutex_;
  sqlite3* db_;
};

}  // namespace youbot::server
