// The task queue (TaskRunner) on the Simbody simulation at speed 0, wired as youbot-server wires
// it: status transitions and their order, first in first out, cancel, the e-stop ending a task,
// the queue staying paused after the release, and the history restored from the store. Tests
// wait on states with a deadline (a hang guard), never on the wall clock.
#include "youbot/server/runtime/task_runner.hpp"

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "support/server_process.hpp"
#include "support/sim_helpers.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/server/api/task_codec.hpp"

namespace youbot::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

template <class Pred>
bool Eventually(Pred done, std::chrono::milliseconds guard = std::chrono::minutes(2)) {
  for (const auto end = std::chrono::steady_clock::now() + guard; std::chrono::steady_clock::now() < end;) {
    if (done()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return done();
}

struct Seen {
  long long id;
  std::string status;
};

class TaskRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::MakeTempDir("youbot-runner");
    auto store = Store::Open(dir_ + "/youbot.db");
    ASSERT_TRUE(store) << store.error().message;
    store_ = std::move(*store);
  }
  // The runtime on the small scene task_obstacle (a cube behind a wall, a table): the loop runs.
  void Start() {
    auto scene = hw::LoadSceneFile(std::string(YOUBOT_TEST_DATA_DIR) + "/scenes/task_obstacle.json");
    ASSERT_TRUE(scene) << scene.error().message;
    sim_ = std::make_unique<hw::SimBackend>(test::FastSimConfig(*scene, 42));
    colours_ = std::make_unique<ColourRegistry>(*store_);
    ASSERT_TRUE(colours_->Load());
    const double g = scene->gripper_offset;
    loop_ = std::make_unique<ControlLoop>(*sim_, arm_, g, g + 0.023);
    TaskRunnerConfig config;
    config.task.arm = arm_;
    config.task.gripper_min = g;
    config.task.gripper_max = g + 0.023;
    runner_ = std::make_unique<TaskRunner>(*loop_, *store_, *colours_, config);
    runner_->set_event_observer([this](const json& task) {
      std::lock_guard<std::mutex> lock(mutex_);
      seen_.push_back({task.value("id", 0LL), task.value("status", "")});
    });
    ASSERT_TRUE(runner_->Load());
    runner_->Attach();
    loop_->Start();
  }
  void TearDown() override {
    if (loop_) loop_->Stop();
    if (runner_) runner_->Shutdown();
    runner_.reset();
    loop_.reset();
    std::filesystem::remove_all(dir_);
  }

  long long Submit() {
    auto t = runner_->Submit("green", "blue");
    EXPECT_TRUE(t) << (t ? "" : t.error().message);
    return t ? t->value("id", 0LL) : -1;
  }
  std::string Status(long long id) {
    auto t = runner_->Get(id);
    return t ? t->value("status", "") : "none";
  }
  bool WaitStatus(long long id, const std::string& status) {
    return Eventually([&] { return Status(id) == status; });
  }
  json WaitFinished(long long id) {
    auto t = runner_->WaitFinished(id, std::chrono::minutes(2));
    EXPECT_TRUE(t) << "task " << id << " did not end: " << Status(id);
    return t ? *t : json::object();
  }
  double RobotTime() { return loop_->Snapshot().state.time; }
  // The statuses the observer announced for task `id`, in order, repeats collapsed.
  std::vector<std::string> History(long long id) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out;
    for (const Seen& s : seen_) {
      if (s.id == id && (out.empty() || out.back() != s.status)) out.push_back(s.status);
    }
    return out;
  }
  // Index in the announcements of the first `status` of task `id` (-1: never).
  int FirstSeen(long long id, const std::string& status) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t i = 0; i < seen_.size(); ++i) {
      if (seen_[i].id == id && seen_[i].status == status) return static_cast<int>(i);
    }
    return -1;
  }
  // The task as the store holds it.
  json Stored(long long id) {
    for (const auto& [row, text] : store_->Tasks().value_or(std::vector<std::pair<long long, std::string>>{})) {
      if (row == id) return json::parse(text, nullptr, false);
    }
    return nullptr;
  }

  const engine::ArmModel arm_ = engine::MakeYoubotArmModel();
  std::string dir_;
  std::unique_ptr<Store> store_;
  std::unique_ptr<hw::SimBackend> sim_;
  std::unique_ptr<ColourRegistry> colours_;
  std::unique_ptr<ControlLoop> loop_;
  std::unique_ptr<TaskRunner> runner_;
  std::mutex mutex_;
  std::vector<Seen> seen_;
};

