#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>

#include "youbot/core/frames.hpp"
#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/error_response.hpp"
#include "youbot/server/api/services.hpp"

namespace youbot::server {

using nlohmann::json;

namespace {

// Named arm poses (q_u [rad]) for the dashboard's buttons.
const std::map<std::string, core::ArmVector>& NamedArmPoses() {
  static const std::map<std::string, core::ArmVector> poses = [] {
    std::map<std::string, core::ArmVector> m;
    m["folded"] = (core::ArmVector() << 0.02, 0.02, -0.03, 0.04, 0.12).finished();
    m["candle"] = (core::ArmVector() << 2.96706, 1.13446, -2.54818, 1.78896, 2.92343).finished();
    // Out of the camera's view, forearm back over the base (the task chart's step 0).
    m["camera_clear"] = (core::ArmVector() << 2.96706, 0.3, -1.2, 3.2, 2.92343).finished();
    m["home"] = (core::ArmVector() << 2.96706, 0.6, -1.6, 2.9, 2.92343).finished();
    return m;
  }();
  return poses;
}

ApiResponse Accepted(json extra = json::object()) {
  extra["accepted"] = true;
  return codec::Ok(std::move(extra));
}

// GET /api/v1/robot's answer as bytes, made at most once per version of the control loop's
// snapshot (and state of the queue) and then served to every request until either changes: at
// thousands of polls a second the JSON is built ~50 times a second (one per cycle), not per
// request. Its ETag names the bytes (a version with a per-process prefix, so that one from before
// a restart never matches, kept while the bytes stay the same), and If-None-Match with it
// answers 304.
class RobotDocuments {
 public:
  struct Document {
    std::uint64_t version = 0;
    bool paused = false;
    std::string etag;
    std::string body;
  };

  explicit RobotDocuments(Services& sv)
      : sv_(sv),
        boot_(std::to_string(std::chrono::steady_clock::now().time_since_epoch().count() % 1000000007)) {}

  /// The document now; the reference holds until this thread's next call. Each I/O thread
  /// keeps its own reference to the current document, so that a poll touches no lock and no
  /// reference count shared with the other threads (both cost more than the copy of the bytes).
  const Document& Current() {
    thread_local std::uint64_t owner = 0;  // id_ of the cache `mine` came from
    thread_local std::shared_ptr<const Document> mine;
    const std::uint64_t version = sv_.loop.SnapshotVersion();
    const bool paused = sv_.queue_paused && sv_.queue_paused();
    if (owner == id_ && mine && mine->version == version && mine->paused == paused) return *mine;
    owner = id_;
    mine = Latest(version, paused);
    return *mine;
  }

 private:
  std::shared_ptr<const Document> Latest(std::uint64_t version, bool paused) {
    if (auto d = Cached(version, paused)) return d;
    std::lock_guard<std::mutex> build(build_mutex_);  // one builder; the others then read its result
    if (auto d = Cached(sv_.loop.SnapshotVersion(), paused)) return d;
    const RobotSnapshot snap = sv_.loop.Snapshot();
    json j = RobotToJson(snap, sv_.arm, sv_.backend_name);
    if (sv_.queue_paused) j["queue"] = paused ? "paused" : "running";
    const ControlLoopConfig& c = sv_.loop.config();
    j["limits"] = {{"teleop_max_speed", c.teleop_max_speed}, {"teleop_max_yaw_rate", c.teleop_max_yaw_rate},
                   {"teleop_ttl", c.teleop_ttl},
                   {"teleop_max_ttl", c.teleop_max_ttl}, {"lease_ttl", c.lease_ttl},
                   {"joint_min", codec::ToJson(Eigen::VectorXd(sv_.arm.q_min))},
                   {"joint_max", codec::ToJson(Eigen::VectorXd(sv_.arm.q_max))}};
    auto d = std::make_shared<Document>();
    d->version = snap.version;
    d->paused = paused;
    d->body = j.dump(-1, ' ', false, json::error_handler_t::replace);
    std::lock_guard<std::mutex> lock(mutex_);
    // Same bytes as the last document (nothing a client sees changed): the same tag, so that a
    // client's If-None-Match still answers 304.
    d->etag = doc_ && doc_->body == d->body ? doc_->etag : "\"" + boot_ + "-" + std::to_string(snap.version) + "\"";
    doc_ = d;
    return d;
  }

  std::shared_ptr<const Document> Cached(std::uint64_t version, bool paused) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (doc_ && doc_->version == version && doc_->paused == paused) return doc_;
    return nullptr;
  }

  static std::uint64_t NextId() {
    static std::atomic<std::uint64_t> next{0};
    return ++next;
  }

