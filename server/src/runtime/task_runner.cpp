#include "youbot/server/runtime/task_runner.hpp"

#include "youbot/server/runtime/job_thread.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <iostream>
#include <future>

#include <limits>

#include "youbot/core/frames.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/task_codec.hpp"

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
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}


}  // namespace

struct TaskRunner::Record {
  TaskRecord task;  // the task object of the contracts
  perception::ColourFilter object_filter, release_filter;
};

// The answers over a task (the engine's TaskAnswers: views, model, obstacles, placing) and the
// odometry frames are re-expressed through. Used by the worker while a job runs, by the loop
// thread otherwise (a job holds it by shared_ptr, so a task may end while one runs).
struct TaskRunner::Workspace {
  explicit Workspace(engine::TaskAnswers a) : answers(std::move(a)) {}
  engine::TaskAnswers answers;
  double perception_wall = 0;  // wall time spent answering [s]
  // The base's odometry over the last cycles (the loop appends, the worker reads): a frame is
  // re-expressed through the pose measured nearest its time (a real robot knows X_WC only
  // through it).
  mutable std::mutex odometry_mutex;
  std::deque<std::pair<double, core::Pose2d>> odometry;
};

// What the worker answers to one request.
struct Answer {
  std::optional<engine::TaskEvent> event;
  std::string error;  // what the worker caught
  double cpu_end = 0;  // the worker thread's CPU clock when it answered [s]
};

struct TaskRunner::Active {
  long long id = 0;
  engine::TaskState state;
  std::shared_ptr<Workspace> ws;
  // The request the worker is answering, if any.
  struct Job {
    engine::PerceptionRequest request;
    std::future<Answer> answer;
    double robot_time = 0;  // when it was asked
    double cpu_launch = 0;  // the worker's CPU clock then [s]
    std::optional<Answer> got;  // taken from `answer`, not yet delivered
  };
  std::optional<Job> job;
  engine::TaskFindings findings;  // ws's as of the last answer (what the loop publishes)
  Eigen::Matrix3Xd plan_obstacles = Eigen::Matrix3Xd(3, 0);  // ws's obstacles, the same
  double think_seconds = 0;       // robot time spent waiting for answers
  double perception_wall = 0;     // ws->perception_wall as of the last answer
  double start_time = 0;
  Clock::time_point wall_start = Clock::now();
  Clock::time_point last_publish = Clock::now(), last_plan{};
  int plan_step = -1;               // step and base goal of the last plan message
  std::optional<core::Pose2d> plan_goal;
  int last_step = -1;
  std::vector<TaskEventRecord> events;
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
    next_id_ = std::max(next_id_, id + 1);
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

bool TaskRunner::paused() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return paused_;
}

void TaskRunner::Attach() {
  loop_.set_cycle_hook(
      [this](hw::RobotBackend& backend, const RobotSnapshot& snap) { OnCycle(backend, snap); });
}

