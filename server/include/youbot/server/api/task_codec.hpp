#pragma once
#include <nlohmann/json.hpp>

#include "youbot/core/error.hpp"
#include "youbot/engine/task/task_answers.hpp"
#include "youbot/server/runtime/task_record.hpp"

namespace youbot::server::codec {

/// The task object's result fields that perception and planning found (api/openapi.yaml: Task
/// result): admissible_grasps, feasible_grasps, grasp_candidates, chosen_grasp, placing_pose,
/// place_approach, place_tilt, place_base, placement_seen (null: looked, too few points).
nlohmann::json ToJson(const engine::TaskFindings& findings);

/// The stream message `plan` (api/openapi.yaml): what the robot plans and perceives while task
/// `task_id` (started at robot time `start_time`) runs: base goal and path, navigation mode,
/// target, the navigator's remembered obstacles and the obstacle cloud of grasp selection, each
/// thinned by a stride to `max_points`.
/// The task object (api/openapi.yaml: Task).
nlohmann::json ToJson(const TaskRecord& task);
/// `result.search`: where steps 1 and 7 looked, within which bounds, and the memory of
/// sightings with each one's confidence at robot time `now` [s].
nlohmann::json ToJson(const engine::SearchRecord& search,
                      const std::vector<engine::RememberedSighting>& memory, double now);
/// A task object as the store keeps it; kInvalidArgument for one that is not.
core::Expected<TaskRecord> ParseTaskRecord(const std::string& text);
/// The code of a wire name (core::to_string's inverse).
std::optional<core::ErrorCode> ParseErrorCode(std::string_view name);

nlohmann::json PlanToJson(long long task_id, const engine::TaskState& state, double start_time,
                          const engine::TaskFindings& findings,
                          const Eigen::Matrix3Xd& grasp_obstacles, int max_points);

}  // namespace youbot::server::codec
