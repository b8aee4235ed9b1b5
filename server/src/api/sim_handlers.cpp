#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/scene_control.hpp"
#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/error_response.hpp"
#include "youbot/server/api/services.hpp"

namespace youbot::server {

using nlohmann::json;

namespace {

ApiResponse NoSim() {
  return ErrorResponse(http::status::not_found, "not_found", "no simulation: the server drives a real robot");
}

}  // namespace

void RegisterSimRoutes(Router& router, Services& sv) {
  router.Add(http::verb::get, "/api/v1/sim/scene", Access::kViewer, [&sv](const ApiRequest&) {
    if (!sv.scene) return NoSim();
    const auto text = sv.loop.RunOnLoop<std::string>([&sv](hw::RobotBackend&) -> core::Expected<std::string> {
      return hw::SceneToJson(sv.scene->CurrentScene());
    });
    if (!text) return ErrorResponse(text.error());
    json j = json::parse(*text, nullptr, false);
    j["time"] = sv.loop.Snapshot().state.time;
    return codec::Ok(j);
  });

  router.Add(http::verb::put, "/api/v1/sim/scene", Access::kOperator, [&sv](const ApiRequest& r) {
    if (!sv.scene) return NoSim();
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    // Validated first (bounded: at most 200 objects), so a bad scene is always 422. Then one load
    // at a time: a second PUT meanwhile is refused, so loads never take both HTTP threads.
    const auto scene = hw::ParseScene(r.body);
    if (!scene) return codec::InvalidField("scene", scene.error().message);
    std::unique_lock<std::mutex> loading(sv.scene_mutex, std::try_to_lock);
    if (!loading.owns_lock()) {
      return ErrorResponse(http::status::conflict, "busy", "another scene is being loaded; retry when it is done");
    }
    // Built here, beside the running simulation; only the swap runs between two control cycles.
    auto prepared = sv.scene->Prepare(*scene);
    if (!prepared) return codec::InvalidField("scene", prepared.error().message);
    if (sv.cancel_tasks) sv.cancel_tasks("scene_loaded");
    // Shared with the loop's job, which may outlive this handler when the loop is slow to run it.
    auto world = std::make_shared<std::unique_ptr<hw::SceneControl::Prepared>>(std::move(*prepared));
    const auto ok = sv.loop.RunOnLoop<bool>([&sv, world](hw::RobotBackend&) -> core::Expected<bool> {
      if (auto installed = sv.scene->Install(std::move(*world)); !installed) {
        return tl::unexpected(installed.error());
      }
      return true;
    });
    if (!ok) return ok.error().code == core::ErrorCode::kInvalidArgument ? codec::InvalidField("scene", ok.error().message)
                                                                       : ErrorResponse(ok.error());
    return codec::Ok({{"loaded", scene->name}, {"objects", scene->objects.size()}});
  });

  router.Add(http::verb::post, "/api/v1/sim/reset", Access::kOperator, [&sv](const ApiRequest&) {
    if (!sv.scene) return NoSim();
    if (sv.cancel_tasks) sv.cancel_tasks("sim_reset");
    const auto ok = sv.loop.RunOnLoop<bool>([&sv](hw::RobotBackend&) -> core::Expected<bool> {
      sv.scene->Reset();
      return true;
    });
    if (!ok) return ErrorResponse(ok.error());
    return codec::Ok({{"reset", true}});
  });

  // Moves a free object (tests: "an object moved while the robot approaches"; demos).
  router.Add(http::verb::put, "/api/v1/sim/objects/{id}/pose", Access::kOperator, [&sv](const ApiRequest& r) {
    if (!sv.scene) return NoSim();
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    if (auto bad = codec::RejectUnknownKeys(*body, "", {"pose"})) return *bad;
    const auto X_WO = codec::ReadPose(*body, "pose");
    if (!X_WO) return X_WO.error();
    const std::string id = r.path_params.at("id");
    const auto ok = sv.loop.RunOnLoop<bool>([&](hw::RobotBackend&) -> core::Expected<bool> {
      if (auto moved = sv.scene->SetObjectPose(id, *X_WO); !moved) return tl::unexpected(moved.error());
      return true;
    });
    if (!ok && ok.error().code == core::ErrorCode::kInvalidArgument) return codec::InvalidField("pose", ok.error().message);
    if (!ok) return ErrorResponse(ok.error());
    return codec::Ok({{"id", id}, {"pose", codec::ToJson(*X_WO)}});
  });
}

}  // namespace youbot::server