TEST_F(TaskRunnerTest, TasksRunOneAtATimeInOrderAndCancelEndsThem) {
  Start();
  const long long a = Submit(), b = Submit(), c = Submit();
  EXPECT_LT(a, b);
  EXPECT_LT(b, c);
  ASSERT_TRUE(WaitStatus(a, "running"));
  EXPECT_EQ(Status(b), "queued");
  EXPECT_EQ(Status(c), "queued");

  // A running task: the answer comes at once (still running), the end at the loop's next cycle.
  const auto asked = runner_->Cancel(a);
  ASSERT_TRUE(asked);
  EXPECT_EQ(asked->value("status", ""), "running");
  EXPECT_TRUE(asked->value("cancel_requested", false));
  const json ended = WaitFinished(a);
  EXPECT_EQ(ended.value("status", ""), "cancelled");
  EXPECT_EQ(ended["error"].value("code", ""), "cancelled");
  EXPECT_TRUE(ended["started_at"].is_string());
  EXPECT_TRUE(ended["finished_at"].is_string());

  // The next in line is b, not c.
  ASSERT_TRUE(WaitStatus(b, "running"));
  EXPECT_EQ(Status(c), "queued");
  // A queued task ends at once, never having started.
  const auto dropped = runner_->Cancel(c);
  ASSERT_TRUE(dropped);
  EXPECT_EQ(dropped->value("status", ""), "cancelled");
  EXPECT_TRUE((*dropped)["started_at"].is_null());
  EXPECT_TRUE((*dropped)["finished_at"].is_string());
  ASSERT_TRUE(runner_->Cancel(b));
  EXPECT_EQ(WaitFinished(b).value("status", ""), "cancelled");

  // An ended task cannot be cancelled again; an unknown one is not found.
  const auto again = runner_->Cancel(a);
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, core::ErrorCode::kBusy);
  EXPECT_EQ(again.error().condition, "task_finished");
  const auto unknown = runner_->Cancel(c + 100);
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, core::ErrorCode::kNotFound);

  // What was announced: each task queued → running → cancelled (c never ran), one running at a
  // time; the store holds each one's end.
  ASSERT_TRUE(Eventually([&] { return History(b).back() == "cancelled"; }));
  EXPECT_EQ(History(a), (std::vector<std::string>{"queued", "running", "cancelled"}));
  EXPECT_EQ(History(b), (std::vector<std::string>{"queued", "running", "cancelled"}));
  EXPECT_EQ(History(c), (std::vector<std::string>{"queued", "cancelled"}));
  EXPECT_GT(FirstSeen(b, "running"), FirstSeen(a, "cancelled")) << "b started before a ended";
  for (const long long id : {a, b, c}) {
    EXPECT_EQ(Stored(id).value("status", ""), "cancelled") << "task " << id;
  }
}

