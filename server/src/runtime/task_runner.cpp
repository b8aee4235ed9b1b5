#include "youbot/server/runtime/task_runner.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <future>
#include <iostream>

#include "youbot/core/frames.hpp"
#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/task_codec.hpp"
#include "youbot/server/runtime/job_thread.hpp"

namespace youbot::server {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

std::string NowIso() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}


}  // namespace

struct TaskRunner::Record {
  TaskRecord task;  // the task object of the contracts
  perception::ColourFilter object_filter, release_filter;
};

// The running task and what the runner last published of it.
struct TaskRunner::Active {
  long long id = 0;
  std::unique_ptr<TaskExecution> run;
  Clock::time_point last_publish = Clock::now(), last_plan{};
  int plan_step = -1;  // step and base goal of the last plan message
  std::optional<core::Pose2d> plan_goal;
  int last_step = -1;
};

TaskRunner::TaskRunner(ControlLoop& loop, Store& store, ColourRegistry& colours,
                       TaskRunnerConfig config)
    : loop_(loop), store_(store), colours_(colours), config_(std::move(config)),
      publisher_(std::make_unique<JobThread>()), worker_(std::make_unique<JobThread>()) {}

TaskRunner::~TaskRunner() {
  loop_.set_cycle_hook(nullptr);
  loop_.set_hold_world(false);
  worker_.reset();  // finishes the job it runs (it may read the camera through the loop)
  publisher_->Drain();  // every task object written
}

core::Expected<void> TaskRunner::Load() {
  auto tasks = store_.Tasks();
  if (!tasks) return tl::unexpected(tasks.error());
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, text] : *tasks) {
    // Past every stored id, read or not: a new task given the id of a row that could not be
    // read would overwrite that row (INSERT OR REPLACE), and what it held would be lost.
    next_id_ = std::max(next_id_, id + 1);
    auto task = codec::ParseTaskRecord(text);
    if (!task) {
      std::cerr << "{\"level\":\"warning\",\"msg\":\"task " << id << " skipped: "
                << task.error().message << "\"}" << std::endl;
      continue;
    }
    auto record = std::make_unique<Record>();
    record->task = std::move(*task);
    record->task.id = id;
    if (!Ended(record->task.status)) {
      record->task.status = TaskStatus::kCancelled;
      record->task.finished_at = NowIso();
      record->task.error = TaskFailure{core::ErrorCode::kCancelled,
                                       "interrupted: the server stopped while it ran", std::nullopt};
      record->task.cancel_requested = false;
      store_.PutTask(id, codec::ToJson(record->task).dump());
    }
    records_[id] = std::move(record);
  }
  auto paused = store_.GetFlag("queue_paused");
  if (!paused) return tl::unexpected(paused.error());
  paused_ = *paused;
  return {};
}

core::Expected<void> TaskRunner::Pause() {
  std::lock_guard<std::mutex> lock(mutex_);
  paused_ = true;
  return store_.SetFlag("queue_paused", true);
}

core::Expected<void> TaskRunner::Resume() {
  if (loop_.estop()) {
    return core::MakeError(core::ErrorCode::kBusy, "the emergency stop is engaged; release it first", core::Condition::kEStop);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto ok = store_.SetFlag("queue_paused", false); !ok) return ok;
  paused_ = false;
  changed_.notify_all();
  return {};
}

bool TaskRunner::paused() const { return paused_; }

void TaskRunner::Attach() {
  loop_.set_cycle_hook(
      [this](hw::RobotBackend& backend, const RobotSnapshot& snap) { OnCycle(backend, snap); });
}

core::Expected<json> TaskRunner::Submit(const std::string& object_colour,
                                        const std::string& release_colour) {
  // One colour for both: the camera would take the object for the surface (or the surface for
  // the object) and the robot would try to put the object on itself.
  if (object_colour == release_colour) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "release_colour must differ from object_colour (both '" + object_colour + "')",
                           "release_colour");
  }
  auto object_filter = colours_.Get(object_colour);
  if (!object_filter) {
    return core::MakeError(core::ErrorCode::kNotFound, "no colour named '" + object_colour + "'",
                           "object_colour");
  }
  auto release_filter = colours_.Get(release_colour);
  if (!release_filter) {
    return core::MakeError(core::ErrorCode::kNotFound, "no colour named '" + release_colour + "'",
                           "release_colour");
  }
  if (loop_.estop()) {
    return core::MakeError(core::ErrorCode::kBusy, "the emergency stop is engaged: release it, then resume the queue",
                           core::Condition::kEStop);
  }
  std::unique_lock<std::mutex> lock(mutex_);
  if (queue_.size() >= kMaxQueued) {
    return core::MakeError(core::ErrorCode::kBusy,
                           std::to_string(queue_.size()) + " tasks are queued already (at most " +
                               std::to_string(kMaxQueued) + "); wait or cancel some",
                           core::Condition::kQueueFull);
  }
  const long long id = next_id_++;
  auto record = std::make_unique<Record>();
  record->object_filter = *object_filter;
  record->release_filter = *release_filter;
  record->task.id = id;
  record->task.object_colour = object_colour;
  record->task.release_colour = release_colour;
  record->task.created_at = NowIso();
  const json object = codec::ToJson(record->task);
  records_[id] = std::move(record);
  queue_.push_back(id);
  lock.unlock();
  // Stored before the answer (202 means it survives a crash), by the one thread that writes
  // tasks, so its writes keep their order.
  auto done = std::make_shared<std::promise<core::Expected<void>>>();
  auto stored = done->get_future();
  publisher_->Post([this, id, object, done] {
    auto ok = store_.PutTask(id, object.dump());
    if (ok && event_observer_) event_observer_(object);
    done->set_value(ok);
  });
  if (auto ok = stored.get(); !ok) return tl::unexpected(ok.error());
  changed_.notify_all();
  return object;
}

