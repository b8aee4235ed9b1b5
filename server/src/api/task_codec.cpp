#include "youbot/server/api/task_codec.hpp"

#include <string>

#include "youbot/server/api/codec.hpp"

namespace youbot::server::codec {

namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

nlohmann::json GraspJson(const perception::GraspCandidate& g) {
  return {{"position", Vec(g.position)}, {"approach", Vec(g.approach)}, {"closing", Vec(g.closing)},
          {"opening", g.opening},        {"vertical", g.vertical}};
}

}  // namespace

nlohmann::json ToJson(const engine::TaskFindings& f) {
  nlohmann::json j = nlohmann::json::object();
  if (f.admissible_grasps) j["admissible_grasps"] = *f.admissible_grasps;
  if (f.feasible_grasps) j["feasible_grasps"] = *f.feasible_grasps;
  if (f.grasp_candidates) {
    nlohmann::json listed = nlohmann::json::array();
    for (const engine::ListedGrasp& g : *f.grasp_candidates) {
      nlohmann::json o = GraspJson(g.grasp);
      o["feasible"] = g.score.has_value();
      if (g.score) o["score"] = *g.score;
      listed.push_back(std::move(o));
    }
    j["grasp_candidates"] = std::move(listed);
  }
  if (f.chosen_grasp) {
    nlohmann::json o = GraspJson(f.chosen_grasp->grasp);
    o["score"] = f.chosen_grasp->score;
    o["base"] = ToJson(f.chosen_grasp->base);
    o["rho2"] = f.chosen_grasp->rho2;
    j["chosen_grasp"] = std::move(o);
  }
  if (f.placing_pose) {
    j["placing_pose"] = {{"object", ToJson(f.placing_pose->X_WO)},
                         {"tcp", ToJson(f.placing_pose->X_WE)},
                         {"surface_height", f.placing_pose->surface_height},
                         {"clearance", f.placing_pose->clearance},
                         {"concave", f.placing_pose->concave}};
  }
  if (f.place_approach) j["place_approach"] = std::string(engine::to_string(*f.place_approach));
  if (f.place_tilt) j["place_tilt"] = *f.place_tilt;
  if (f.place_base) j["place_base"] = ToJson(*f.place_base);
  if (f.placement_looked) {
    if (f.placement_seen) {
      j["placement_seen"] = {{"points", f.placement_seen->points},
                             {"highest", f.placement_seen->highest},
                             {"offset", f.placement_seen->offset},
                             {"on_surface", f.placement_seen->on_surface}};
    } else {
      j["placement_seen"] = nullptr;
    }
  }
  return j;
}

}  // namespace youbot::server::codec
