// The task object on the wire (api/openapi.yaml: Task) and as the store keeps it: the fields the
// spec requires, SI units, and the round trip through the store's text.
#include "youbot/server/api/task_codec.hpp"

#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace youbot::server {
namespace {

using nlohmann::json;

// The `required:` list of schema `name` in api/openapi.yaml (its line right below the name).
std::set<std::string> SpecRequired(const std::string& name) {
  std::ifstream in(std::string(YOUBOT_SOURCE_DIR) + "/api/openapi.yaml");
  std::string line;
  bool in_schema = false;
  while (std::getline(in, line)) {
    if (line == "    " + name + ":") in_schema = true;
    if (in_schema && line.find("required: [") != std::string::npos) {
      std::string list = line.substr(line.find('[') + 1);
      list = list.substr(0, list.find(']'));
      std::set<std::string> out;
      std::stringstream items(list);
      for (std::string item; std::getline(items, item, ',');) {
        item.erase(0, item.find_first_not_of(' '));
        out.insert(item);
      }
      return out;
    }
  }
  ADD_FAILURE() << "no schema " << name << " with a required list in api/openapi.yaml";
  return {};
}

TaskRecord Queued() {
  TaskRecord t;
  t.id = 7;
  t.object_colour = "green";
  t.release_colour = "blue";
  t.created_at = "2026-01-02T03:04:05.678Z";
  return t;
}

// A task that drove, found a grasp and then hit the e-stop in step 3.
TaskRecord FailedWithResult() {
  TaskRecord t = Queued();
  t.status = TaskStatus::kFailed;
  t.step = 3;
  t.started_at = "2026-01-02T03:04:06.000Z";
  t.finished_at = "2026-01-02T03:04:36.250Z";
  t.error = TaskFailure{core::ErrorCode::kEStop, "the emergency stop was latched", 3};
  t.events = {{0.0, 0, "started"}, {1.25, 1, "object seen at 2.0 m"}, {12.5, 3, "e-stop"}};
  TaskResult r;
  r.duration = 12.5;
  r.base_travel = 1.75;
  r.think_seconds = 0.5;
  r.retries = 1;
  r.findings.admissible_grasps = 18;
  r.step_seconds[1] = 1.25;
  r.step_seconds[3] = 11.25;
  r.search.max_vantages = 6;
  r.search.max_distance = 8.0;
  r.end_time = 20.0;
  t.result = r;
  return t;
}

TEST(TaskCodec, AQueuedTaskHasEveryFieldTheSpecRequires) {
  const json o = codec::ToJson(Queued());
  for (const std::string& field : SpecRequired("Task")) {
    EXPECT_TRUE(o.contains(field)) << "missing " << field << " in " << o.dump();
  }
  EXPECT_EQ(o["id"], 7);
  EXPECT_EQ(o["status"], "queued");
  EXPECT_EQ(o["step"], 0);
  EXPECT_EQ(o["step_name"], "start");
  EXPECT_TRUE(o["started_at"].is_null());
  EXPECT_TRUE(o["finished_at"].is_null());
  EXPECT_TRUE(o["error"].is_null());
  EXPECT_TRUE(o["events"].is_array() && o["events"].empty());
  EXPECT_TRUE(o["result"].is_object());
  EXPECT_FALSE(o.contains("cancel_requested")) << "only once a cancel was asked";
}

TEST(TaskCodec, AFailedTaskCarriesItsErrorEventsAndResultInSiUnits) {
  const json o = codec::ToJson(FailedWithResult());
  EXPECT_EQ(o["status"], "failed");
  EXPECT_EQ(o["step_name"], "circle_object");
  EXPECT_EQ(o["error"]["code"], "estop");
  EXPECT_TRUE(o["error"]["message"].is_string());
  EXPECT_EQ(o["error"]["step"], 3);
  ASSERT_EQ(o["events"].size(), 3u);
  EXPECT_EQ(o["events"][1], (json{{"time", 1.25}, {"step", 1}, {"message", "object seen at 2.0 m"}}));
  const json& r = o["result"];
  EXPECT_EQ(r["duration"], 12.5);     // s of robot time, not ms
  EXPECT_EQ(r["base_travel"], 1.75);  // m, not mm
  EXPECT_EQ(r["admissible_grasps"], 18);
  // One duration per step of the chart, by its name [s].
  ASSERT_EQ(r["step_durations"].size(), static_cast<std::size_t>(engine::kNumTaskSteps));
  EXPECT_EQ(r["step_durations"]["circle_object"], 11.25);
  EXPECT_EQ(r["search"]["bounds"]["distance"], 8.0);
}

TEST(TaskCodec, EveryStatusAndErrorCodeSurvivesTheStoreRoundTrip) {
  for (const TaskStatus status : {TaskStatus::kQueued, TaskStatus::kRunning, TaskStatus::kSucceeded,
                                  TaskStatus::kFailed, TaskStatus::kCancelled}) {
    for (int c = 0; c <= static_cast<int>(core::ErrorCode::kEStop); ++c) {
      TaskRecord t = FailedWithResult();
      t.status = status;
      t.error->code = static_cast<core::ErrorCode>(c);
      t.cancel_requested = status == TaskStatus::kRunning;
      const json written = codec::ToJson(t);
      const auto read = codec::ParseTaskRecord(written.dump());
      ASSERT_TRUE(read) << read.error().message;
      EXPECT_EQ(codec::ToJson(*read), written) << "status " << to_string(status) << ", code "
                                               << core::to_string(t.error->code);
    }
  }
}

TEST(TaskCodec, ErrorCodeNamesParseBackToTheirCodes) {
  for (int c = 0; c <= static_cast<int>(core::ErrorCode::kEStop); ++c) {
    const auto code = static_cast<core::ErrorCode>(c);
    EXPECT_EQ(codec::ParseErrorCode(core::to_string(code)), code) << core::to_string(code);
  }
  EXPECT_FALSE(codec::ParseErrorCode("no_such_code").has_value());
  EXPECT_FALSE(codec::ParseErrorCode("").has_value());
}

TEST(TaskCodec, StoredTextThatIsNoTaskIsRefusedAsInvalidArgument) {
  for (const std::string text : {"", "{", "[1,2]", "\"task\"", R"({"status":"queued"})",
                                 R"({"id":"seven","status":"queued"})",
                                 R"({"id":7,"status":"paused"})", R"({"id":7})"}) {
    const auto read = codec::ParseTaskRecord(text);
    ASSERT_FALSE(read) << text;
    EXPECT_EQ(read.error().code, core::ErrorCode::kInvalidArgument) << text;
  }
}

}  // namespace
}  // namespace youbot::server
