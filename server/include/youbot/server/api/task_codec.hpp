#pragma once
#include <nlohmann/json.hpp>

#include "youbot/engine/task/task_answers.hpp"

namespace youbot::server::codec {

/// The task object's result fields that perception and planning found (api/openapi.yaml: Task
/// result): admissible_grasps, feasible_grasps, grasp_candidates, chosen_grasp, placing_pose,
/// place_approach, place_tilt, place_base, placement_seen (null: looked, too few points).
nlohmann::json ToJson(const engine::TaskFindings& findings);

}  // namespace youbot::server::codec
