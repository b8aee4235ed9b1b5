#include "youbot/server/api/kinematics_handlers.hpp"

#include "youbot/engine/redundancy/redundancy_resolution.hpp"
#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/error_response.hpp"

namespace youbot::server {

using nlohmann::json;

ApiResponse HandleForwardKinematics(const ApiRequest& request, const engine::ArmModel& model) {
  const auto body = codec::ParseObject(request.body);
  if (!body) return body.error();
  if (auto bad = codec::RejectUnknownKeys(*body, "", {"joints", "base"})) return *bad;
  const auto joints = codec::ReadArray(*body, "joints", 5);
  if (!joints) return joints.error();
  const auto base = codec::ReadPose2d(*body, "base");
  if (!base) return base.error();
  const core::ArmVector q = *joints;
  const Eigen::Isometry3d X_WE = engine::CalcTcpPose(model, *base, q);
  return codec::Ok({{"tcp", codec::ToJson(X_WE)},
                    {"frame", "world"},
                    {"within_limits", engine::IsWithinLimits(model, q)}});
}

ApiResponse HandleInverseKinematics(const ApiRequest& request, const engine::ArmModel& model) {
  const auto body = codec::ParseObject(request.body);
  if (!body) return body.error();
  if (auto bad = codec::RejectUnknownKeys(*body, "", {"pose", "redundancy", "base"})) return *bad;
  const auto X_WE = codec::ReadPose(*body, "pose");
  if (!X_WE) return X_WE.error();
  const auto current_base = codec::ReadPose2d(*body, "base");
  if (!current_base) return current_base.error();
  const json rho_json = body->value("redundancy", json::object());
  if (!rho_json.is_object()) return codec::InvalidField("redundancy", "must be an object");
  if (auto bad = codec::RejectUnknownKeys(rho_json, "redundancy",
                                          {"rho1", "rho2", "rho3", "rho4", "flipped"})) {
    return *bad;
  }
  engine::Redundancy rho;
  const auto rho1 = codec::ReadNumber(rho_json, "rho1", 0.0, -10, 10, "redundancy");
  if (!rho1) return rho1.error();
  rho.rho1 = *rho1;
  const auto rho3 = codec::ReadNumber(rho_json, "rho3", 1.0, -1, 1, "redundancy");
  if (!rho3) return rho3.error();
  if (*rho3 == 0) return codec::InvalidField("redundancy.rho3", "must be +1 (elbow up) or -1 (elbow down)");
  rho.rho3 = *rho3 > 0 ? 1 : -1;
  if (rho_json.contains("flipped")) {
    if (!rho_json["flipped"].is_boolean()) return codec::InvalidField("redundancy.flipped", "must be a boolean");
    rho.flipped = rho_json["flipped"].get<bool>();
  }
  const bool rho4_given = rho_json.contains("rho4");
  const auto rho4 = codec::ReadNumber(rho_json, "rho4", 0.0, -10, 10, "redundancy");
  if (!rho4) return rho4.error();
  rho.rho4 = rho4_given ? *rho4 : engine::CalcRho4Aligned(model, *current_base, X_WE->translation());
  const bool rho2_given = rho_json.contains("rho2");
  if (rho2_given) {
    const auto rho2 = codec::ReadNumber(rho_json, "rho2", std::nullopt, -1, 1, "redundancy");
    if (!rho2) return rho2.error();
    rho.rho2 = *rho2;
  } else {
    const auto best = engine::SolveRho2ByAscent(model, *X_WE, rho);
    if (!best) return ErrorResponse(best.error());
    rho.rho2 = *best;
  }
  const auto solution = engine::SolveWholeBodyIk(model, *X_WE, rho);
  if (!solution) return ErrorResponse(solution.error());
  const engine::RedundancyParams params;
  return codec::Ok({
      {"joints", codec::ToJson(Eigen::VectorXd(solution->q))},
      {"base", codec::ToJson(solution->base)},
      {"redundancy", {{"rho1", rho.rho1}, {"rho2", rho.rho2}, {"rho3", rho.rho3}, {"rho4", rho.rho4},
                      {"flipped", rho.flipped}}},
      {"rho2_optimised", !rho2_given},
      {"manipulability", engine::CalcManipulability(
                             engine::CalcWholeBodyJacobian(model, solution->base, solution->q))},
      {"objective", engine::CalcRedundancyObjective(model, solution->base, solution->q, params)},
      {"tcp", codec::ToJson(engine::CalcTcpPose(model, solution->base, solution->q))},
  });
}

void RegisterKinematicsRoutes(Router& router, const engine::ArmModel& model) {
  router.Add(http::verb::post, "/api/v1/kinematics/fk", Access::kViewer,
             [&model](const ApiRequest& r) { return HandleForwardKinematics(r, model); });
  router.Add(http::verb::post, "/api/v1/kinematics/ik", Access::kViewer,
             [&model](const ApiRequest& r) { return HandleInverseKinematics(r, model); });
}

}  // namespace youbot::server
