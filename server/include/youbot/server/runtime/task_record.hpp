#pragma once
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "youbot/core/error.hpp"
#include "youbot/engine/task/task_answers.hpp"
#include "youbot/engine/task/task_machine.hpp"

namespace youbot::server {

/// A task's status (contracts: the task object's `status`).
enum class TaskStatus { kQueued, kRunning, kSucceeded, kFailed, kCancelled };
std::string_view to_string(TaskStatus status);
std::optional<TaskStatus> ParseTaskStatus(std::string_view text);
inline bool Ended(TaskStatus s) {
  return s == TaskStatus::kSucceeded || s == TaskStatus::kFailed || s == TaskStatus::kCancelled;
}

/// One line of the task's log (`events`).
struct TaskEventRecord {
  double time = 0;  ///< robot time since the task started [s]
  int step = 0;
  std::string message;
};

/// Why the task ended without success (`error`).
struct TaskFailure {
  core::ErrorCode code = core::ErrorCode::kInternal;
  std::string message;
  std::optional<int> step;  ///< the step it ended in (none: it never started)
};

/// What the task found and how long it took (`result`).
struct TaskResult {
  engine::TaskFindings findings;
  double duration = 0;                 ///< robot time [s]
  double wall_seconds = 0;
  double perception_wall_seconds = 0;  ///< wall time of perception and planning [s]
  double think_seconds = 0;            ///< robot time waited for answers [s]
  double base_travel = 0;              ///< [m]
  int retries = 0;
  double grasp_tracking_correction = 0;  ///< [m]
  std::array<double, engine::kNumTaskSteps> step_seconds{};
  /// Of step_seconds, the robot time each step waited for its answers (thinking) [s].
  std::array<double, engine::kNumTaskSteps> step_think_seconds{};
  engine::SearchRecord search;         ///< where steps 1 and 7 looked
  double end_time = 0;                 ///< robot time of the last cycle (memory's clock) [s]
  std::vector<engine::RememberedSighting> memory;  ///< what was seen of both colours (W)
};

/// The task object of the contracts, typed (JSON only in api/task_codec).
struct TaskRecord {
  long long id = 0;
  std::string object_colour, release_colour;
  TaskStatus status = TaskStatus::kQueued;
  int step = 0;
  std::string created_at;
  std::optional<std::string> started_at, finished_at;
  std::optional<TaskFailure> error;
  std::vector<TaskEventRecord> events;
  std::optional<TaskResult> result;  ///< a task this process ran
  std::string stored_result;         ///< else its result as the store kept it (JSON text; "" none)
  bool cancel_requested = false;
};

}  // namespace youbot::server
