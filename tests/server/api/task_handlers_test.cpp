// POST /api/v1/tasks and its neighbours through the router (no sockets): every refusal a user
// can cause gives the documented status, error code and, for a schema violation, the field.
// The control loop is not started, so accepted tasks only queue.
#include "youbot/server/api/task_handlers.hpp"

#include <filesystem>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "support/server_process.hpp"
#include "support/sim_helpers.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/scene_json.hpp"

namespace youbot::server {
namespace {

using nlohmann::json;

class TaskHandlersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::MakeTempDir("youbot-task-routes");
    auto store = Store::Open(dir_ + "/youbot.db");
    ASSERT_TRUE(store) << store.error().message;
    store_ = std::move(*store);
    auto scene = hw::LoadSceneFile(std::string(YOUBOT_TEST_DATA_DIR) + "/scenes/task_obstacle.json");
    ASSERT_TRUE(scene) << scene.error().message;
    sim_ = std::make_unique<hw::SimBackend>(test::FastSimConfig(*scene));
    colours_ = std::make_unique<ColourRegistry>(*store_);
    ASSERT_TRUE(colours_->Load());
    loop_ = std::make_unique<ControlLoop>(*sim_, arm_, 0.02, 0.043);
    runner_ = std::make_unique<TaskRunner>(*loop_, *store_, *colours_);
    ASSERT_TRUE(runner_->Load());
    RegisterTaskRoutes(router_, *runner_);
  }
  void TearDown() override {
    runner_->Shutdown();
    runner_.reset();
    std::filesystem::remove_all(dir_);
  }
  ApiResponse Call(http::verb method, const std::string& path, const std::string& body = "",
                   Role role = Role::kOperator) {
    ApiRequest r;
    r.method = method;
    r.path = path;
    r.body = body;
    r.role = role;
    return router_.Dispatch(r);
  }
  ApiResponse Post(const std::string& body) { return Call(http::verb::post, "/api/v1/tasks", body); }

  const engine::ArmModel arm_ = engine::MakeYoubotArmModel();
  std::string dir_;
  std::unique_ptr<Store> store_;
  std::unique_ptr<hw::SimBackend> sim_;
  std::unique_ptr<ColourRegistry> colours_;
  std::unique_ptr<ControlLoop> loop_;
  std::unique_ptr<TaskRunner> runner_;
  Router router_;
};

// {"error":{"code","message","details"}} with `status` and `code`.
void ExpectError(const ApiResponse& r, http::status status, const std::string& code) {
  EXPECT_EQ(r.status, status) << r.body.dump();
  ASSERT_TRUE(r.body.contains("error")) << r.body.dump();
  EXPECT_EQ(r.body["error"].value("code", ""), code) << r.body.dump();
  EXPECT_TRUE(r.body["error"]["message"].is_string());
  EXPECT_TRUE(r.body["error"]["details"].is_object());
}
// 422 invalid_request naming `field` in details.field.
void ExpectInvalidField(const ApiResponse& r, const std::string& field) {
  ExpectError(r, http::status::unprocessable_entity, "invalid_request");
  EXPECT_EQ(r.body["error"]["details"].value("field", ""), field) << r.body.dump();
}

TEST_F(TaskHandlersTest, AValidRequestIsQueuedWithItsLocation) {
  const ApiResponse r = Post(R"({"object_colour":"green","release_colour":"blue"})");
  ASSERT_EQ(r.status, http::status::accepted) << r.body.dump();
  EXPECT_EQ(r.body.value("status", ""), "queued");
  EXPECT_EQ(r.body.value("object_colour", ""), "green");
  EXPECT_EQ(r.body.value("release_colour", ""), "blue");
  const long long id = r.body.value("id", 0LL);
  ASSERT_GT(id, 0);
  ASSERT_EQ(r.headers.size(), 1u);
  EXPECT_EQ(r.headers[0], (std::pair<std::string, std::string>{"Location", "/api/v1/tasks/" + std::to_string(id)}));
  const ApiResponse got = Call(http::verb::get, "/api/v1/tasks/" + std::to_string(id), "", Role::kViewer);
  EXPECT_EQ(got.status, http::status::ok);
  EXPECT_EQ(got.body, r.body) << "GET answers what POST answered";
}

TEST_F(TaskHandlersTest, EveryMalformedRequestIsRefusedNamingTheField) {
  ExpectError(Post(R"({"object_colour":"green",)"), http::status::bad_request, "invalid_json");
  ExpectError(Post(""), http::status::bad_request, "invalid_json");
  ExpectInvalidField(Post(R"(["green","blue"])"), "body");
  ExpectInvalidField(Post(R"({"release_colour":"blue"})"), "object_colour");
  ExpectInvalidField(Post(R"({"object_colour":"green"})"), "release_colour");
  ExpectInvalidField(Post(R"({"object_colour":7,"release_colour":"blue"})"), "object_colour");
  ExpectInvalidField(Post(R"({"object_colour":"green","release_colour":null})"), "release_colour");
  ExpectInvalidField(Post(R"({"object_colour":"green","release_colour":"blue","colour":"red"})"), "colour");
  // Colours that are not named filters.
  ExpectInvalidField(Post(R"({"object_colour":"mauve","release_colour":"blue"})"), "object_colour");
  ExpectInvalidField(Post(R"({"object_colour":"green","release_colour":"mauve"})"), "release_colour");
  EXPECT_TRUE(runner_->List().tasks.empty()) << "a refused request queued a task";
}

TEST_F(TaskHandlersTest, WrongStateAndUnknownTasksAreRefused) {
  const std::string body = R"({"object_colour":"green","release_colour":"blue"})";
  ExpectError(Call(http::verb::post, "/api/v1/tasks", body, Role::kViewer), http::status::forbidden, "forbidden");
  ExpectError(Call(http::verb::get, "/api/v1/tasks/42"), http::status::not_found, "not_found");
  ExpectError(Call(http::verb::get, "/api/v1/tasks/abc"), http::status::not_found, "not_found");
  ExpectError(Call(http::verb::post, "/api/v1/tasks/42/cancel"), http::status::not_found, "not_found");

  const long long id = Post(body).body.value("id", 0LL);
  const ApiResponse cancelled = Call(http::verb::post, "/api/v1/tasks/" + std::to_string(id) + "/cancel");
  EXPECT_EQ(cancelled.status, http::status::ok);
  EXPECT_EQ(cancelled.body.value("status", ""), "cancelled");
  ExpectError(Call(http::verb::post, "/api/v1/tasks/" + std::to_string(id) + "/cancel"), http::status::conflict,
              "task_finished");

  loop_->EngageEStop();
  ExpectError(Post(body), http::status::conflict, "estop");
  ExpectError(Call(http::verb::post, "/api/v1/tasks/resume"), http::status::conflict, "estop");
}

}  // namespace
}  // namespace youbot::server
