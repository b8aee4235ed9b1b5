#include "youbot/server/runtime/task_record.hpp"

namespace youbot::server {

std::string_view to_string(TaskStatus status) {
  switch (status) {
    case TaskStatus::kQueued: return "queued";
    case TaskStatus::kRunning: return "running";
    case TaskStatus::kSucceeded: return "succeeded";
    case TaskStatus::kFailed: return "failed";
    case TaskStatus::kCancelled: return "cancelled";
  }
  return "failed";
}

std::optional<TaskStatus> ParseTaskStatus(std::string_view text) {
  for (const TaskStatus s : {TaskStatus::kQueued, TaskStatus::kRunning, TaskStatus::kSucceeded,
                             TaskStatus::kFailed, TaskStatus::kCancelled}) {
    if (to_string(s) == text) return s;
  }
  return std::nullopt;
}

}  // namespace youbot::server
