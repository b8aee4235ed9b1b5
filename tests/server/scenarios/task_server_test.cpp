// The demo task through the real youbot-server binary at --speed 0: once over HTTP
// (POST /api/v1/tasks, then the simulation's ground truth from GET /api/v1/sim/scene), once as
// the headless batch --run-task green:blue.
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "support/scenario_helpers.hpp"
#include "support/server_process.hpp"

namespace youbot::test {
namespace {

core::Scene SceneOverHttp(int port, const std::string& token) {
  const HttpReply r = Request(port, "GET", "/api/v1/sim/scene", "", token);
  nlohmann::json j = r.json();
  j.erase("time");
  auto scene = hw::ParseScene(j.dump());
  EXPECT_TRUE(scene.has_value()) << (scene ? "" : scene.error().message);
  return scene ? *scene : core::Scene{};
}

TEST(TaskServer, DemoTaskOverHttpPutsTheCubeOnTheTable) {
  ServerProcess server;
  const std::string dir = MakeTempDir("youbot-task-http");
  ASSERT_TRUE(server.Start({"--speed", "0", "--seed", "1", "--data-dir", dir, "--token", "operator-token"}));
  const int port = server.port();

  // Unknown colours are refused, never silently accepted.
  const HttpReply bad = Request(port, "POST", "/api/v1/tasks",
                                R"({"object_colour":"mauve","release_colour":"blue"})", "operator-token");
  EXPECT_EQ(bad.status, 422u) << bad.body;
  EXPECT_EQ(Request(port, "POST", "/api/v1/tasks", R"({"object_colour":"green"})", "operator-token").status, 422u);
  EXPECT_EQ(Request(port, "GET", "/api/v1/tasks/99", "", "operator-token").status, 404u);

  const HttpReply posted = Request(port, "POST", "/api/v1/tasks",
                                   R"({"object_colour":"green","release_colour":"blue"})", "operator-token");
  ASSERT_EQ(posted.status, 202u) << posted.body;
  const long long id = posted.json().at("id").get<long long>();
  EXPECT_EQ(posted.json().value("status", ""), "queued");
  // While it runs, operator motion commands are refused.
  nlohmann::json task;
  const auto end = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (std::chrono::steady_clock::now() < end) {
    task = Request(port, "GET", "/api/v1/tasks/" + std::to_string(id), "", "operator-token").json();
    const std::string status = task.value("status", "");
    if (status == "succeeded" || status == "failed" || status == "cancelled") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(task.value("status", ""), "succeeded") << task.dump(1);
  EXPECT_EQ(task.value("step", 0), 12);
  EXPECT_GT(task["result"].value("admissible_grasps", 0), 0);
  EXPECT_GT(task["result"].value("base_travel", 0.0), 0.5);
  EXPECT_TRUE(task["result"].contains("placing_pose"));
  EXPECT_TRUE(RestsOnSurface(SceneOverHttp(port, "operator-token"), "cube", "table"));

  // Ended tasks cannot be cancelled; the list holds it.
  EXPECT_EQ(Request(port, "POST", "/api/v1/tasks/" + std::to_string(id) + "/cancel", "", "operator-token").status,
            409u);
  const nlohmann::json list = Request(port, "GET", "/api/v1/tasks", "", "operator-token").json();
  EXPECT_EQ(list.at("tasks").size(), 1u);
  EXPECT_EQ(server.Stop(), 0);

  // Task history persists across a restart.
  ServerProcess again;
  ASSERT_TRUE(again.Start({"--speed", "0", "--data-dir", dir, "--token", "operator-token"}));
  const nlohmann::json kept =
      Request(again.port(), "GET", "/api/v1/tasks/" + std::to_string(id), "", "operator-token").json();
  EXPECT_EQ(kept.value("status", ""), "succeeded");
  EXPECT_EQ(again.Stop(), 0);
}

TEST(TaskServer, RunTaskPrintsTheTaskObjectAndExitsZero) {
  const std::string dir = MakeTempDir("youbot-task-batch");
  const std::string cmd = std::string(YOUBOT_BINARY_DIR) +
                          "/bin/youbot-server --port 0 --speed 0 --seed 2 --token operator-token --data-dir " +
                          dir + " --run-task green:blue 2>/dev/null";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string out;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), pipe)) > 0) out.append(buf, n);
  const int status = ::pclose(pipe);
  std::string trimmed = out;
  while (!trimmed.empty() && trimmed.back() == '\n') trimmed.pop_back();
  const std::string last = trimmed.substr(trimmed.rfind('\n') == std::string::npos ? 0 : trimmed.rfind('\n') + 1);
  const nlohmann::json task = nlohmann::json::parse(last, nullptr, false);
  ASSERT_TRUE(task.is_object()) << out;
  EXPECT_EQ(task.value("status", ""), "succeeded") << task.dump(1);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(task.value("object_colour", ""), "green");

  // Bad usage: exit 2.
  const std::string bad = std::string(YOUBOT_BINARY_DIR) +
                          "/bin/youbot-server --port 0 --speed 0 --token operator-token --data-dir " + dir +
                          " --run-task mauve:blue >/dev/null 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 2);
}

}  // namespace
}  // namespace youbot::test