TaskRunner::Page TaskRunner::List(std::size_t limit, long long before) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Page page;
  auto it = before > 0 ? records_.lower_bound(before) : records_.end();
  while (it != records_.begin() && page.tasks.size() < limit) {
    --it;
    page.tasks.push_back(codec::ToJson(it->second->task));
  }
  if (it != records_.begin() && !page.tasks.empty()) page.next_before = page.tasks.back().value("id", 0LL);
  std::reverse(page.tasks.begin(), page.tasks.end());  // oldest first
  page.paused = paused_;
  return page;
}

void TaskRunner::RequestCancelAll(const std::string& reason) {
  std::vector<json> cancelled;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (long long id : queue_) {
      TaskRecord& o = records_.at(id)->task;
      o.status = TaskStatus::kCancelled;
      o.finished_at = NowIso();
      o.error = TaskFailure{core::ErrorCode::kCancelled, "cancelled before it started (" + reason + ")", std::nullopt};
      cancelled.push_back(codec::ToJson(o));
    }
    queue_.clear();
    if (running_id_ != 0) cancel_requested_[running_id_] = true;  // the loop ends it within a cycle
  }
  for (json& o : cancelled) Publish(std::move(o), true);  // the e-stop's path: no waiting
  changed_.notify_all();
}

core::Expected<json> TaskRunner::Get(long long id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = records_.find(id);
  if (it == records_.end()) {
    return core::MakeError(core::ErrorCode::kNotFound, "no task " + std::to_string(id), "task");
  }
  return codec::ToJson(it->second->task);
}

core::Expected<json> TaskRunner::Cancel(long long id) {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto it = records_.find(id);
  if (it == records_.end()) {
    return core::MakeError(core::ErrorCode::kNotFound, "no task " + std::to_string(id), "task");
  }
  TaskRecord& o = it->second->task;
  if (Ended(o.status)) {
    return core::MakeError(core::ErrorCode::kBusy,
                           "task " + std::to_string(id) + " has already ended (" +
                               std::string(to_string(o.status)) + ")",
                           "task_finished");
  }
  if (o.status == TaskStatus::kQueued) {
    queue_.erase(std::remove(queue_.begin(), queue_.end(), id), queue_.end());
    o.status = TaskStatus::kCancelled;
    o.finished_at = NowIso();
    o.error = TaskFailure{core::ErrorCode::kCancelled, "cancelled before it started", std::nullopt};
    const json copy = codec::ToJson(o);
    lock.unlock();
    PublishAndWait(copy);
    changed_.notify_all();
    return copy;
  }
  // Running: the loop ends it at its next cycle (the robot brought to rest, a pending
  // perception answer discarded) and publishes the end on the stream; no HTTP thread waits.
  cancel_requested_[id] = true;
  o.cancel_requested = true;
  return codec::ToJson(o);
}

void TaskRunner::CancelAll(const std::string& reason) {
  std::vector<long long> ids;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (long long id : queue_) ids.push_back(id);
    if (running_id_ != 0) ids.push_back(running_id_);
  }
  (void)reason;
  for (long long id : ids) Cancel(id);
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, std::chrono::seconds(5), [this] { return running_id_ == 0; });  // a cycle or two
}

std::optional<json> TaskRunner::WaitFinished(long long id, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool ok = changed_.wait_for(lock, timeout, [&] {
    const auto it = records_.find(id);
    return it == records_.end() || Ended(it->second->task.status);
  });
  const auto it = records_.find(id);
  if (!ok || it == records_.end()) return std::nullopt;
  return codec::ToJson(it->second->task);
}

void TaskRunner::Shutdown() {
  std::vector<std::pair<long long, json>> writes;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, r] : records_) {
      if (Ended(r->task.status)) continue;
      r->task.status = TaskStatus::kCancelled;
      r->task.finished_at = NowIso();
      r->task.error = TaskFailure{core::ErrorCode::kCancelled, "the server shut down", std::nullopt};
      writes.emplace_back(id, codec::ToJson(r->task));
    }
    queue_.clear();
    running_id_ = 0;
  }
  for (auto& [id, object] : writes) Publish(std::move(object), true);
  publisher_->Drain();
  changed_.notify_all();
}

