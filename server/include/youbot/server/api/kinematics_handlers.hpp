#pragma once
#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/server/api/router.hpp"

namespace youbot::server {

/// POST /api/v1/kinematics/fk and /ik (pure computations: any valid token).
void RegisterKinematicsRoutes(Router& router, const engine::ArmModel& model);

/// FK of one request body {"joints":[5], "base":{x,y,yaw}} → {"tcp":{...}, "within_limits"}.
ApiResponse HandleForwardKinematics(const ApiRequest& request, const engine::ArmModel& model);

/// IK of {"pose":{...}, "redundancy":{rho1, rho2?, rho3, rho4?, flipped}, "base"?}: ρ2 omitted →
/// maximised by gradient ascent (3.13); ρ4 omitted → aligned with the goal from "base" (3.15).
ApiResponse HandleInverseKinematics(const ApiRequest& request, const engine::ArmModel& model);

}  // namespace youbot::server