// The e-stop as POST /api/v1/robot/estop applies it (server/src/main.cpp, on_estop): latch,
// pause the queue, cancel what waits. The running task ends `estop`; while latched nothing is
// accepted; after the release a queued task does not start until an operator resumes.
TEST_F(TaskRunnerTest, AReleasedEStopNeverStartsAQueuedTask) {
  Start();
  const long long a = Submit(), b = Submit();
  ASSERT_TRUE(WaitStatus(a, "running"));
  loop_->EngageEStop();
  ASSERT_TRUE(runner_->Pause());
  runner_->RequestCancelAll("estop");

  // Ended at once, always by the e-stop: failed `estop`, never `cancelled` (which of the two a
  // cycle saw first, the latch or the cancel, used to decide).
  const json stopped = WaitFinished(a);
  const std::string how = stopped.value("status", "") + "/" + stopped["error"].value("code", "");
  EXPECT_EQ(how, "failed/estop");
  const json cancelled = WaitFinished(b);
  EXPECT_EQ(cancelled.value("status", ""), "cancelled");
  EXPECT_TRUE(cancelled["started_at"].is_null());

  const auto refused = runner_->Submit("green", "blue");
  ASSERT_FALSE(refused) << "a task was accepted while the e-stop is latched";
  EXPECT_TRUE(refused.error().Is(core::Condition::kEStop));
  const auto not_resumed = runner_->Resume();
  ASSERT_FALSE(not_resumed);
  EXPECT_TRUE(not_resumed.error().Is(core::Condition::kEStop));

  ASSERT_TRUE(loop_->ReleaseEStop());
  EXPECT_TRUE(runner_->paused());
  EXPECT_TRUE(store_->GetFlag("queue_paused").value_or(false)) << "the pause survives a restart";
  const long long c = Submit();
  // Three seconds of robot time of cycles later, c still waits and the ended tasks stay ended.
  const double released = RobotTime();
  ASSERT_TRUE(Eventually([&] { return RobotTime() > released + 3.0; }));
  EXPECT_EQ(Status(c), "queued");
  EXPECT_EQ(FirstSeen(c, "running"), -1);
  EXPECT_EQ(Status(a), stopped.value("status", ""));
  EXPECT_EQ(Status(b), "cancelled");
  EXPECT_EQ(runner_->List().paused, true);

  ASSERT_TRUE(runner_->Resume());
  EXPECT_FALSE(runner_->paused());
  ASSERT_TRUE(WaitStatus(c, "running")) << "the resumed queue did not start c";
  ASSERT_TRUE(runner_->Cancel(c));
  EXPECT_EQ(WaitFinished(c).value("status", ""), "cancelled");
}

// A restart: tasks the earlier process left queued or running end cancelled ("interrupted"),
// ended ones are kept as they were, and a stored row that cannot be read is left alone: no new
// task takes its id (which would overwrite it).
TEST_F(TaskRunnerTest, LoadEndsInterruptedTasksAndNeverReusesAStoredId) {
  TaskRecord running;
  running.id = 3;
  running.object_colour = "green";
  running.release_colour = "blue";
  running.status = TaskStatus::kRunning;
  running.step = 2;
  running.created_at = running.started_at.emplace("2026-01-01T00:00:00.000Z");
  TaskRecord done = running;
  done.id = 5;
  done.status = TaskStatus::kSucceeded;
  done.step = 12;
  done.finished_at = "2026-01-01T00:01:00.000Z";
  const std::string unreadable = "{\"id\":9,\"status\":";  // cut short
  ASSERT_TRUE(store_->PutTask(3, codec::ToJson(running).dump()));
  ASSERT_TRUE(store_->PutTask(5, codec::ToJson(done).dump()));
  ASSERT_TRUE(store_->PutTask(9, unreadable));
  ASSERT_TRUE(store_->SetFlag("queue_paused", true));  // so that new tasks only queue
  Start();
  EXPECT_TRUE(runner_->paused());

  const auto interrupted = runner_->Get(3);
  ASSERT_TRUE(interrupted);
  EXPECT_EQ(interrupted->value("status", ""), "cancelled");
  EXPECT_EQ((*interrupted)["error"].value("code", ""), "cancelled");
  EXPECT_TRUE((*interrupted)["finished_at"].is_string());
  EXPECT_EQ(Stored(3).value("status", ""), "cancelled") << "the end is stored too";
  EXPECT_EQ(*runner_->Get(5), codec::ToJson(done)) << "an ended task is kept as it was";

  std::vector<long long> ids;
  for (int k = 0; k < 6; ++k) ids.push_back(Submit());
  for (const long long id : ids) EXPECT_GT(id, 9) << "a new task took a stored task's id";
  for (const long long id : ids) EXPECT_EQ(Status(id), "queued");
  std::string row9;
  for (const auto& [row, text] : store_->Tasks().value_or(std::vector<std::pair<long long, std::string>>{})) {
    if (row == 9) row9 = text;
  }
  EXPECT_EQ(row9, unreadable) << "the unreadable row was overwritten";
}

}  // namespace
}  // namespace youbot::server
