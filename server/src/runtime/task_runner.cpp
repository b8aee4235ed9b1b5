#include "youbot/server/runtime/task_runner.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <future>

#include <pthread.h>
#include <time.h>
#include <thread>
#include <iostream>
#include <limits>

#include "youbot/core/frames.hpp"
#include "youbot/engine/task/motion_planner.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/perception/cloud/acquisition.hpp"
#include "youbot/perception/cloud/preprocessing.hpp"
#include "youbot/perception/cloud/registration.hpp"
#include "youbot/perception/grasp/grasp_generation.hpp"
#include "youbot/perception/grasp/grasp_selection.hpp"
#include "youbot/perception/place/place_planner.hpp"
#include "youbot/server/api/codec.hpp"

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

bool Ended(const std::string& status) {
  return status == "succeeded" || status == "failed" || status == "cancelled";
}

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

double Mm(double v) { return std::round(v * 1000) / 1000; }  // wire size of plan points

// x, y of every stride-th point (keep-out and obstacle sets of the planners, thinned).
Eigen::Matrix2Xd ThinXy(const Eigen::Matrix3Xd& p, Eigen::Index stride) {
  Eigen::Matrix2Xd out(2, (p.cols() + stride - 1) / stride);
  for (Eigen::Index i = 0, j = 0; i < p.cols(); i += stride, ++j) out.col(j) = p.col(i).head<2>();
  return out;
}

json GraspJson(const perception::GraspCandidate& g, std::optional<double> score) {
  json j = {{"position", Vec(g.position)}, {"approach", Vec(g.approach)},
            {"closing", Vec(g.closing)},   {"opening", g.opening},
            {"vertical", g.vertical},      {"feasible", score.has_value()}};
  if (score) j["score"] = *score;
  return j;
}

const char* NavigationModeName(engine::NavigationMode m) {
  switch (m) {
    case engine::NavigationMode::kReactive: return "reactive";
    case engine::NavigationMode::kGlobalPath: return "global_path";
    case engine::NavigationMode::kArrived: return "arrived";
  }
  return "reactive";
}

}  // namespace

struct TaskRunner::Record {
  json object;  // the task object of the contracts
  perception::ColourFilter object_filter, release_filter;
};

// What perception keeps over a task: the views, the model, the obstacles, the placing, and the
// result fields they fill. Owned by whoever answers a request: the worker while a job runs, the
// loop thread otherwise (a job holds it by shared_ptr, so a task may end while one runs).
struct TaskRunner::Workspace {
  perception::ColourFilter object_filter, release_filter;
  std::vector<perception::PointCloud> object_views, surface_views;
  perception::PointCloud object_model;
  Eigen::Matrix3Xd obstacles = Eigen::Matrix3Xd(3, 0);
  Eigen::Matrix3Xd support = Eigen::Matrix3Xd(3, 0);
  std::optional<perception::PlacingPose> placing;  // step 10's, with the object it placed
  Eigen::Matrix3Xd placed_object = Eigen::Matrix3Xd(3, 0);
  double perception_wall = 0;
  json result = json::object();
  // The base's odometry over the last cycles (the loop appends, perception reads): frames are
  // re-expressed through the pose measured nearest their time.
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
  std::shared_ptr<Workspace> ws = std::make_shared<Workspace>();
  // The request the worker is answering, if any.
  struct Job {
    engine::PerceptionRequest request;
    std::future<Answer> answer;
    double robot_time = 0;  // when it was asked
    double cpu_launch = 0;  // the worker's CPU clock then [s]
    std::optional<Answer> got;  // taken from `answer`, not yet delivered
  };
  std::optional<Job> job;
  json result = json::object();  // ws->result as of the last answer (what the loop publishes)
  Eigen::Matrix3Xd plan_obstacles = Eigen::Matrix3Xd(3, 0);  // ws->obstacles, the same
  double think_seconds = 0;       // robot time spent waiting for answers
  double perception_wall = 0;     // ws->perception_wall as of the last answer
  double start_time = 0;
  Clock::time_point wall_start = Clock::now();
  Clock::time_point last_publish = Clock::now(), last_plan{};
  int plan_step = -1;               // step and base goal of the last plan message
  std::optional<core::Pose2d> plan_goal;
  int last_step = -1;
  json events = json::array();
};

// One thread answering perception requests in order (std::async would start a thread each).
class TaskRunner::Worker {
 public:
  Worker() : thread_([this] { Run(); }) {
    if (pthread_getcpuclockid(thread_.native_handle(), &clock_) != 0) clock_ = CLOCK_MONOTONIC;
  }
  /// CPU time the worker thread has used [s] (the wall clock if the system has no such clock):
  /// what its answers cost on a computer of its own, whatever else a shared machine runs.
  double CpuSeconds() const {
    timespec t{};
    clock_gettime(clock_, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
  }
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      jobs_.clear();  // their futures report broken promises; nobody waits on them any more
    }
    cv_.notify_all();
    thread_.join();
  }
  void Post(std::function<void()> job) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    cv_.notify_one();
  }

 private:
  void Run() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
        if (stop_) return;
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool stop_ = false;
  std::thread thread_;
  clockid_t clock_ = CLOCK_MONOTONIC;
};