void TaskRunner::Write(const json& object, bool persist) {
  if (persist) {
    if (auto ok = store_.PutTask(object.at("id").get<long long>(), object.dump()); !ok) {
      std::cerr << "{\"level\":\"error\",\"msg\":\"task not persisted: " << ok.error().message
                << "\"}" << std::endl;
    }
  }
  if (event_observer_) event_observer_(object);
}

void TaskRunner::Publish(json object, bool persist) {
  publisher_->Post([this, object = std::move(object), persist] { Write(object, persist); });
}

void TaskRunner::PublishAndWait(json object) {
  auto done = std::make_shared<std::promise<void>>();
  auto written = done->get_future();
  publisher_->Post([this, object = std::move(object), done] {
    Write(object, true);
    done->set_value();
  });
  written.wait();
}

// ---------------------------------------------------------------------------------------------
// The cycle hook: starts the next queued task, runs the active one's cycle, publishes it.

void TaskRunner::OnCycle(hw::RobotBackend& backend, const RobotSnapshot& snap) {
  if (!active_) {
    loop_.set_hold_world(false);
    if (snap.estop) return;  // queued tasks wait for the release
    std::unique_lock<std::mutex> lock(mutex_);
    if (queue_.empty() || paused_) return;  // after an e-stop: until an operator resumes
    const long long id = queue_.front();
    queue_.pop_front();
    Record& r = *records_.at(id);
    active_ = std::make_unique<Active>();
    active_->id = id;
    active_->run = std::make_unique<TaskExecution>(config_, *worker_, r.object_filter,
                                                   r.release_filter, snap.state.time);
    running_id_ = id;
    r.task.status = TaskStatus::kRunning;
    r.task.started_at = NowIso();
    const json copy = codec::ToJson(r.task);
    lock.unlock();
    loop_.set_task_active(true);
    Publish(copy, true);
    changed_.notify_all();
  }
  Active& a = *active_;
  bool cancel = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    cancel = cancel_requested_.count(a.id) > 0;
  }
  // The e-stop latches before it requests the cancel (POST robot/estop): a cancel seen here
  // with the latch set is the e-stop's, so the task ends `estop` whichever of the two this
  // cycle's snapshot, taken earlier, caught.
  RobotSnapshot seen = snap;
  seen.estop = snap.estop || loop_.estop();
  loop_.set_hold_world(a.run->Cycle(backend, seen, cancel, loop_.config().period));

  // Publish: step changes and the end are persisted.
  const engine::TaskState& s = a.run->state();
  const bool ended = a.run->ended();
  const bool step_changed = engine::StepNumber(s.step) != a.last_step;
  a.last_step = engine::StepNumber(s.step);
  const auto now = Clock::now();
  const auto period = std::chrono::duration<double>(config_.publish_period);
  // The task object is rebuilt only when it is published (a step change, the end, else every
  // publish_period): a cycle that publishes nothing copies no JSON.
  if (step_changed || ended || now - a.last_publish >= period) {
    a.last_publish = now;
    std::unique_lock<std::mutex> lock(mutex_);
    TaskRecord& r = records_.at(a.id)->task;
    r.step = engine::StepNumber(s.step);
    r.events = a.run->events();
    r.result = a.run->Result();
    if (ended) {
      r.status = s.outcome == engine::TaskOutcome::kSucceeded   ? TaskStatus::kSucceeded
                 : s.outcome == engine::TaskOutcome::kCancelled ? TaskStatus::kCancelled
                                                                : TaskStatus::kFailed;
      r.finished_at = NowIso();
      if (s.outcome != engine::TaskOutcome::kSucceeded) {
        r.error = TaskFailure{s.failure.value_or(core::ErrorCode::kInternal), s.message,
                              engine::StepNumber(s.step)};
      }
      cancel_requested_.erase(a.id);
      running_id_ = 0;
    }
    json copy = codec::ToJson(r);
    lock.unlock();
    Publish(std::move(copy), step_changed || ended);  // written and announced off the loop
  }
  // A plan message on every step change and new base goal, else every publish_period.
  const std::optional<core::Pose2d> goal = engine::BaseGoal(s);
  const bool new_goal =
      goal.has_value() != a.plan_goal.has_value() ||
      (goal && (std::hypot(goal->x - a.plan_goal->x, goal->y - a.plan_goal->y) > 0.05 ||
                std::abs(core::WrapAngle(goal->yaw - a.plan_goal->yaw)) > 0.1));
  if (plan_observer_ &&
      (ended || engine::StepNumber(s.step) != a.plan_step || new_goal || now - a.last_plan >= period)) {
    a.last_plan = now;
    a.plan_step = engine::StepNumber(s.step);
    a.plan_goal = goal;
    plan_observer_(ended ? json{{"task_id", a.id}, {"active", false}}
                         : codec::PlanToJson(a.id, s, a.run->start_time(), a.run->findings(),
                                             a.run->grasp_obstacles(), config_.plan_max_points));
  }
  if (ended) {
    active_.reset();
    loop_.set_task_active(false);
    changed_.notify_all();
  }
}

}  // namespace youbot::server