  Services& sv_;
  const std::uint64_t id_ = NextId();  // unique in the process (an address may be reused)
  const std::string boot_;
  mutable std::mutex mutex_;
  std::mutex build_mutex_;
  std::shared_ptr<const Document> doc_;
};

// If-None-Match (RFC 9110 13.1.2): "*" or a list of entity tags, weak ones compared weakly.
bool EtagMatches(const std::string& header, const std::string& etag) {
  if (header.empty()) return false;
  std::size_t at = 0;
  while (at < header.size()) {
    std::size_t end = header.find(',', at);
    if (end == std::string::npos) end = header.size();
    std::string item = header.substr(at, end - at);
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.rfind("W/", 0) == 0) item.erase(0, 2);
    if (item == "*" || item == etag) return true;
    at = end + 1;
  }
  return false;
}

}  // namespace

json RobotToJson(const RobotSnapshot& s, const engine::ArmModel& arm, const std::string& backend) {
  const core::RobotState& st = s.state;
  const core::Pose2d pose = st.has_ground_truth ? st.ground_truth : st.odometry;
  json j = {
      {"backend", backend},
      {"time", st.time},
      {"mode", s.mode},
      {"estop", s.estop},
      {"base",
       {{"pose", codec::ToJson(pose)},
        {"pose_source", st.has_ground_truth ? "ground_truth" : "odometry"},
        {"odometry", codec::ToJson(st.odometry)},
        {"velocity", {{"vx", st.base_velocity.vx}, {"vy", st.base_velocity.vy}, {"wz", st.base_velocity.wz}}},
        {"setpoint", {{"vx", s.base_setpoint.vx}, {"vy", s.base_setpoint.vy}, {"wz", s.base_setpoint.wz}}},
        {"teleop_expires_in", s.teleop_expires_in}}},
      {"arm",
       {{"joints", codec::ToJson(Eigen::VectorXd(st.q))},
        {"velocities", codec::ToJson(Eigen::VectorXd(st.v))},
        {"torques", codec::ToJson(Eigen::VectorXd(st.tau))},
        {"tcp", codec::ToJson(engine::CalcTcpPose(arm, pose, st.q))}}},
      {"gripper",
       {{"opening", st.gripper_opening}, {"holding", st.gripper_holding}, {"range", {s.gripper_min, s.gripper_max}}}},
      {"fault", s.fault.empty() && !st.fault ? json(nullptr)
                                             : json{{"message", s.fault.empty() ? st.fault_message : s.fault}}},
      {"lease_holder", s.lease_holder.empty() ? json(nullptr) : json(s.lease_holder)},
      {"estop_latency", s.estop_latency.count == 0 ? json(nullptr)
                                                   : json{{"count", s.estop_latency.count},
                                                          {"wall", s.estop_latency.wall},
                                                          {"robot", s.estop_latency.robot}}},
      {"watchdog", {{"stalls", s.stalls}, {"last_stall_seconds", s.last_stall_seconds},
                    {"stalled_in", s.stall.empty() ? json(nullptr) : json(s.stall)}}},
  };
  return j;
}