TaskRunner::TaskRunner(ControlLoop& loop, Store& store, ColourRegistry& colours,
                       TaskRunnerConfig config)
    : loop_(loop), store_(store), colours_(colours), config_(std::move(config)),
      worker_(std::make_unique<Worker>()) {}

TaskRunner::~TaskRunner() {
  loop_.set_cycle_hook(nullptr);
  loop_.set_hold_world(false);
  worker_.reset();  // finishes the job it runs (it may read the camera through the loop)
}

core::Expected<void> TaskRunner::Load() {
  auto tasks = store_.Tasks();
  if (!tasks) return tl::unexpected(tasks.error());
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, text] : *tasks) {
    json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) continue;
    auto record = std::make_unique<Record>();
    record->object = j;
    if (!Ended(j.value("status", ""))) {
      record->object["status"] = "cancelled";
      record->object["finished_at"] = NowIso();
      record->object["error"] = {{"code", "cancelled"},
                                 {"message", "interrupted: the server stopped while it ran"}};
      store_.PutTask(id, record->object.dump());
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
    return core::MakeError(core::ErrorCode::kBusy, "the emergency stop is engaged; release it first", "estop");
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
                           "estop");
  }
  std::unique_lock<std::mutex> lock(mutex_);
  if (queue_.size() >= kMaxQueued) {
    return core::MakeError(core::ErrorCode::kBusy,
                           std::to_string(queue_.size()) + " tasks are queued already (at most " +
                               std::to_string(kMaxQueued) + "); wait or cancel some",
                           "queue_full");
  }
  const long long id = next_id_++;
  auto record = std::make_unique<Record>();
  record->object_filter = *object_filter;
  record->release_filter = *release_filter;
  record->object = {{"id", id},
                    {"object_colour", object_colour},
                    {"release_colour", release_colour},
                    {"status", "queued"},
                    {"step", 0},
                    {"step_name", std::string(engine::TaskStepName(0))},
                    {"created_at", NowIso()},
                    {"started_at", nullptr},
                    {"finished_at", nullptr},
                    {"error", nullptr},
                    {"events", json::array()},
                    {"result", json::object()}};
  const json object = record->object;
  records_[id] = std::move(record);
  queue_.push_back(id);
  lock.unlock();
  if (auto ok = store_.PutTask(id, object.dump()); !ok) return tl::unexpected(ok.error());
  if (event_observer_) event_observer_(object);
  changed_.notify_all();
  return object;
}

TaskRunner::Page TaskRunner::List(std::size_t limit, long long before) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Page page;
  auto it = before > 0 ? records_.lower_bound(before) : records_.end();
  while (it != records_.begin() && page.tasks.size() < limit) {
    --it;
    page.tasks.push_back(it->second->object);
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
      json& o = records_.at(id)->object;
      o["status"] = "cancelled";
      o["finished_at"] = NowIso();
      o["error"] = {{"code", "cancelled"}, {"message", "cancelled before it started (" + reason + ")"}};
      cancelled.push_back(o);
    }
    queue_.clear();
    if (running_id_ != 0) cancel_requested_[running_id_] = true;  // the loop ends it within a cycle
  }
  for (const json& o : cancelled) Publish(o, true);
  changed_.notify_all();
}

core::Expected<json> TaskRunner::Get(long long id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = records_.find(id);
  if (it == records_.end()) {
    return core::MakeError(core::ErrorCode::kNotFound, "no task " + std::to_string(id), "task");
  }
  return it->second->object;
}

core::Expected<json> TaskRunner::Cancel(long long id) {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto it = records_.find(id);
  if (it == records_.end()) {
    return core::MakeError(core::ErrorCode::kNotFound, "no task " + std::to_string(id), "task");
  }
  json& o = it->second->object;
  if (Ended(o.value("status", ""))) {
    return core::MakeError(core::ErrorCode::kBusy,
                           "task " + std::to_string(id) + " has already ended (" +
                               o.value("status", "") + ")",
                           "task_finished");
  }
  if (o["status"] == "queued") {
    queue_.erase(std::remove(queue_.begin(), queue_.end(), id), queue_.end());
    o["status"] = "cancelled";
    o["finished_at"] = NowIso();
    o["error"] = {{"code", "cancelled"}, {"message", "cancelled before it started"}};
    const json copy = o;
    lock.unlock();
    Publish(copy, true);
    changed_.notify_all();
    return copy;
  }
  // Running: the loop ends it at its next cycle (the robot brought to rest, a pending
  // perception answer discarded) and publishes the end on the stream; no HTTP thread waits.
  cancel_requested_[id] = true;
  o["cancel_requested"] = true;
  return o;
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
    return it == records_.end() || Ended(it->second->object.value("status", ""));
  });
  const auto it = records_.find(id);
  if (!ok || it == records_.end()) return std::nullopt;
  return it->second->object;
}

