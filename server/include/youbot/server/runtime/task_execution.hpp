#pragma once
#include <chrono>
#include <deque>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "youbot/engine/task/task_answers.hpp"
#include "youbot/engine/task/task_machine.hpp"
#include "youbot/hw/raycast_camera.hpp"
#include "youbot/hw/robot_backend.hpp"
#include "youbot/server/runtime/control_loop.hpp"
#include "youbot/server/runtime/task_record.hpp"

namespace youbot::server {

class JobThread;

/// Tuning of the task runner and of each task's execution (the machine's own constants are
/// engine::TaskConfig).
struct TaskRunnerConfig {
  engine::TaskConfig task;          ///< arm, gripper range and motion constants
  engine::AnswerConfig answers;     ///< tuning of the perception and planning answers
  /// The grasp algorithm of step 3 (null: the seed's, engine::SeedGraspSynthesiser).
  std::shared_ptr<const engine::GraspSynthesiser> grasp_synthesiser;
  hw::CameraMount camera_mount;     ///< X_BC: frames are re-expressed through odometry
  double publish_period = 0.25;     ///< wall time between two updates of a running task [s]
  int plan_max_points = 1500;       ///< obstacle points per plan message (thinned beyond)
  /// Faithful time: robot seconds that must pass for each second of CPU time the worker spends
  /// thinking (perception and planning) before its answer reaches the machine. CPU time, not
  /// wall time: what the answer costs on a computer of its own, whatever else a shared machine
  /// runs beside it. The loop keeps cycling meanwhile; a simulation running ahead of the worker
  /// (--speed 0) is held back to it. 1 = a world that does not wait for the computer; 3 = a
  /// computer three times slower than this one; 0 = answers as soon as they are ready (a real
  /// robot, whose world needs no help).
  double think_factor = 1.0;
  /// The world may be held (no robot time passes in a cycle) while it is ahead of the thinking:
  /// a free-running simulation (--speed 0). Else the loop only waits up to a period per cycle.
  bool hold_world = true;
};

/// One running task: the machine's state, its perception and planning requests answered on the
/// worker thread (engine::TaskAnswers) with faithful time, and the messages it logged. The task
/// runner (queue, persistence, publishing) makes one per task and drives it from the loop
/// thread; nothing here blocks a cycle (only a held world waits, up to a period).
class TaskExecution {
 public:
  TaskExecution(const TaskRunnerConfig& config, JobThread& worker,
                const perception::ColourFilter& object_filter,
                const perception::ColourFilter& release_filter, double start_time);
  ~TaskExecution();
  TaskExecution(const TaskExecution&) = delete;
  TaskExecution& operator=(const TaskExecution&) = delete;

  /// One control cycle: the e-stop or a cancel ends the task; else the machine takes the
  /// measurement (and the proximity rays), then the pending request's answer once it is ready
  /// and its robot time has passed; the commands go to `backend`, a new request to the worker.
  /// `period`: the loop's period [s], the longest a held cycle waits for the worker.
  /// @returns whether the world should be held (no robot time passes) during the next cycle.
  bool Cycle(hw::RobotBackend& backend, const RobotSnapshot& snapshot, bool cancel, double period);

  const engine::TaskState& state() const { return state_; }
  bool ended() const { return state_.outcome != engine::TaskOutcome::kRunning; }
  double start_time() const { return start_time_; }
  const std::vector<TaskEventRecord>& events() const { return events_; }
  /// What the answers found, as of the last answer (the worker may be changing its own copy).
  const engine::TaskFindings& findings() const { return findings_; }
  /// The obstacle cloud of grasp selection, as of the last answer (W) [m].
  const Eigen::Matrix3Xd& grasp_obstacles() const { return plan_obstacles_; }
  /// The result so far (durations, thinking, findings).
  TaskResult Result() const;

 private:
  struct Workspace;
  struct Answer;
  struct Job;
  void Apply(engine::TaskTransition transition, hw::RobotBackend& backend);
  /// Hands `request` to the worker (the base held still unless it is a look while moving).
  void Launch(engine::PerceptionRequest request, hw::RobotBackend& backend);
  /// The answer to the pending request, once it is ready and its robot time has passed; sets
  /// *hold when the world should wait for the worker.
  std::optional<Answer> TakeAnswer(const RobotSnapshot& snapshot, double period, bool* hold);
  void Step(core::Expected<engine::TaskTransition> transition, hw::RobotBackend& backend);
  void Internal(const std::string& what);

  const TaskRunnerConfig& config_;
  JobThread& worker_;
  engine::TaskState state_;
  std::shared_ptr<Workspace> ws_;
  std::unique_ptr<Job> job_;
  engine::TaskFindings findings_;
  Eigen::Matrix3Xd plan_obstacles_ = Eigen::Matrix3Xd(3, 0);
  std::array<double, engine::kNumTaskSteps> step_think_{};  // robot time waiting for answers,
                                                            // per step that asked
  double perception_wall_ = 0;  // the workspace's wall time as of the last answer
  double start_time_ = 0;
  std::chrono::steady_clock::time_point wall_start_ = std::chrono::steady_clock::now();
  std::vector<TaskEventRecord> events_;
};

}  // namespace youbot::server
