// The store against real SQLite files in a temporary directory: what is stored survives
// reopening, a damaged file is reported (never silently replaced by an empty one) and
// concurrent writers lose nothing.
#include "youbot/server/runtime/store.hpp"

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/server_process.hpp"

namespace youbot::server {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::MakeTempDir("youbot-store");
    path_ = dir_ + "/youbot.db";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::unique_ptr<Store> Open() {
    auto store = Store::Open(path_);
    EXPECT_TRUE(store) << (store ? "" : store.error().message);
    return store ? std::move(*store) : nullptr;
  }
  // A database holding `n` tasks of about 2 kB each, closed again.
  void Fill(int n) {
    auto store = Open();
    ASSERT_TRUE(store);
    for (int id = 1; id <= n; ++id) {
      ASSERT_TRUE(store->PutTask(id, R"({"id":)" + std::to_string(id) + R"(,"pad":")" + std::string(2000, 'x') + "\"}"));
    }
  }
  std::string dir_, path_;
};

TEST_F(StoreTest, WhatIsStoredSurvivesReopening) {
  {
    auto store = Open();
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->PutColour("teal", R"({"hue":[160,180]})"));
    ASSERT_TRUE(store->PutColour("red", R"({"hue":[350,10]})"));
    ASSERT_TRUE(store->SetFlag("queue_paused", true));
    ASSERT_TRUE(store->SetFlag("estop", false));
    // Written out of order and one of them twice: read back by id, the last write kept.
    ASSERT_TRUE(store->PutTask(3, R"({"id":3})"));
    ASSERT_TRUE(store->PutTask(1, R"({"id":1,"status":"queued"})"));
    ASSERT_TRUE(store->PutTask(2, R"({"id":2})"));
    ASSERT_TRUE(store->PutTask(1, R"({"id":1,"status":"succeeded"})"));
    const auto deleted = store->DeleteColour("red");
    ASSERT_TRUE(deleted);
    EXPECT_TRUE(*deleted);
    const auto again = store->DeleteColour("red");
    ASSERT_TRUE(again);
    EXPECT_FALSE(*again) << "a second delete finds nothing";
  }
  auto store = Open();
  ASSERT_TRUE(store);
  const auto colours = store->Colours();
  ASSERT_TRUE(colours);
  EXPECT_EQ(*colours, (std::map<std::string, std::string>{{"teal", R"({"hue":[160,180]})"}}));
  EXPECT_EQ(store->GetFlag("queue_paused").value_or(false), true);
  EXPECT_EQ(store->GetFlag("estop").value_or(true), false);
  EXPECT_EQ(store->GetFlag("never_set").value_or(true), false);
  const auto tasks = store->Tasks();
  ASSERT_TRUE(tasks);
  ASSERT_EQ(tasks->size(), 3u);
  EXPECT_EQ((*tasks)[0], (std::pair<long long, std::string>{1, R"({"id":1,"status":"succeeded"})"}));
  EXPECT_EQ((*tasks)[1].first, 2);
  EXPECT_EQ((*tasks)[2].first, 3);
}

TEST_F(StoreTest, AFileThatIsNoDatabaseIsRefusedNamingItAndLeftAsItWas) {
  const std::string garbage = "these are not the bytes of an SQLite database\n" + std::string(8192, '\x5a');
  {
    std::ofstream out(path_, std::ios::binary);
    out << garbage;
  }
  const auto store = Store::Open(path_);
  ASSERT_FALSE(store) << "a foreign file was opened as a database";
  EXPECT_EQ(store.error().code, core::ErrorCode::kHardwareFault);
  EXPECT_NE(store.error().message.find(path_), std::string::npos)
      << "the error names the file: " << store.error().message;
  EXPECT_EQ(Slurp(path_), garbage) << "the file was changed";
}

TEST_F(StoreTest, ATruncatedDatabaseIsRefusedNamingItAndLeftAsItWas) {
  Fill(200);
  const auto size = fs::file_size(path_);
  ASSERT_FALSE(fs::exists(path_ + "-wal") && fs::file_size(path_ + "-wal") > 0)
      << "closing checkpoints the log into the file";
  ASSERT_GT(size, 200u * 2000u);
  fs::resize_file(path_, size / 2);  // the tail of the file lost (a full disk, a bad copy)
  const std::string truncated = Slurp(path_);
  const auto store = Store::Open(path_);
  ASSERT_FALSE(store) << "a truncated database was opened";
  EXPECT_EQ(store.error().code, core::ErrorCode::kHardwareFault);
  EXPECT_NE(store.error().message.find(path_), std::string::npos) << store.error().message;
  EXPECT_EQ(Slurp(path_), truncated) << "what was left of the file was changed";
}

TEST_F(StoreTest, ADamagedPageIsReportedWhenReadNeverReadAsFewerTasks) {
  Fill(200);
  const auto size = fs::file_size(path_);
  {  // four pages in the middle overwritten (a bad sector, a stray write); the header intact
    std::fstream f(path_, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size / 2 - (size / 2) % 4096));
    const std::string junk(4 * 4096, '\xa5');
    f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
  }
  const std::string damaged = Slurp(path_);
  {
    auto store = Store::Open(path_);
    ASSERT_TRUE(store) << "the header is intact: " << store.error().message;
    const auto tasks = (*store)->Tasks();
    ASSERT_FALSE(tasks) << "a damaged database read as " << tasks->size() << " of 200 tasks";
    EXPECT_EQ(tasks.error().code, core::ErrorCode::kHardwareFault);
  }
  EXPECT_EQ(Slurp(path_), damaged) << "the damaged file was changed";
}

TEST_F(StoreTest, ConcurrentWritersLoseNothing) {
  // Four threads on one store and a second store on the same file (another process, say):
  // every acknowledged write is there afterwards.
  auto store = Open();
  auto other = Open();
  ASSERT_TRUE(store && other);
  constexpr int kThreads = 4, kPerThread = 40;
  std::vector<std::thread> writers;
  std::atomic<int> failures{0};
  for (int k = 0; k < kThreads; ++k) {
    writers.emplace_back([&, k] {
      Store& s = k % 2 == 0 ? *store : *other;
      for (int i = 0; i < kPerThread; ++i) {
        const long long id = 1 + k * kPerThread + i;
        if (!s.PutTask(id, std::to_string(id))) failures++;
        if (!s.PutColour("c" + std::to_string(id), std::to_string(id))) failures++;
      }
    });
  }
  for (std::thread& t : writers) t.join();
  EXPECT_EQ(failures, 0);
  store.reset();
  other.reset();
  auto reopened = Open();
  ASSERT_TRUE(reopened);
  const auto tasks = reopened->Tasks();
  ASSERT_TRUE(tasks);
  ASSERT_EQ(tasks->size(), static_cast<std::size_t>(kThreads * kPerThread));
  for (std::size_t i = 0; i < tasks->size(); ++i) {
    EXPECT_EQ((*tasks)[i].first, static_cast<long long>(i + 1));
    EXPECT_EQ((*tasks)[i].second, std::to_string(i + 1));
  }
  EXPECT_EQ(reopened->Colours()->size(), static_cast<std::size_t>(kThreads * kPerThread));
}

TEST_F(StoreTest, ADirectoryThatDoesNotExistIsReportedNamingTheFile) {
  const std::string missing = dir_ + "/no/such/dir/youbot.db";
  const auto store = Store::Open(missing);
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, core::ErrorCode::kHardwareFault);
  EXPECT_NE(store.error().message.find(missing), std::string::npos) << store.error().message;
}

}  // namespace
}  // namespace youbot::server