void TaskRunner::Shutdown() {
  std::vector<std::pair<long long, json>> writes;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, r] : records_) {
      if (Ended(r->object.value("status", ""))) continue;
      r->object["status"] = "cancelled";
      r->object["finished_at"] = NowIso();
      r->object["error"] = {{"code", "cancelled"}, {"message", "the server shut down"}};
      writes.emplace_back(id, r->object);
    }
    queue_.clear();
    running_id_ = 0;
  }
  for (const auto& [id, object] : writes) Publish(object, true);
  changed_.notify_all();
}

void TaskRunner::Publish(const json& object, bool persist) {
  if (persist) {
    if (auto ok = store_.PutTask(object.at("id").get<long long>(), object.dump()); !ok) {
      std::cerr << "{\"level\":\"error\",\"msg\":\"task not persisted: " << ok.error().message
                << "\"}" << std::endl;
    }
  }
  if (event_observer_) event_observer_(object);
}

// ---------------------------------------------------------------------------------------------
// Perception: the machine's requests, answered from camera frames.

namespace {

struct Look {
  bool ok = false;
  perception::SegmentedClouds clouds;
};

}  // namespace

std::optional<engine::TaskEvent> TaskRunner::Perceive(Workspace& a, const engine::TaskState& s,
                                                      engine::PerceptionRequest request,
                                                      hw::RobotBackend& backend) const {
  using engine::PerceptionRequest;
  const auto wall0 = Clock::now();
  const engine::TaskConfig& tc = config_.task;

  // One frame, re-expressed through odometry (a real robot knows X_WC only through it).
  auto look = [&](const perception::ColourFilter& filter) {
    Look out;
    auto frame = backend.ReadCamera();
    if (!frame) return out;
    core::Pose2d pose = s.pose;
    {
      double best = std::numeric_limits<double>::infinity();
      std::lock_guard<std::mutex> lock(a.odometry_mutex);
      for (const auto& [t, p] : a.odometry) {
        if (std::abs(t - frame->time) < best) {
          best = std::abs(t - frame->time);
          pose = p;
        }
      }
    }
    frame->X_WC = hw::CalcCameraPose(pose, config_.camera_mount);
    perception::AcquisitionParams params;
    params.stride = config_.camera_stride;
    auto clouds = perception::AcquireClouds(*frame, filter, params);
    if (!clouds) return out;
    out.ok = true;
    out.clouds = std::move(*clouds);
    return out;
  };
  auto sighting = [&](const Look& l) {
    engine::TargetSighted e;
    if (!l.ok || l.clouds.target.empty()) return e;
    const Eigen::Matrix3Xd& p = l.clouds.target.points;
    e.found = true;
    e.points = static_cast<int>(p.cols());
    e.p_WCentroid = perception::CalcCentroid(p);
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < p.cols(); ++i) {
      const double d = std::hypot(p(0, i) - s.pose.x, p(1, i) - s.pose.y);
      if (d < best) {
        best = d;
        e.p_WNearest = p.col(i);
      }
    }
    return e;
  };
  // Obstacle points within `radius` (x, y) of p_WO and at least z_min high, without the robot
  // itself (points near the capturing base centre).
  auto around = [&](const perception::PointCloud& obst, const Eigen::Vector3d& p_WO, double radius,
                    double z_min) {
    std::vector<Eigen::Index> keep;
    for (Eigen::Index i = 0; i < obst.points.cols(); ++i) {
      const Eigen::Vector3d p = obst.points.col(i);
      if (p.z() < z_min || (p - p_WO).head<2>().norm() > radius) continue;
      if (std::hypot(p.x() - s.pose.x, p.y() - s.pose.y) < config_.own_body_radius) continue;
      keep.push_back(i);
    }
    return Eigen::Matrix3Xd(obst.points(Eigen::all, keep));
  };

  std::optional<engine::TaskEvent> event;
  switch (request) {
    case PerceptionRequest::kNone:
      break;
    case PerceptionRequest::kLookForObject:
      event = sighting(look(a.object_filter));
      break;
    case PerceptionRequest::kLookForSurface:
      event = sighting(look(a.release_filter));
      break;
    case PerceptionRequest::kAddObjectView: {
      Look l = look(a.object_filter);
      engine::TargetSighted e = sighting(l);
      if (e.found) {
        a.object_views.push_back(l.clouds.target);
        const Eigen::Matrix3Xd kept = around(l.clouds.obstacles, e.p_WCentroid,
                                             config_.obstacle_radius, -1e9);
        a.obstacles.conservativeResize(3, a.obstacles.cols() + kept.cols());
        a.obstacles.rightCols(kept.cols()) = kept;
        // What stands around it (not the robot, not floor noise), for choosing view poses.
        const Eigen::Matrix3Xd near = around(l.clouds.obstacles, e.p_WCentroid, 1.5, 0.03);
        e.obstacles = ThinXy(near, near.cols() / 3000 + 1);
      }
      event = e;
      break;
    }
    case PerceptionRequest::kAddSurfaceView: {
      Look l = look(a.release_filter);
      const engine::TargetSighted e = sighting(l);
      if (e.found) a.surface_views.push_back(l.clouds.target);
      event = e;
      break;
    }
    case PerceptionRequest::kSynthesiseGrasps: {
      engine::GraspsSynthesised e;
      if (a.object_views.empty()) {
        e.reason = engine::FailureReason::kObjectNotFound;
        e.message = "no view of the object was acquired";
        event = e;
        break;
      }
      // Views differ by the odometry's drift while circling (planar: x, y, yaw); a small
      // symmetric object defeats plain ICP, hence the normal-aware consensus search
      // (perception/cloud/registration.hpp).
      perception::RegistrationParams merge;
      merge.planar = true;
      merge.normal_weight = 0.05;
      merge.search_translation = config_.merge_search;
      merge.max_correction_translation = config_.merge_search + 0.02;
      // Views a quarter circle apart share little of a thin can's side (15–18 % of a view's
      // points at 2 mm RMS on a 2.6 cm can): that is still a registration.
      merge.min_overlap = 0.1;
      merge.fine_correspondence = 0.004;
      // The latest view is the reference: odometry drifts while circling (a few cm over the
      // circle), and the grasp is executed from where the robot believes it is now, so the
      // model belongs where the last view saw the object.
      const std::vector<perception::PointCloud> newest_first(a.object_views.rbegin(),
                                                             a.object_views.rend());
      auto merged = perception::MergeViews(newest_first, merge);
      if (merged) {
        a.object_model = merged->cloud;
      } else {
        a.object_model = a.object_views.front();
        for (std::size_t i = 1; i < a.object_views.size(); ++i) {
          perception::AppendCloud(a.object_views[i], &a.object_model);
        }
      }
      auto oriented = perception::PreprocessCloud(a.object_model);
      if (!oriented) {
        e.reason = engine::FailureReason::kNoGrasp;
        e.message = "pre-processing: " + oriented.error().message;
        event = e;
        break;
      }
      perception::GenerationParams gen;
      gen.gripper.finger_offset = tc.gripper_min;
      gen.gripper.stroke = tc.gripper_max - tc.gripper_min;
      gen.min_squeeze = tc.empty_margin;  // what the grasp check in step 6 calls held
      const auto candidates = perception::GenerateGrasps(*oriented, gen);
      perception::SelectionParams sel;
      sel.gripper = gen.gripper;
      sel.X_WB_now = s.pose;
      sel.q_now = s.q;
      sel.align_rho4 = config_.align_rho4;
      auto ranked = perception::SelectGrasps(tc.arm, candidates, *oriented, a.obstacles, sel);
      a.result["admissible_grasps"] = candidates.size();
      json listed = json::array();  // what the dashboard draws: the best feasible, else admissible
      if (ranked) {
        for (const perception::ScoredGrasp& g : *ranked) {
          if (static_cast<int>(listed.size()) >= config_.grasp_candidates) break;
          listed.push_back(GraspJson(g.grasp, g.score));
        }
      } else {
        for (const perception::GraspCandidate& g : candidates) {
          if (static_cast<int>(listed.size()) >= config_.grasp_candidates) break;
          listed.push_back(GraspJson(g, std::nullopt));
        }
      }
      a.result["grasp_candidates"] = std::move(listed);
      if (!ranked) {
        e.reason = candidates.empty() ? engine::FailureReason::kNoGrasp
                                      : engine::FailureReason::kUnreachable;
        e.message = std::to_string(candidates.size()) + " admissible grasps, none feasible: " +
                    ranked.error().message;
        a.result["feasible_grasps"] = 0;
        event = e;
        break;
      }
      const perception::ScoredGrasp& best = ranked->front();
      e.ok = true;
      e.plan.X_WE = best.X_WE;
      e.plan.X_WE_pregrasp = best.X_WE_pregrasp;
      e.plan.base = best.configuration.base;
      e.plan.redundancy = best.redundancy;
      e.plan.opening = best.grasp.opening;
      e.plan.admissible = static_cast<int>(candidates.size());
      e.plan.feasible = static_cast<int>(ranked->size());
      e.plan.score = best.score;
      // What the chassis keeps off when lifting moves the base (whole-robot segment).
      e.plan.keepout = ThinXy(a.obstacles, std::max<Eigen::Index>(1, a.obstacles.cols() / 3000));
      a.result["feasible_grasps"] = ranked->size();
      a.result["chosen_grasp"] = {{"position", Vec(best.grasp.position)},
                                  {"approach", Vec(best.grasp.approach)},
                                  {"closing", Vec(best.grasp.closing)},
                                  {"opening", best.grasp.opening},
                                  {"vertical", best.grasp.vertical},
                                  {"score", best.score},
                                  {"base", codec::ToJson(best.configuration.base)},
                                  {"rho2", best.redundancy.rho2}};
      event = e;
      break;
    }
    case PerceptionRequest::kTrackObject: {
      engine::ObjectTracked e;
      Look l = look(a.object_filter);
      if (l.ok && l.clouds.target.size() >= 30 && a.object_model.size() >= 10) {
        perception::RegistrationParams params;
        params.planar = true;
        auto reg = perception::RegisterClouds(a.object_model.points, l.clouds.target.points,
                                              Eigen::Isometry3d::Identity(), params);
        if (reg) {
          const Eigen::Isometry3d motion = reg->T.inverse();
          if (motion.translation().norm() < 0.1) {
            e.ok = true;
            e.X_motion = motion;
            a.object_model.points = motion * a.object_model.points;
          }
        }
      }
      event = e;
      break;
    }
    case PerceptionRequest::kSolvePlacing: {
      engine::PlacingSolved e;
      int n = 0;
      for (const auto& v : a.surface_views) n += v.size();
      a.support.resize(3, n);
      int k = 0;
      for (const auto& v : a.surface_views) {
        a.support.middleCols(k, v.size()) = v.points;
        k += v.size();
      }
      if (n == 0 || a.object_model.empty()) {
        e.message = "no view of the release surface";
        event = e;
        break;
      }
      // Without the flying pixels at the object's edges (density filter, seed 5.4): one stray
      // point below or beside it would set the release height or veto a fit.
      const Eigen::Matrix3Xd object =
          a.object_model.points(Eigen::all, perception::CalcDensityFilter(a.object_model.points, 10, 3.0));
      // Only the band of the surface the arm reaches from its near side (a vertical tool
      // reaches about 0.15 m past the chassis front): points within place_band of the nearest,
      // widened for an object longer than that (a 15 cm bar fits no 12 cm strip).
      const double extent = object.cols() ? (object.topRows<2>().rowwise().maxCoeff() -
                                             object.topRows<2>().rowwise().minCoeff()).norm()
                                          : 0.0;
      const double place_band = std::max(config_.place_band, extent + 0.04);
      double nearest = std::numeric_limits<double>::infinity();
      for (Eigen::Index i = 0; i < a.support.cols(); ++i) {
        nearest = std::min(nearest, std::hypot(a.support(0, i) - s.pose.x, a.support(1, i) - s.pose.y));
      }
      std::vector<Eigen::Index> band;
      for (Eigen::Index i = 0; i < a.support.cols(); ++i) {
        if (std::hypot(a.support(0, i) - s.pose.x, a.support(1, i) - s.pose.y) <=
            nearest + place_band) {
          band.push_back(i);
        }
      }
      Eigen::Matrix3Xd reachable(3, static_cast<Eigen::Index>(band.size()));
      for (std::size_t i = 0; i < band.size(); ++i) {
        reachable.col(static_cast<Eigen::Index>(i)) = a.support.col(band[i]);
      }
      auto placing = perception::SolvePlacingPose(perception::PlaceParams{}, object,
                                                  s.grasp.X_WE, reachable);
      if (!placing) {
        e.reason = placing.error().condition == "object_larger_than_surface"
                       ? engine::FailureReason::kUnreachable
                       : engine::FailureReason::kReleaseSurfaceNotFound;
        e.message = placing.error().message;
        event = e;
        break;
      }
      e.ok = true;
      e.X_WE = placing->X_WE;
      e.X_WO = placing->X_WO;
      a.placing = *placing;
      a.placed_object = object;
      a.result["placing_pose"] = {{"object", codec::ToJson(placing->X_WO)},
                                  {"tcp", codec::ToJson(placing->X_WE)},
                                  {"surface_height", placing->surface_height},
                                  {"clearance", placing->clearance},
                                  {"concave", placing->concave}};
      event = e;
      break;
    }
    case PerceptionRequest::kVerifyPlacement: {
      engine::PlacementVerified e;
      Look l = look(a.object_filter);
      const Eigen::Matrix3Xd& p = l.clouds.target.points;
      if (l.ok && p.cols() >= 20) {
        const double top = a.result.contains("placing_pose")
                               ? a.result["placing_pose"].value("surface_height", 0.0)
                               : s.place.X_WO.translation().z();
        const Eigen::Vector3d c = perception::CalcCentroid(p);
        const double highest = p.row(2).maxCoeff();
        const double off = (c - s.place.X_WO.translation()).head<2>().norm();
        e.seen = true;
        e.on_surface = highest > top + 0.005 && off < 0.12;
        e.message = std::to_string(p.cols()) + " points, highest " + std::to_string(highest) +
                    " m (surface " + std::to_string(top) + " m), " + std::to_string(off) +
                    " m from the placing pose";
        a.result["placement_seen"] = {{"points", p.cols()}, {"highest", highest},
                                      {"offset", off}, {"on_surface", e.on_surface}};
      } else {
        a.result["placement_seen"] = nullptr;
      }
      event = e;
      break;
    }
    case PerceptionRequest::kPlanPlace: {
      engine::PlaceMotionPlanned e;
      const Eigen::Matrix2Xd keepout =
          ThinXy(a.support, std::max<Eigen::Index>(1, a.support.cols() / 3000));
      const Eigen::Isometry3d X_WE = s.place.X_WE;
      // From above with the full joint margin, then with less; last, for a pose too high for
      // the vertical tool to come down to (joint 4 bounds a vertical tool's TCP at about
      // 0.23 m), in and out horizontally from the robot's side, just above the release height.
      Eigen::Vector2d back(s.pose.x - X_WE.translation().x(), s.pose.y - X_WE.translation().y());
      back = back.norm() > 1e-6 ? back.normalized() : Eigen::Vector2d::UnitX();
      struct Attempt {
        double margin;
        Eigen::Isometry3d X, pre, retreat;
        bool sideways;
        double tilt;
        Eigen::Isometry3d X_WO;  // the object at release
        bool along_approach;     // the retreat goes back along the approach, not up
      };
      // The way in and out of a release pose X: from above, or horizontally from the robot's side.
      auto attempt = [&](double margin, const Eigen::Isometry3d& X, bool sideways, double tilt,
                         const Eigen::Isometry3d& X_WO) {
        Attempt t{margin, X, X, X, sideways, tilt, X_WO, false};
        if (sideways) {
          t.pre.translation() += Eigen::Vector3d(0.05 * back.x(), 0.05 * back.y(), 0.01);
          t.retreat.translation() += Eigen::Vector3d(0.06 * back.x(), 0.06 * back.y(), 0.015);
        } else {
          t.pre.translation().z() += tc.preplace_height;
          // After the release the fingers of a side or inclined grasp withdraw along its
          // approach (rising, the lower finger drags the object off); else straight up.
          const Eigen::Vector3d approach = X.linear().col(2);
          t.along_approach = tilt == 0 && approach.head<2>().norm() > 0.1;
          t.retreat.translation() += t.along_approach ? Eigen::Vector3d(-tc.retreat_height * approach)
                                                      : Eigen::Vector3d(0, 0, tc.retreat_height);
        }
        return t;
      };
      std::vector<Attempt> attempts = {attempt(0.05, X_WE, false, 0, s.place.X_WO),
                                       attempt(0.02, X_WE, false, 0, s.place.X_WO),
                                       attempt(0.02, X_WE, true, 0, s.place.X_WO)};
      // A grasp from the side or inclined: the stand must be on the side its approach comes
      // from; the object turned so that it comes from the robot's (±0.4, ±0.8 rad off that).
      if (a.placing) {
        for (const double turn : {0.0, 0.4, -0.4, 0.8, -0.8}) {
          const auto turned = perception::CalcTurnedPlacing(perception::PlaceParams{}, *a.placing,
                                                            a.placed_object,
                                                            Eigen::Rotation2Dd(turn) * -back);
          if (turned) attempts.push_back(attempt(0.02, turned->X_WE, false, 0, turned->X_WO));
        }
      }
      // Last, the tool tilted about its closing axis (a higher TCP for the arm's pitch joints):
      // the object turned so that the tilt points away from the robot, in the arm's plane;
      // tilts from which it falls back flat when let go (CalcTiltedPlacing). Coming down from
      // above, or in from the robot's side.
      if (a.placing) {
        // π/2 lays it on a side (a box; CalcTiltedPlacing refuses a can): a horizontal tool
        // reaches far higher.
        for (const double tilt : {0.2, 0.28, 0.35, 0.5, M_PI / 2}) {
          for (const double turn : {0.0, 0.4, -0.4}) {
            const Eigen::Vector2d toward = Eigen::Rotation2Dd(turn) * -back;
            const auto tilted = perception::CalcTiltedPlacing(
                perception::PlaceParams{}, *a.placing, a.placed_object, toward, tilt);
            if (!tilted) continue;
            for (const bool sideways : {false, true}) {
              attempts.push_back(attempt(0.02, tilted->X_WE, sideways, tilt, tilted->X_WO));
            }
          }
        }
      }
      // Each also with the gripper turned by a half turn about its approach (the same grasp,
      // fingers swapped): with the arm plane fixed by a tilt, joint 5 alone sets the roll, and
      // its range leaves a 0.8 rad gap.
      {
        const Eigen::Isometry3d half_turn(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()));
        std::vector<Attempt> both;
        for (const Attempt& t : attempts) {
          both.push_back(t);
          both.push_back({t.margin, t.X * half_turn, t.pre * half_turn, t.retreat * half_turn,
                          t.sideways, t.tilt, t.X_WO, t.along_approach});
        }
        attempts = std::move(both);
      }
      core::Expected<engine::WholeBodyConfiguration> config =
          core::MakeError(core::ErrorCode::kUnreachable, "not planned");
      const Attempt* chosen = nullptr;
      for (const Attempt& t : attempts) {
        auto c = engine::SolveSupportConfiguration(tc.arm, t.X, s.pose, keepout,
                                                   config_.chassis_clearance, t.margin,
                                                   {t.pre, t.retreat}, config_.align_rho4);
        if (!config) config = c;  // the first error is the one reported
        if (c) {
          config = c;
          chosen = &t;
          break;
        }
      }
      if (chosen == nullptr) {
        // Where it was asked to reach, and how near the support's points come to the robot,
        // for whoever reads the task's events.
        double near_robot = std::numeric_limits<double>::infinity();
        for (Eigen::Index i = 0; i < keepout.cols(); ++i) {
          near_robot = std::min(near_robot, std::hypot(keepout(0, i) - s.pose.x, keepout(1, i) - s.pose.y));
        }
        const Eigen::Vector3d approach = X_WE.linear().col(2);
        char where[240];
        std::snprintf(where, sizeof where,
                      " (%zu attempts; TCP at (%.3f, %.3f, %.3f) m, approach %.2f rad off vertical; "
                      "%ld support points, the nearest %.3f m from the base)",
                      attempts.size(), X_WE.translation().x(), X_WE.translation().y(),
                      X_WE.translation().z(), std::acos(std::clamp(-approach.z(), -1.0, 1.0)),
                      static_cast<long>(keepout.cols()), near_robot);
        e.message = config.error().message + where;
        event = e;
        break;
      }
      e.ok = true;
      e.plan.X_WE = chosen->X;
      e.plan.X_WE_preplace = chosen->pre;
      // Straight up is the task's own (Rise: less when the whole robot reaches no higher).
      if (chosen->sideways || chosen->along_approach) {
        e.plan.X_WE_retreat = chosen->retreat;
      }
      a.result["place_approach"] = chosen->sideways ? "horizontal" : chosen->tilt != 0 ? "tilted" : "vertical";
      a.result["place_tilt"] = chosen->tilt;
      if (!chosen->X.isApprox(X_WE)) {
        a.result["placing_pose"]["tcp"] = codec::ToJson(chosen->X);
        a.result["placing_pose"]["object"] = codec::ToJson(chosen->X_WO);
      }
      e.plan.base = config->base;
      e.plan.q = config->q;
      e.plan.keepout = keepout;
      a.result["place_base"] = codec::ToJson(config->base);
      event = e;
      break;
    }
  }
  a.perception_wall += std::chrono::duration<double>(Clock::now() - wall0).count();
  return event;
}

