#pragma once
#include <atomic>
#include <functional>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "youbot/core/error.hpp"
#include "youbot/engine/task/task_machine.hpp"
#include "youbot/hw/robot_backend.hpp"
#include "youbot/perception/cloud/colour_filter.hpp"
#include "youbot/server/api/colour_registry.hpp"
#include "youbot/server/runtime/control_loop.hpp"
#include "youbot/server/runtime/store.hpp"
#include "youbot/server/runtime/task_execution.hpp"

namespace youbot::server {

class JobThread;

/// The pick-and-place task queue and its driver (contracts: task object, /api/v1/tasks).
/// Tasks run first in, first out, one at a time, driven by the control loop's cycle hook: each
/// cycle runs the active task's TaskExecution (the machine, its answers on the worker thread
/// with faithful time; every cycle still applies the e-stop and cancels and returns within its
/// period) and publishes it. Every change of status or step is persisted through the Store.
/// Thread-safe: HTTP handlers call Submit/List/Get/Cancel; OnCycle runs on the loop thread.
class TaskRunner {
 public:
  TaskRunner(ControlLoop& loop, Store& store, ColourRegistry& colours,
             TaskRunnerConfig config = {});
  ~TaskRunner();
  TaskRunner(const TaskRunner&) = delete;
  TaskRunner& operator=(const TaskRunner&) = delete;

  /// Restores the task history from the Store; tasks left queued or running by an earlier
  /// process end as cancelled ("interrupted"). A stored task that cannot be read is skipped
  /// (logged) and left in the store as it is: new tasks get ids past every stored one.
  core::Expected<void> Load();

  /// Installs OnCycle as the loop's cycle hook.
  void Attach();

  /// Queues a task. kNotFound (condition "object_colour" / "release_colour") for a colour that is
  /// not a named filter; kBusy "estop" while the e-stop is latched, "queue_full" past kMaxQueued.
  /// @returns the task object (status "queued").
  core::Expected<nlohmann::json> Submit(const std::string& object_colour,
                                        const std::string& release_colour);

  /// At most this many tasks wait in the queue (the running one not counted); beyond: kBusy
  /// "queue_full".
  static constexpr std::size_t kMaxQueued = 16;

  /// A page of the history: the `limit` newest tasks with id < `before` (0 = no bound), oldest
  /// first; next_before = the smallest id listed when older tasks exist, else 0.
  struct Page {
    std::vector<nlohmann::json> tasks;
    long long next_before = 0;
    bool paused = false;
  };
  Page List(std::size_t limit = 100, long long before = 0) const;

  /// The queue holds (no task starts) until Resume; persisted, so it survives a restart. Called
  /// when the e-stop is engaged.
  core::Expected<void> Pause();
  /// Lets queued tasks start again; kBusy "estop" while the e-stop is latched.
  core::Expected<void> Resume();
  bool paused() const;
  /// Cancels every queued task now and asks the running one to end within a cycle; returns at
  /// once (the e-stop's path: it must not wait on the loop).
  void RequestCancelAll(const std::string& reason);
  /// kNotFound for an unknown id.
  core::Expected<nlohmann::json> Get(long long id) const;
  /// Cancels a queued task at once (its object: status "cancelled"); asks a running one to end
  /// at the loop's next cycle and returns at once (its object: still "running", with
  /// "cancel_requested": true; the end is published as usual). kNotFound for an unknown id;
  /// kBusy (condition "task_finished") when it has ended.
  core::Expected<nlohmann::json> Cancel(long long id);
  /// Cancels every queued and running task and waits (≤ 5 s) until none runs.
  void CancelAll(const std::string& reason);
  /// Waits until task `id` has ended; its object, or nullopt on timeout.
  std::optional<nlohmann::json> WaitFinished(long long id, std::chrono::milliseconds timeout);
  /// After the control loop stopped: marks queued/running tasks cancelled ("shutdown").
  void Shutdown();

  /// Called with the task object after every change of status or step, and at most
  /// publish_period apart while a task runs (its events and step durations), from the runner's
  /// publisher thread, in order, after the object is stored: the stream's `tasks` topic and the
  /// metrics.
  void set_event_observer(std::function<void(const nlohmann::json& task)> observer) {
    event_observer_ = std::move(observer);
  }
  /// Called from the loop thread while a task runs, at every step change and new base goal and
  /// else publish_period apart, with what the
  /// robot plans and perceives (api/openapi.yaml, stream message `plan`): the base goal, the
  /// planned base path, the navigator's remembered obstacle points and the obstacle cloud of
  /// grasp selection; {"task_id": id, "active": false} once after the task ended.
  void set_plan_observer(std::function<void(const nlohmann::json& plan)> observer) {
    plan_observer_ = std::move(observer);
  }

  /// The cycle hook (loop thread only).
  void OnCycle(hw::RobotBackend& backend, const RobotSnapshot& snapshot);

 private:
  struct Record;
  struct Active;
  /// Stores (when `persist`) and announces a task object on the publisher thread (one writer:
  /// the order is kept; the loop never waits on the disk); call without mutex_ held.
  void Publish(nlohmann::json object, bool persist);
  /// The same, returning once it is stored.
  void PublishAndWait(nlohmann::json object);
  void Write(const nlohmann::json& object, bool persist);  // publisher thread
  std::function<void(const nlohmann::json&)> event_observer_;
  std::function<void(const nlohmann::json&)> plan_observer_;

  ControlLoop& loop_;
  Store& store_;
  ColourRegistry& colours_;
  TaskRunnerConfig config_;

  mutable std::mutex mutex_;  // guards records_, queue_, next_id_, cancel flags
  std::condition_variable changed_;
  std::map<long long, std::unique_ptr<Record>> records_;
  std::deque<long long> queue_;
  long long next_id_ = 1;
  long long running_id_ = 0;
  std::atomic<bool> paused_{false};  // written under mutex_, read without it by paused()
  std::map<long long, bool> cancel_requested_;

  std::unique_ptr<Active> active_;  // loop thread only
  std::unique_ptr<JobThread> publisher_;  // writes and announces task objects, in order
  std::unique_ptr<JobThread> worker_;  // last: joined first on destruction
};

}  // namespace youbot::server