core::Expected<json> TaskRunner::Submit(const std::string& object_colour,
                                        const std::string& release_colour) {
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
// The cycle hook.

void TaskRunner::Launch(Active& a, engine::PerceptionRequest request, hw::RobotBackend& backend) {
  using engine::PerceptionRequest;
  // A look while searching or approaching is quick and the base keeps its set-point (which the
  // backend lets expire after base_command_timeout); anything else is thought over standing.
  if (request != PerceptionRequest::kLookForObject && request != PerceptionRequest::kLookForSurface) {
    core::RobotCommand hold;
    hold.has_base = true;
    backend.Send(hold);
  }
  auto promise = std::make_shared<std::promise<Answer>>();
  a.job = Active::Job{request, promise->get_future(), a.state.time, worker_->CpuSeconds(),
                      std::nullopt};
  worker_->Post([this, ws = a.ws, state = a.state, request, &backend, promise] {
    Answer out;
    const auto wall0 = Clock::now();
    try {
      const engine::FrameSource camera = [&]() -> core::Expected<core::RgbdFrame> {
        auto frame = backend.ReadCamera();
        if (!frame) return frame;
        core::Pose2d pose = state.pose;
        double best = std::numeric_limits<double>::infinity();
        std::lock_guard<std::mutex> lock(ws->odometry_mutex);
        for (const auto& [t, p] : ws->odometry) {
          if (std::abs(t - frame->time) < best) {
            best = std::abs(t - frame->time);
            pose = p;
          }
        }
        frame->X_WC = hw::CalcCameraPose(pose, config_.camera_mount);
        return frame;
      };
      out.event = ws->answers.Answer(state, request, camera);
    } catch (const std::exception& e) {
      out.error = std::string("perception: ") + e.what();
    } catch (...) {
      out.error = "perception: unknown exception";
    }
    ws->perception_wall += std::chrono::duration<double>(Clock::now() - wall0).count();
    // The cost counts from the request, not from the start of the work: a job queued behind
    // another kept the robot's computer busy too.
    out.cpu_end = worker_->CpuSeconds();
    promise->set_value(std::move(out));
  });
}

void TaskRunner::Apply(Active& a, engine::TaskTransition t, hw::RobotBackend& backend) {
  a.state = std::move(t.next);
  const bool estop = a.state.failure == core::ErrorCode::kEStop;
  if (!estop) {
    for (const core::RobotCommand& c : t.commands) backend.Send(c);
  }
  for (const std::string& m : t.messages) {
    a.events.push_back({a.state.time - a.start_time, engine::StepNumber(a.state.step), m});
  }
}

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
    active_->ws = std::make_shared<Workspace>(engine::TaskAnswers(
        config_.task, config_.answers, r.object_filter, r.release_filter, config_.grasp_synthesiser));
    active_->start_time = snap.state.time;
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
  {
    std::lock_guard<std::mutex> lock(a.ws->odometry_mutex);
    a.ws->odometry.emplace_back(snap.state.time, snap.state.odometry);
    while (a.ws->odometry.size() > 50) a.ws->odometry.pop_front();
  }

  bool cancel = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    cancel = cancel_requested_.count(a.id) > 0;
  }
  const engine::TaskConfig& tc = config_.task;
  // The answer to the pending request, once it is ready and its robot time has passed.
  std::optional<Answer> answer;
  bool hold = false;  // hold the world during the next cycle
  struct Release {    // whatever this cycle ends in
    ControlLoop& loop;
    const bool& hold;
    ~Release() { loop.set_hold_world(hold); }
  } release{loop_, hold};
  if (a.job && !snap.estop && !cancel) {
    Active::Job& job = *a.job;
    const double factor = config_.think_factor;
    const double waited = snap.state.time - job.robot_time;
    const auto ready = [&] {
      return job.got || job.answer.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
    };
    if (!ready() && factor > 0 && config_.hold_world) {
      // The world ahead of the thinking: a free-running simulation (--speed 0) is held (the
      // next cycles let no robot time pass) until the worker's CPU time has caught up, however
      // little of the machine it gets; this cycle waits for the answer up to a period meanwhile
      // (a held cycle has no clock to keep). A paced loop (a speed, a real robot) never waits
      // here: the answer is looked for again next cycle.
      const double ahead = waited / factor - (worker_->CpuSeconds() - job.cpu_launch);
      if (ahead > 0) {
        hold = true;
        job.answer.wait_for(std::chrono::duration<double>(std::min(ahead, loop_.config().period)));
      }
    }
    if (ready() && !job.got) job.got = job.answer.get();
    // Delivered once the world has lived through what it cost: the worker's CPU time from the
    // request to the answer (a job queued behind another waited for that one too).
    if (job.got && waited >= (job.got->cpu_end - job.cpu_launch) * factor) answer = std::move(job.got);
  }
  // A rejected event is a bug in the runner: end the task rather than loop on it.
  auto internal = [&](const std::string& what) {
    a.state.outcome = engine::TaskOutcome::kFailed;
    a.state.failure = core::ErrorCode::kInternal;
    a.state.message = "internal: " + what;
  };
  auto step = [&](core::Expected<engine::TaskTransition> t) {
    if (!t) return internal(t.error().message);
    const engine::PerceptionRequest request = t->request;
    Apply(a, std::move(*t), backend);
    if (request == engine::PerceptionRequest::kNone ||
        a.state.outcome != engine::TaskOutcome::kRunning) {
      return;
    }
    // The machine asks for nothing while it awaits an answer.
    if (a.job) return internal("a second perception request while one is pending");
    Launch(a, request, backend);
  };
  if (snap.estop) {
    step(engine::Transition(a.state, engine::EStopLatched{}, tc));
  } else if (cancel) {
    step(engine::Transition(a.state, engine::CancelRequested{}, tc));
  } else if (!a.state.started) {
    step(engine::Transition(a.state, engine::TaskStarted{snap.state.time, snap.state}, tc));
  } else {
    engine::CycleMeasured cycle;
    cycle.time = snap.state.time;
    cycle.state = snap.state;
    if (auto rays = backend.ReadProximity()) {
      const core::Pose2d& X = snap.state.odometry;
      const Eigen::Isometry3d X_WB = core::ToIsometry(X);
      for (const core::ProximityReading& p : *rays) {
        engine::RayPerception r;
        r.p_WS = (X_WB * p.p_BS).head<2>();
        const Eigen::Vector3d u = X_WB.linear() * p.u_B;
        r.u_W = u.head<2>().normalized();
        r.range = p.range;
        r.hit = p.hit;
        cycle.rays.push_back(r);
      }
    }
    // While a request is pending the machine only takes the time and the pose (and asks for
    // nothing new).
    step(engine::Transition(a.state, cycle, tc));
    if (answer && a.state.outcome == engine::TaskOutcome::kRunning) {
      a.think_seconds += snap.state.time - a.job->robot_time;
      a.job.reset();
      // The worker is done with the workspace: publish what it found.
      a.findings = a.ws->answers.findings();
      a.plan_obstacles = a.ws->answers.obstacles();
      a.perception_wall = a.ws->perception_wall;
      if (answer->event) {
        step(engine::Transition(a.state, *answer->event, tc));
      } else {
        internal(answer->error.empty() ? "no answer to the request" : answer->error);
      }
    }
  }

  // Publish: step changes and the end are persisted.
  const engine::TaskState& s = a.state;
  const bool ended = s.outcome != engine::TaskOutcome::kRunning;
  const bool step_changed = engine::StepNumber(s.step) != a.last_step;
  a.last_step = engine::StepNumber(s.step);
  const auto now = Clock::now();
  const auto period = std::chrono::duration<double>(config_.publish_period);
  // The task object is rebuilt only when it is published (a step change, the end, else every
  // publish_period): a cycle that publishes nothing copies no JSON.
  if (step_changed || ended || now - a.last_publish >= period) {
    a.last_publish = now;
    TaskResult result;
    result.findings = a.findings;
    result.duration = s.time - a.start_time;
    result.wall_seconds = std::chrono::duration<double>(now - a.wall_start).count();
    result.perception_wall_seconds = a.perception_wall;
    result.think_seconds = a.think_seconds;
    result.base_travel = s.base_travel;
    result.retries = s.attempt;
    result.grasp_tracking_correction = s.tracking_correction;
    result.step_seconds = s.step_seconds;

    std::unique_lock<std::mutex> lock(mutex_);
    TaskRecord& r = records_.at(a.id)->task;
    r.step = engine::StepNumber(s.step);
    r.events = a.events;
    r.result = std::move(result);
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
                         : codec::PlanToJson(a.id, s, a.start_time, a.findings, a.plan_obstacles,
                                             config_.plan_max_points));
  }
  if (ended) {
    hold = false;  // the world goes on without the task
    active_.reset();
    loop_.set_task_active(false);
    changed_.notify_all();
  }
}

}  // namespace youbot::server