// ---------------------------------------------------------------------------------------------
// What the robot plans and perceives, for the dashboard (stream message `plan`).

json TaskRunner::PlanJson(const Active& a) const {
  const engine::TaskState& s = a.state;
  json plan = {{"task_id", a.id}, {"active", true}, {"step", s.step}, {"time", s.time - a.start_time}};
  std::optional<core::Pose2d> goal;
  const bool navigating = s.step == 2 || s.step == 8;
  if (s.base_goal_set) {
    goal = s.base_goal;
  } else if ((s.step == 5 || s.step == 6) && a.result.contains("chosen_grasp")) {
    goal = s.grasp.base;
  } else if (s.step >= 11 && a.result.contains("place_base")) {
    goal = s.place.base;
  }
  json path = json::array({json::array({Mm(s.pose.x), Mm(s.pose.y)})});
  if (goal) {
    if (navigating && s.navigation.mode == engine::NavigationMode::kGlobalPath) {
      for (std::size_t k = static_cast<std::size_t>(std::max(0, s.navigation.path_segment + 1));
           k < s.navigation.path.size(); ++k) {
        path.push_back({Mm(s.navigation.path[k].x()), Mm(s.navigation.path[k].y())});
      }
    }
    path.push_back({Mm(goal->x), Mm(goal->y)});
    plan["base_goal"] = codec::ToJson(*goal);
  } else {
    plan["base_goal"] = nullptr;
  }
  plan["base_path"] = std::move(path);
  plan["navigation_mode"] = navigating ? NavigationModeName(s.navigation.mode) : (goal ? "direct" : "none");
  if (s.target_known) plan["target"] = Vec(s.p_WTarget);
  // The navigator's perceptions S_o (x, y, age) and the obstacle cloud of grasp selection,
  // thinned by a stride to plan_max_points each.
  const auto& memory = s.navigation.memory.points;
  const std::size_t cap = static_cast<std::size_t>(std::max(1, config_.plan_max_points));
  json nav = json::array();
  for (std::size_t i = 0, stride = memory.size() / cap + 1; i < memory.size(); i += stride) {
    nav.push_back({Mm(memory[i].p_W.x()), Mm(memory[i].p_W.y()), Mm(s.time - memory[i].time)});
  }
  plan["obstacles"] = std::move(nav);
  json cloud = json::array();
  const auto n = static_cast<std::size_t>(a.plan_obstacles.cols());
  for (std::size_t i = 0, stride = n / cap + 1; i < n; i += stride) {
    const auto c = a.plan_obstacles.col(static_cast<Eigen::Index>(i));
    cloud.push_back({Mm(c.x()), Mm(c.y()), Mm(c.z())});
  }
  plan["grasp_obstacles"] = std::move(cloud);
  return plan;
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
    try {
      if (request == PerceptionRequest::kAddObjectView && state.view == 0) {
        ws->object_views.clear();  // a new round of views (a retry starts over)
        ws->obstacles.resize(3, 0);
      }
      if (request == PerceptionRequest::kAddSurfaceView && state.view == 0) ws->surface_views.clear();
      out.event = Perceive(*ws, state, request, backend);
    } catch (const std::exception& e) {
      out.error = std::string("perception: ") + e.what();
    } catch (...) {
      out.error = "perception: unknown exception";
    }
    // The cost counts from the request, not from the start of the work: a job queued behind
    // another kept the robot's computer busy too.
    out.cpu_end = worker_->CpuSeconds();
    promise->set_value(std::move(out));
  });
}

