#pragma once
#include "youbot/server/api/router.hpp"
#include "youbot/server/runtime/task_runner.hpp"

namespace youbot::server {

/// POST /api/v1/tasks (202, operator), GET /api/v1/tasks, GET /api/v1/tasks/{id} (viewer),
/// POST /api/v1/tasks/{id}/cancel (operator). Unknown colour names → 422 naming the field.
void RegisterTaskRoutes(Router& router, TaskRunner& runner);

}  // namespace youbot::server
