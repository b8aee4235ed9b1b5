#include "youbot/server/api/task_codec.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "youbot/server/api/codec.hpp"

namespace youbot::server::codec {

namespace {

nlohmann::json Vec(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

double Mm(double v) { return std::round(v * 1000) / 1000; }  // wire size of plan points

const char* NavigationModeName(engine::NavigationMode m) {
  switch (m) {
    case engine::NavigationMode::kReactive: return "reactive";
    case engine::NavigationMode::kGlobalPath: return "global_path";
    case engine::NavigationMode::kArrived: return "arrived";
  }
  return "reactive";
}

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

nlohmann::json PlanToJson(long long task_id, const engine::TaskState& s, double start_time,
                          const engine::TaskFindings& findings,
                          const Eigen::Matrix3Xd& grasp_obstacles, int max_points) {
  using nlohmann::json;
  json plan = {{"task_id", task_id}, {"active", true}, {"step", engine::StepNumber(s.step)}, {"time", s.time - start_time}};
  std::optional<core::Pose2d> goal;
  using engine::TaskStep;
  const bool navigating = s.step == TaskStep::kApproachObject || s.step == TaskStep::kApproachReleaseSurface;
  const engine::NavigationState none;
  const engine::NavigationState& navigation = engine::StepNavigation(s) ? *engine::StepNavigation(s) : none;
  if (auto step_goal = engine::BaseGoal(s)) {
    goal = step_goal;
  } else if ((s.step == TaskStep::kPlanGrasp || s.step == TaskStep::kGrasp) && findings.chosen_grasp) {
    goal = s.grasp.base;
  } else if ((s.step == TaskStep::kPlanPlace || s.step == TaskStep::kPlace) && findings.place_base) {
    goal = s.place.base;
  }
  json path = json::array({json::array({Mm(s.pose.x), Mm(s.pose.y)})});
  if (goal) {
    if (navigating && navigation.mode == engine::NavigationMode::kGlobalPath) {
      for (std::size_t k = static_cast<std::size_t>(std::max(0, navigation.path_segment + 1));
           k < navigation.path.size(); ++k) {
        path.push_back({Mm(navigation.path[k].x()), Mm(navigation.path[k].y())});
      }
    }
    path.push_back({Mm(goal->x), Mm(goal->y)});
    plan["base_goal"] = codec::ToJson(*goal);
  } else {
    plan["base_goal"] = nullptr;
  }
  plan["base_path"] = std::move(path);
  plan["navigation_mode"] = navigating ? NavigationModeName(navigation.mode) : (goal ? "direct" : "none");
  if (s.target_known) plan["target"] = Vec(s.p_WTarget);
  // Where the search looked and what it remembers (for the 3-D view).
  json looked = json::array(), vantages = json::array(), seen = json::array();
  for (const core::Pose2d& p : s.search.looked_from) looked.push_back({Mm(p.x), Mm(p.y)});
  for (const core::Pose2d& p : s.search.vantages) vantages.push_back({Mm(p.x), Mm(p.y)});
  json given_up = json::array();
  for (const core::Pose2d& p : s.search.given_up) given_up.push_back({Mm(p.x), Mm(p.y)});
  const engine::TaskConfig decay;
  for (const engine::RememberedSighting& m : s.memory) {
    seen.push_back({{"what", m.surface ? "release_surface" : "object"},
                    {"position", Vec(m.p_WCentroid)},
                    {"confidence", Mm(engine::Confidence(m, s.time, decay))}});
  }
  plan["looked_from"] = std::move(looked);
  plan["vantages"] = std::move(vantages);
  plan["given_up"] = std::move(given_up);
  plan["memory"] = std::move(seen);
  if (const auto* f = std::get_if<engine::SearchState>(&s.in_step)) {
    plan["search_phase"] = std::string(engine::PhaseName(f->phase));
  }
  // The navigator's perceptions S_o (x, y, age) and the obstacle cloud of grasp selection,
  // thinned by a stride to plan_max_points each.
  const auto& memory = navigation.memory.points;
  const std::size_t cap = static_cast<std::size_t>(std::max(1, max_points));
  json nav = json::array();
  for (std::size_t i = 0, stride = memory.size() / cap + 1; i < memory.size(); i += stride) {
    nav.push_back({Mm(memory[i].p_W.x()), Mm(memory[i].p_W.y()), Mm(s.time - memory[i].time)});
  }
  plan["obstacles"] = std::move(nav);
  json cloud = json::array();
  const auto n = static_cast<std::size_t>(grasp_obstacles.cols());
  for (std::size_t i = 0, stride = n / cap + 1; i < n; i += stride) {
    const auto c = grasp_obstacles.col(static_cast<Eigen::Index>(i));
    cloud.push_back({Mm(c.x()), Mm(c.y()), Mm(c.z())});
  }
  plan["grasp_obstacles"] = std::move(cloud);
  return plan;
}


namespace {
nlohmann::json PoseJson(const core::Pose2d& p) { return {p.x, p.y, p.yaw}; }
}  // namespace

nlohmann::json ToJson(const engine::SearchRecord& r,
                      const std::vector<engine::RememberedSighting>& memory, double now) {
  using nlohmann::json;
  engine::TaskConfig decay;  // the confidence's time constant
  json looked = json::array(), vantages = json::array(), seen = json::array();
  for (const core::Pose2d& p : r.looked_from) looked.push_back(PoseJson(p));
  for (const core::Pose2d& p : r.vantages) vantages.push_back(PoseJson(p));
  json given_up = json::array();
  for (const core::Pose2d& p : r.given_up) given_up.push_back(PoseJson(p));
  for (const engine::RememberedSighting& m : memory) {
    seen.push_back({{"what", m.surface ? "release_surface" : "object"},
                    {"position", {m.p_WCentroid.x(), m.p_WCentroid.y(), m.p_WCentroid.z()}},
                    {"points", m.points},
                    {"confidence", engine::Confidence(m, now, decay)},
                    {"sightings", m.sightings},
                    {"misses", m.misses},
                    {"first_seen", m.first_seen},
                    {"last_seen", m.last_seen}});
  }
  return {{"looked_from", std::move(looked)},
          {"vantages", std::move(vantages)},
          {"given_up", std::move(given_up)},
          {"recalls", r.recalls},
          {"recalled_found", r.recalled_found},
          {"explore_distance", r.explore_distance},
          {"explore_seconds", r.explore_seconds},
          {"bounds", {{"vantages", r.max_vantages},
                      {"given_up", 2 * r.max_vantages},
                      {"distance", r.max_distance},
                      {"seconds", r.max_seconds},
                      {"radius", r.max_radius}}},
          {"memory", std::move(seen)}};
}

std::optional<core::ErrorCode> ParseErrorCode(std::string_view name) {
  for (int c = 0; c <= static_cast<int>(core::ErrorCode::kEStop); ++c) {
    const auto code = static_cast<core::ErrorCode>(c);
    if (core::to_string(code) == name) return code;
  }
  return std::nullopt;
}

nlohmann::json ToJson(const TaskRecord& t) {
  using nlohmann::json;
  json events = json::array();
  for (const TaskEventRecord& e : t.events) {
    events.push_back({{"time", e.time}, {"step", e.step}, {"message", e.message}});
  }
  json result = json::object();
  if (t.result) {
    const TaskResult& r = *t.result;
    result = ToJson(r.findings);
    result["duration"] = r.duration;
    result["wall_seconds"] = r.wall_seconds;
    result["perception_wall_seconds"] = r.perception_wall_seconds;
    result["think_seconds"] = r.think_seconds;
    result["base_travel"] = r.base_travel;
    result["retries"] = r.retries;
    result["grasp_tracking_correction"] = r.grasp_tracking_correction;
    json durations = json::object(), thinking = json::object();
    for (const engine::TaskStepInfo& info : engine::TaskSteps()) {
      durations[std::string(info.name)] = r.step_seconds[static_cast<std::size_t>(info.step)];
      thinking[std::string(info.name)] = r.step_think_seconds[static_cast<std::size_t>(info.step)];
    }
    result["step_durations"] = std::move(durations);
    result["step_think_seconds"] = std::move(thinking);
    result["search"] = ToJson(r.search, r.memory, r.end_time);
  } else if (!t.stored_result.empty()) {
    result = json::parse(t.stored_result, nullptr, false);
    if (result.is_discarded()) result = json::object();
  }
  json error = nullptr;
  if (t.error) {
    error = {{"code", std::string(core::to_string(t.error->code))}, {"message", t.error->message}};
    if (t.error->step) error["step"] = *t.error->step;
  }
  json o = {{"id", t.id},
            {"object_colour", t.object_colour},
            {"release_colour", t.release_colour},
            {"status", std::string(to_string(t.status))},
            {"step", t.step},
            {"step_name", std::string(engine::TaskStepName(t.step))},
            {"created_at", t.created_at},
            {"started_at", t.started_at ? json(*t.started_at) : json(nullptr)},
            {"finished_at", t.finished_at ? json(*t.finished_at) : json(nullptr)},
            {"error", std::move(error)},
            {"events", std::move(events)},
            {"result", std::move(result)}};
  if (t.cancel_requested) o["cancel_requested"] = true;
  return o;
}

core::Expected<TaskRecord> ParseTaskRecord(const std::string& text) {
  using nlohmann::json;
  const json j = json::parse(text, nullptr, false);
  auto bad = [](const std::string& what) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "stored task: " + what);
  };
  if (j.is_discarded() || !j.is_object()) return bad("not a JSON object");
  try {
    TaskRecord t;
    t.id = j.at("id").get<long long>();
    t.object_colour = j.value("object_colour", "");
    t.release_colour = j.value("release_colour", "");
    const auto status = ParseTaskStatus(j.value("status", ""));
    if (!status) return bad("status \"" + j.value("status", "") + "\"");
    t.status = *status;
    t.step = std::clamp(j.value("step", 0), 0, engine::kNumTaskSteps - 1);
    t.created_at = j.value("created_at", "");
    if (j.contains("started_at") && j["started_at"].is_string()) t.started_at = j["started_at"].get<std::string>();
    if (j.contains("finished_at") && j["finished_at"].is_string()) t.finished_at = j["finished_at"].get<std::string>();
    if (j.contains("error") && j["error"].is_object()) {
      const json& e = j["error"];
      TaskFailure f;
      f.code = ParseErrorCode(e.value("code", "")).value_or(core::ErrorCode::kInternal);
      f.message = e.value("message", "");
      if (e.contains("step") && e["step"].is_number_integer()) f.step = e["step"].get<int>();
      t.error = std::move(f);
    }
    if (j.contains("events") && j["events"].is_array()) {
      for (const json& e : j["events"]) {
        t.events.push_back({e.value("time", 0.0), e.value("step", 0), e.value("message", "")});
      }
    }
    if (j.contains("result") && j["result"].is_object() && !j["result"].empty()) {
      t.stored_result = j["result"].dump();
    }
    t.cancel_requested = j.value("cancel_requested", false);
    return t;
  } catch (const json::exception& e) {
    return bad(e.what());
  }
}

}  // namespace youbot::server::codec