void TaskRunner::Apply(Active& a, engine::TaskTransition t, hw::RobotBackend& backend) {
  a.state = std::move(t.next);
  const bool estop = a.state.failure == engine::FailureReason::kEStop;
  if (!estop) {
    for (const core::RobotCommand& c : t.commands) backend.Send(c);
  }
  for (const std::string& m : t.messages) {
    a.events.push_back({{"time", a.state.time - a.start_time}, {"step", a.state.step}, {"message", m}});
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
    active_->ws->object_filter = r.object_filter;
    active_->ws->release_filter = r.release_filter;
    active_->start_time = snap.state.time;
    running_id_ = id;
    r.object["status"] = "running";
    r.object["started_at"] = NowIso();
    const json copy = r.object;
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
    if (!ready() && factor > 0) {
      // The world ahead of the thinking: a free-running simulation (--speed 0) is held (the
      // next cycles let no robot time pass) until the worker's CPU time has caught up, however
      // little of the machine it gets; this cycle waits for the answer up to a period meanwhile.
      const double ahead = waited / factor - (worker_->CpuSeconds() - job.cpu_launch);
      if (ahead > 0) {
        hold = config_.hold_world;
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
    a.state.failure = engine::FailureReason::kUnreachable;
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
      a.result = a.ws->result;
      a.plan_obstacles = a.ws->obstacles;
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
  const bool step_changed = s.step != a.last_step;
  a.last_step = s.step;
  json result = a.result;
  result["duration"] = s.time - a.start_time;
  result["wall_seconds"] = std::chrono::duration<double>(Clock::now() - a.wall_start).count();
  result["perception_wall_seconds"] = a.perception_wall;
  result["think_seconds"] = a.think_seconds;
  result["base_travel"] = s.base_travel;
  result["retries"] = s.attempt;
  result["grasp_tracking_correction"] = s.tracking_correction;
  json durations = json::object();
  for (int i = 0; i < engine::kNumTaskSteps; ++i) {
    durations[std::string(engine::TaskStepName(i))] = s.step_seconds[static_cast<std::size_t>(i)];
  }
  result["step_durations"] = durations;

  std::unique_lock<std::mutex> lock(mutex_);
  Record& r = *records_.at(a.id);
  r.object["step"] = s.step;
  r.object["step_name"] = std::string(engine::TaskStepName(s.step));
  r.object["events"] = a.events;
  r.object["result"] = result;
  if (ended) {
    switch (s.outcome) {
      case engine::TaskOutcome::kSucceeded: r.object["status"] = "succeeded"; break;
      case engine::TaskOutcome::kCancelled: r.object["status"] = "cancelled"; break;
      default: r.object["status"] = "failed"; break;
    }
    r.object["finished_at"] = NowIso();
    if (s.outcome != engine::TaskOutcome::kSucceeded) {
      r.object["error"] = {{"code", std::string(engine::to_string(s.failure))},
                           {"message", s.message},
                           {"step", s.step}};
    }
    cancel_requested_.erase(a.id);
    running_id_ = 0;
  }
  const json copy = r.object;
  lock.unlock();
  const auto now = Clock::now();
  const auto period = std::chrono::duration<double>(config_.publish_period);
  if (step_changed || ended || now - a.last_publish >= period) {
    a.last_publish = now;
    Publish(copy, step_changed || ended);
  }
  // A plan message on every step change and new base goal, else every publish_period.
  std::optional<core::Pose2d> goal;
  if (s.base_goal_set) goal = s.base_goal;
  const bool new_goal =
      goal.has_value() != a.plan_goal.has_value() ||
      (goal && (std::hypot(goal->x - a.plan_goal->x, goal->y - a.plan_goal->y) > 0.05 ||
                std::abs(core::WrapAngle(goal->yaw - a.plan_goal->yaw)) > 0.1));
  if (plan_observer_ &&
      (ended || s.step != a.plan_step || new_goal || now - a.last_plan >= period)) {
    a.last_plan = now;
    a.plan_step = s.step;
    a.plan_goal = goal;
    plan_observer_(ended ? json{{"task_id", a.id}, {"active", false}} : PlanJson(a));
  }
  if (ended) {
    hold = false;  // the world goes on without the task
    active_.reset();
    loop_.set_task_active(false);
    changed_.notify_all();
  }
}

}  // namespace youbot::server
