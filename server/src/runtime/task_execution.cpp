#include "youbot/server/runtime/task_execution.hpp"

#include <cmath>
#include <limits>
#include <numeric>

#include "youbot/core/frames.hpp"
#include "youbot/server/runtime/job_thread.hpp"

namespace youbot::server {

using Clock = std::chrono::steady_clock;
using engine::PerceptionRequest;

// The answers over a task (the engine's TaskAnswers: views, model, obstacles, placing) and the
// odometry frames are re-expressed through. Used by the worker while a job runs, by the loop
// thread otherwise (a job holds it by shared_ptr, so a task may end while one runs).
struct TaskExecution::Workspace {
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
struct TaskExecution::Answer {
  std::optional<engine::TaskEvent> event;
  std::string error;   // what the worker caught
  double cpu_end = 0;  // the worker thread's CPU clock when it answered [s]
};

// The request the worker is answering.
struct TaskExecution::Job {
  PerceptionRequest request;
  std::future<Answer> answer;
  double robot_time = 0;      // when it was asked
  double cpu_launch = 0;      // the worker's CPU clock then [s]
  std::optional<Answer> got;  // taken from `answer`, not yet delivered
};

TaskExecution::TaskExecution(const TaskRunnerConfig& config, JobThread& worker,
                             const perception::ColourFilter& object_filter,
                             const perception::ColourFilter& release_filter, double start_time)
    : config_(config), worker_(worker),
      ws_(std::make_shared<Workspace>(engine::TaskAnswers(config.task, config.answers, object_filter,
                                                          release_filter, config.grasp_synthesiser))),
      start_time_(start_time) {}

TaskExecution::~TaskExecution() = default;

TaskResult TaskExecution::Result() const {
  TaskResult result;
  result.findings = findings_;
  result.duration = state_.time - start_time_;
  result.wall_seconds = std::chrono::duration<double>(Clock::now() - wall_start_).count();
  result.perception_wall_seconds = perception_wall_;
  result.think_seconds = std::accumulate(step_think_.begin(), step_think_.end(), 0.0);
  result.base_travel = state_.base_travel;
  result.retries = state_.attempt;
  result.grasp_tracking_correction = state_.tracking_correction;
  result.step_seconds = state_.step_seconds;
  result.step_think_seconds = step_think_;
  result.search = state_.search;
  result.end_time = state_.time;
  result.memory = state_.memory;
  return result;
}

void TaskExecution::Launch(PerceptionRequest request, hw::RobotBackend& backend) {
  // A look while searching or approaching is quick and the base keeps its set-point (which the
  // backend lets expire after base_command_timeout); anything else is thought over standing.
  if (request != PerceptionRequest::kLookForObject && request != PerceptionRequest::kLookForSurface) {
    core::RobotCommand hold;
    hold.has_base = true;
    backend.Send(hold);
  }
  auto promise = std::make_shared<std::promise<Answer>>();
  job_ = std::make_unique<Job>(Job{request, promise->get_future(), state_.time, worker_.CpuSeconds(),
                                   std::nullopt});
  worker_.Post([ws = ws_, state = state_, request, &backend, promise,
                mount = config_.camera_mount, &worker = worker_] {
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
        frame->X_WC = hw::CalcCameraPose(pose, mount);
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
    out.cpu_end = worker.CpuSeconds();
    promise->set_value(std::move(out));
  });
}

void TaskExecution::Apply(engine::TaskTransition t, hw::RobotBackend& backend) {
  state_ = std::move(t.next);
  if (state_.failure != core::ErrorCode::kEStop) {
    for (const core::RobotCommand& c : t.commands) backend.Send(c);
  }
  for (const std::string& m : t.messages) {
    events_.push_back({state_.time - start_time_, engine::StepNumber(state_.step), m});
  }
}

// A rejected event is a bug in the runner: end the task rather than loop on it.
void TaskExecution::Internal(const std::string& what) {
  state_.outcome = engine::TaskOutcome::kFailed;
  state_.failure = core::ErrorCode::kInternal;
  state_.message = "internal: " + what;
}

void TaskExecution::Step(core::Expected<engine::TaskTransition> t, hw::RobotBackend& backend) {
  if (!t) return Internal(t.error().message);
  const PerceptionRequest request = t->request;
  Apply(std::move(*t), backend);
  if (request == PerceptionRequest::kNone || ended()) return;
  // The machine asks for nothing while it awaits an answer.
  if (job_) return Internal("a second perception request while one is pending");
  Launch(request, backend);
}

std::optional<TaskExecution::Answer> TaskExecution::TakeAnswer(const RobotSnapshot& snap,
                                                               double period, bool* hold) {
  Job& job = *job_;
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
    const double ahead = waited / factor - (worker_.CpuSeconds() - job.cpu_launch);
    if (ahead > 0) {
      *hold = true;
      job.answer.wait_for(std::chrono::duration<double>(std::min(ahead, period)));
    }
  }
  if (ready() && !job.got) job.got = job.answer.get();
  // Delivered once the world has lived through what it cost: the worker's CPU time from the
  // request to the answer (a job queued behind another waited for that one too).
  if (job.got && waited >= (job.got->cpu_end - job.cpu_launch) * factor) return std::move(job.got);
  return std::nullopt;
}

bool TaskExecution::Cycle(hw::RobotBackend& backend, const RobotSnapshot& snap, bool cancel,
                          double period) {
  {
    std::lock_guard<std::mutex> lock(ws_->odometry_mutex);
    ws_->odometry.emplace_back(snap.state.time, snap.state.odometry);
    while (ws_->odometry.size() > 50) ws_->odometry.pop_front();
  }
  const engine::TaskConfig& tc = config_.task;
  bool hold = false;
  std::optional<Answer> answer;
  if (job_ && !snap.estop && !cancel) answer = TakeAnswer(snap, period, &hold);

  if (snap.estop) {
    Step(engine::Transition(state_, engine::EStopLatched{}, tc), backend);
  } else if (cancel) {
    Step(engine::Transition(state_, engine::CancelRequested{}, tc), backend);
  } else if (!state_.started) {
    Step(engine::Transition(state_, engine::TaskStarted{snap.state.time, snap.state}, tc), backend);
  } else {
    engine::CycleMeasured cycle;
    cycle.time = snap.state.time;
    cycle.state = snap.state;
    if (auto rays = backend.ReadProximity()) {
      const Eigen::Isometry3d X_WB = core::ToIsometry(snap.state.odometry);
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
    Step(engine::Transition(state_, cycle, tc), backend);
    if (answer && !ended()) {
      // Pending, the machine has stayed in the step that asked.
      step_think_[static_cast<std::size_t>(state_.step)] += snap.state.time - job_->robot_time;
      job_.reset();
      // The worker is done with the workspace: publish what it found.
      findings_ = ws_->answers.findings();
      plan_obstacles_ = ws_->answers.obstacles();
      perception_wall_ = ws_->perception_wall;
      if (answer->event) {
        Step(engine::Transition(state_, *answer->event, tc), backend);
      } else {
        Internal(answer->error.empty() ? "no answer to the request" : answer->error);
      }
    }
  }
  return hold && !ended();  // the world goes on without an ended task
}

}  // namespace youbot::server