void RegisterRobotRoutes(Router& router, Services& sv) {
  auto documents = std::make_shared<RobotDocuments>(sv);
  router.Add(http::verb::get, "/api/v1/robot", Access::kViewer, [documents](const ApiRequest& r) {
    const RobotDocuments::Document& d = documents->Current();
    ApiResponse res;
    res.headers = {{"ETag", d.etag}};  // Cache-Control stays no-store: a client keeps the tag itself
    if (EtagMatches(r.if_none_match, d.etag)) {
      res.status = http::status::not_modified;
      res.content_type = "application/json";  // no body: Beast sends none for a 304
      return res;
    }
    res.content_type = "application/json";
    res.raw = d.body;
    return res;
  });

  router.Add(http::verb::post, "/api/v1/robot/base/velocity", Access::kOperator, [&sv](const ApiRequest& r) {
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    if (auto bad = codec::RejectUnknownKeys(*body, "", {"vx", "vy", "wz", "ttl"})) return *bad;
    core::BaseTwist t;
    for (const auto& [key, out] : {std::pair<const char*, double*>{"vx", &t.vx}, {"vy", &t.vy}, {"wz", &t.wz}}) {
      const auto v = codec::ReadNumber(*body, key, 0.0);
      if (!v) return v.error();
      *out = *v;
    }
    // The command's own validity (Spot's end time, as a duration): the page streams commands at
    // 10 Hz valid 0.5 s each, so a late one or two do not brake the base between them.
    const ControlLoopConfig& c = sv.loop.config();
    const auto ttl = codec::ReadNumber(*body, "ttl", c.teleop_ttl, 0.01, c.teleop_max_ttl);
    if (!ttl) return ttl.error();
    if (auto ok = sv.loop.Teleop(t, r.client_id, *ttl); !ok) {
      if (ok.error().code == core::ErrorCode::kInvalidArgument) return codec::InvalidField("body", ok.error().message);
      return ErrorResponse(ok.error());
    }
    return Accepted({{"expires_in", *ttl}, {"twist", {{"vx", t.vx}, {"vy", t.vy}, {"wz", t.wz}}}});
  });

  router.Add(http::verb::put, "/api/v1/robot/arm", Access::kOperator, [&sv](const ApiRequest& r) {
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    if (auto bad = codec::RejectUnknownKeys(*body, "", {"joints", "pose", "named"})) return *bad;
    const int given = body->contains("joints") + body->contains("pose") + body->contains("named");
    if (given != 1) return codec::InvalidField("body", "give exactly one of joints, pose (TCP in base_footprint) or named");
    core::ArmVector q;
    json extra = json::object();
    if (body->contains("joints")) {
      const auto joints = codec::ReadArray(*body, "joints", 5);
      if (!joints) return joints.error();
      q = *joints;
    } else if (body->contains("named")) {
      const json& n = (*body)["named"];
      const auto it = n.is_string() ? NamedArmPoses().find(n.get<std::string>()) : NamedArmPoses().end();
      if (it == NamedArmPoses().end()) {
        return codec::InvalidField("named", "one of folded, candle, camera_clear, home");
      }
      q = it->second;
    } else {
      const auto X_BE = codec::ReadPose(*body, "pose");
      if (!X_BE) return X_BE.error();
      // Every branch; of the limit-respecting solutions the best orientation, then the one
      // nearest the current joints.
      const auto best = engine::SolveArmIkNearest(sv.arm, *X_BE, sv.loop.Snapshot().state.q);
      if (!best) return ErrorResponse(best.error());
      if (best->orientation_residual > 1e-3) {
        ApiResponse e = ErrorResponse(core::Error{core::ErrorCode::kUnreachable,
                                                  "the 5-DoF arm cannot realise this orientation from where the base "
                                                  "stands (off by " + std::to_string(best->orientation_residual) + " rad)",
                                                  "orientation"});
        e.body["error"]["details"]["orientation_residual"] = best->orientation_residual;
        return e;
      }
      q = best->q;
    }
    if (auto ok = sv.loop.MoveArm(q, r.client_id); !ok) return ErrorResponse(ok.error());
    extra["joints"] = codec::ToJson(Eigen::VectorXd(q));
    return Accepted(extra);
  });

  router.Add(http::verb::put, "/api/v1/robot/gripper", Access::kOperator, [&sv](const ApiRequest& r) {
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    if (auto bad = codec::RejectUnknownKeys(*body, "", {"opening", "state"})) return *bad;
    const RobotSnapshot s = sv.loop.Snapshot();
    double opening;
    if (body->contains("state")) {
      const json& st = (*body)["state"];
      if (!st.is_string() || (st != "open" && st != "closed")) return codec::InvalidField("state", "open or closed");
      opening = st == "open" ? s.gripper_max : s.gripper_min;
    } else {
      const auto o = codec::ReadNumber(*body, "opening", std::nullopt, s.gripper_min, s.gripper_max);
      if (!o) return o.error();
      opening = *o;
    }
    if (auto ok = sv.loop.SetGripper(opening, r.client_id); !ok) return ErrorResponse(ok.error());
    return Accepted({{"opening", opening}});
  });

  // E-stop: any authenticated role; idempotent; latched until an explicit release.
  // The stop is applied before anything else, then stored (the server comes up latched after a
  // restart), then the queue is paused and its tasks cancelled; none of it waits on the loop.
  router.Add(http::verb::post, "/api/v1/robot/estop", Access::kViewer, [&sv](const ApiRequest& r) {
    const bool was = sv.loop.EngageEStop(r.received);
    if (sv.on_estop) {
      if (auto ok = sv.on_estop(true); !ok) {
        ApiResponse e = ErrorResponse(ok.error());
        e.body["error"]["message"] = "the e-stop is engaged, but it could not be stored: " + ok.error().message;
        return e;
      }
    }
    return codec::Ok({{"estop", true}, {"already_engaged", was}});
  });
  router.Add(http::verb::delete_, "/api/v1/robot/estop", Access::kOperator, [&sv](const ApiRequest&) {
    // Stored first: a crash between the two leaves the robot latched, never released.
    if (sv.on_estop && sv.loop.estop()) {
      if (auto ok = sv.on_estop(false); !ok) return ErrorResponse(ok.error());
    }
    const bool released = sv.loop.ReleaseEStop();
    return codec::Ok({{"estop", false}, {"was_engaged", released}, {"queue", "paused"}});
  });
}

}  // namespace youbot::server
