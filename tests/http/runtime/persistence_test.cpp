// What a user stored survives a restart, and a kill -9 in the middle of writes loses nothing
// that was acknowledged.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <map>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/server_process.hpp"

namespace youbot::server {
namespace {

std::string Filter(int i) {
  return nlohmann::json{{"hue", {double(i % 360), double((i + 20) % 360)}}, {"saturation", {0.2, 1.0}},
                        {"lightness", {0.1, 0.9}}}
      .dump();
}

TEST(Persistence, ColoursSurviveARestart) {
  const std::string dir = test::MakeTempDir("youbot-persist");
  {
    test::ServerProcess s;
    ASSERT_TRUE(s.Start({"--data-dir", dir, "--speed", "0"}));
    EXPECT_EQ(test::Request(s.port(), "PUT", "/api/v1/colours/teal", Filter(170), s.token()).status, 200u);
    EXPECT_EQ(test::Request(s.port(), "DELETE", "/api/v1/colours/red", "", s.token()).status, 200u);
    EXPECT_EQ(s.Stop(SIGTERM), 0);
  }
  test::ServerProcess s;
  ASSERT_TRUE(s.Start({"--data-dir", dir, "--speed", "0"}));
  const auto teal = test::Request(s.port(), "GET", "/api/v1/colours/teal", "", s.token());
  EXPECT_EQ(teal.status, 200u);
  EXPECT_EQ(teal.json()["hue"][0], 170.0);
  // A deleted default stays deleted: the defaults are installed once, not on every start.
  EXPECT_EQ(test::Request(s.port(), "GET", "/api/v1/colours/red", "", s.token()).status, 404u);
  EXPECT_EQ(test::Request(s.port(), "GET", "/api/v1/colours/green", "", s.token()).status, 200u);
  s.Stop(SIGTERM);
  std::filesystem::remove_all(dir);
}

// A new, nested --data-dir with the operator token given on the command line (as in docker
// and the ROS instructions): the server makes the directory and keeps what is stored there.
// Before, only a generated token made it, and the server refused to start.
TEST(Persistence, ANewDataDirIsMadeWhenTheTokenIsGiven) {
  const std::string parent = test::MakeTempDir("youbot-newdir");
  const std::string dir = parent + "/not/yet/there";
  {
    test::ServerProcess s;
    ASSERT_TRUE(s.Start({"--data-dir", dir, "--speed", "0", "--token", "given-operator-token"}))
        << s.RemainingStdout();
    EXPECT_EQ(test::Request(s.port(), "PUT", "/api/v1/colours/teal", Filter(170), "given-operator-token").status,
              200u);
    EXPECT_EQ(s.Stop(SIGTERM), 0);
  }
  EXPECT_TRUE(std::filesystem::exists(dir + "/youbot.db"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/token"));  // a given token is not written down
  test::ServerProcess s;
  ASSERT_TRUE(s.Start({"--data-dir", dir, "--speed", "0", "--token", "given-operator-token"}));
  EXPECT_EQ(test::Request(s.port(), "GET", "/api/v1/colours/teal", "", "given-operator-token").status, 200u);
  s.Stop(SIGTERM);
  std::filesystem::remove_all(parent);
}

TEST(Persistence, KillNineDuringWritesLosesNothingAcknowledged) {
  const std::string dir = test::MakeTempDir("youbot-kill9");
  std::vector<int> acknowledged;
  {
    test::ServerProcess s;
    ASSERT_TRUE(s.Start({"--data-dir", dir, "--speed", "0"}));
    std::atomic<bool> stop{false};
    std::mutex mutex;
    std::thread writer([&] {
      for (int i = 0; i < 100000 && !stop; ++i) {
        try {
          // 48 names, rewritten in turn: the server stores at most 64 colours.
          const auto r = test::Request(s.port(), "PUT", "/api/v1/colours/c" + std::to_string(i % 48), Filter(i), s.token());
          if (r.status == 200) {
            std::lock_guard<std::mutex> lock(mutex);
            acknowledged.push_back(i);
          }
        } catch (const std::exception&) {
          return;  // the server died mid-request: not acknowledged
        }
      }
    });
    // Until 60 writes were acknowledged (a hang guard, not a bound: the assertion below says
    // whether they were).
    for (const auto end = std::chrono::steady_clock::now() + std::chrono::minutes(2);
         std::chrono::steady_clock::now() < end;) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (acknowledged.size() >= 60) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ::kill(s.pid(), SIGKILL);
    stop = true;
    writer.join();
    s.Stop(SIGKILL);
  }
  ASSERT_GE(acknowledged.size(), 60u);
  test::ServerProcess s;
  ASSERT_TRUE(s.Start({"--data-dir", dir, "--speed", "0"}));
  const auto all = test::Request(s.port(), "GET", "/api/v1/colours", "", s.token()).json();
  // Each name holds its last acknowledged write, or the one write after it that was in flight.
  std::map<int, int> last;
  for (const int i : acknowledged) last[i % 48] = i;
  for (const auto& [name, i] : last) {
    const std::string key = "c" + std::to_string(name);
    ASSERT_TRUE(all["colours"].contains(key)) << "acknowledged colour " << key << " was lost";
    const double hue = all["colours"][key]["hue"][0].get<double>();
    EXPECT_TRUE(hue == i % 360 || hue == (i + 48) % 360) << key << ": acknowledged write " << i << " lost (hue " << hue << ")";
  }  s.Stop(SIGTERM);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace youbot::server
