#include "youbot/server/runtime/store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <memory>

namespace youbot::server {
namespace {

core::Error DbError(sqlite3* db, const std::string& what) {
  return core::Error{core::ErrorCode::kHardwareFault, what + ": " + (db ? sqlite3_errmsg(db) : "no database"), "storage"};
}

struct Statement {
  sqlite3_stmt* stmt = nullptr;
  ~Statement() { sqlite3_finalize(stmt); }
};

}  // namespace

core::Expected<std::unique_ptr<Store>> Store::Open(const std::string& path) {
  // Owner-only, like the token beside it: created 0600 (SQLite gives its -wal and -shm files the
  // database's mode), and an older database made with the umask's mode is narrowed.
  if (path != ":memory:") {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (fd < 0) return core::MakeError(core::ErrorCode::kHardwareFault, "cannot create " + path, "storage");
    ::close(fd);
    for (const std::string& f : {path, path + "-wal", path + "-shm"}) (void)::chmod(f.c_str(), 0600);
  }
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr) !=
      SQLITE_OK) {
    core::Error e = DbError(db, "cannot open " + path);
    sqlite3_close(db);
    return tl::unexpected(e);
  }
  sqlite3_busy_timeout(db, 5000);
  std::unique_ptr<Store> store(new Store(db));
  for (const char* sql : {"PRAGMA journal_mode=WAL;", "PRAGMA synchronous=FULL;",
                          "CREATE TABLE IF NOT EXISTS colours (name TEXT PRIMARY KEY, json TEXT NOT NULL);",
                          "CREATE TABLE IF NOT EXISTS flags (key TEXT PRIMARY KEY, value INTEGER NOT NULL);",
                          "CREATE TABLE IF NOT EXISTS tasks (id INTEGER PRIMARY KEY, json TEXT NOT NULL);"}) {
    if (auto ok = store->Exec(sql); !ok) {  // e.g. "file is not a database": say which file
      return core::MakeError(core::ErrorCode::kHardwareFault, "cannot open " + path + ": " + ok.error().message,
                             "storage");
    }
  }
  return store;
}

Store::~Store() { sqlite3_close(db_); }

core::Expected<void> Store::Exec(const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string m = message ? message : "unknown";
    sqlite3_free(message);
    return core::MakeError(core::ErrorCode::kHardwareFault, "database: " + m, "storage");
  }
  return {};
}

core::Expected<void> Store::PutColour(const std::string& name, const std::string& json) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s;
  if (sqlite3_prepare_v2(db_, "INSERT OR REPLACE INTO colours(name, json) VALUES(?, ?);", -1, &s.stmt, nullptr) != SQLITE_OK) {
    return tl::unexpected(DbError(db_, "prepare"));
  }
  sqlite3_bind_text(s.stmt, 1, name.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(s.stmt, 2, json.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.stmt) != SQLITE_DONE) return tl::unexpected(DbError(db_, "write colour"));
  return {};
}

core::Expected<bool> Store::DeleteColour(const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s;
  if (sqlite3_prepare_v2(db_, "DELETE FROM colours WHERE name = ?;", -1, &s.stmt, nullptr) != SQLITE_OK) {
    return tl::unexpected(DbError(db_, "prepare"));
  }
  sqlite3_bind_text(s.stmt, 1, name.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.stmt) != SQLITE_DONE) return tl::unexpected(DbError(db_, "delete colour"));
  return sqlite3_changes(db_) > 0;
}

core::Expected<std::map<std::string, std::string>> Store::Colours() {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s;
  if (sqlite3_prepare_v2(db_, "SELECT name, json FROM colours ORDER BY name;", -1, &s.stmt, nullptr) != SQLITE_OK) {
    return tl::unexpected(DbError(db_, "prepare"));
  }
  std::map<std::string, std::string> out;
  int rc;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) {
    out[reinterpret_cast<const char*>(sqlite3_column_text(s.stmt, 0))] =
        reinterpret_cast<const char*>(sqlite3_column_text(s.stmt, 1));
  }
  if (rc != SQLITE_DONE) return tl::unexpected(DbError(db_, "read colours"));
  return out;
}

core::Expected<bool> Store::GetFlag(const std::string& key) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s;
  if (sqlite3_prepare_v2(db_, "SELECT value FROM flags WHERE key = ?;", -1, &s.stmt, nullptr) != SQLITE_OK) {
    return tl::unexpected(DbError(db_, "prepare"));
  }
  sqlite3_bind_text(s.stmt, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  const int rc = sqlite3_step(s.stmt);
  if (rc == SQLITE_ROW) return sqlite3_column_int(s.stmt, 0) != 0;
  if (rc == SQLITE_DONE) return false;
  return tl::unexpected(DbError(db_, "read flag"));
}

core::Expected<void> Store::SetFlag(const std::string& key, bool value) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s;
  if (sqlite3_prepare_v2(db_, "INSERT OR REPLACE INTO flags(key, value) VALUES(?, ?);", -1, &s.stmt, nullptr) != SQLITE_OK) {
    return tl::unexpected(DbError(db_, "prepare"));
  }
  sqlite3_bind_text(s.stmt, 1, key.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int(s.stmt, 2, value ? 1 : 0);
  if (sqlite3_step(s.stmt) != SQLITE_DONE) return tl::unexpected(DbError(db_, "write flag"));
  return {};
}

core::Expected<void> Store::PutTask(long long id, const std::string& json) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s;
  if (sqlite3_prepare_v2(db_, "INSERT OR REPLACE INTO tasks(id, json) VALUES(?, ?);", -1, &s.stmt, nullptr) != SQLITE_OK) {
    return tl::unexpected(DbError(db_, "prepare"));
  }
  sqlite3_bind_int64(s.stmt, 1, id);
  sqlite3_bind_text(s.stmt, 2, json.c_str(), -1, SQLITE_TRANSIENT);
  if (sqlite3_step(s.stmt) != SQLITE_DONE) return tl::unexpected(DbError(db_, "write task"));
  return {};
}

core::Expected<std::vector<std::pair<long long, std::string>>> Store::Tasks() {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement s;
  if (sqlite3_prepare_v2(db_, "SELECT id, json FROM tasks ORDER BY id;", -1, &s.stmt, nullptr) != SQLITE_OK) {
    return tl::unexpected(DbError(db_, "prepare"));
  }
  std::vector<std::pair<long long, std::string>> out;
  int rc;
  while ((rc = sqlite3_step(s.stmt)) == SQLITE_ROW) {
    out.push_back({sqlite3_column_int64(s.stmt, 0), reinterpret_cast<const char*>(sqlite3_column_text(s.stmt, 1))});
  }
  if (rc != SQLITE_DONE) return tl::unexpected(DbError(db_, "read tasks"));
  return out;
}

}  // namespace youbot::server
