#include "youbot/server/api/task_handlers.hpp"

#include <string>

#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/error_response.hpp"
#include "youbot/engine/task/task_machine.hpp"

namespace youbot::server {

using nlohmann::json;

namespace {

// "12" → 12; anything else → nullopt (an unknown id reads as 404).
std::optional<long long> ParseId(const std::string& text) {
  if (text.empty() || text.size() > 18) return std::nullopt;
  for (char c : text) {
    if (c < '0' || c > '9') return std::nullopt;
  }
  return std::stoll(text);
}

ApiResponse NoTask(const std::string& id) {
  return ErrorResponse(http::status::not_found, "not_found", "no task " + id);
}

}  // namespace

void RegisterTaskRoutes(Router& router, TaskRunner& runner) {
  router.Add(http::verb::post, "/api/v1/tasks", Access::kOperator, [&runner](const ApiRequest& r) {
    const auto body = codec::ParseObject(r.body);
    if (!body) return body.error();
    if (auto bad = codec::RejectUnknownKeys(*body, "", {"object_colour", "release_colour"})) {
      return *bad;
    }
    for (const char* key : {"object_colour", "release_colour"}) {
      if (!body->contains(key) || !(*body)[key].is_string()) {
        return codec::InvalidField(key, std::string(key) + " must be a colour name (string)");
      }
    }
    const std::string object = (*body)["object_colour"].get<std::string>();
    const std::string release = (*body)["release_colour"].get<std::string>();
    auto task = runner.Submit(object, release);
    if (!task) {
      if (task.error().code == core::ErrorCode::kNotFound ||
          task.error().code == core::ErrorCode::kInvalidArgument) {
        return codec::InvalidField(task.error().condition, task.error().message);
      }
      if (task.error().Is(core::Condition::kEStop)) {
        return ErrorResponse(http::status::conflict, "estop", task.error().message);
      }
      if (task.error().Is(core::Condition::kQueueFull)) {
        return ErrorResponse(http::status::conflict, "queue_full", task.error().message,
                             {{"limit", TaskRunner::kMaxQueued}});
      }
      return ErrorResponse(task.error());
    }
    ApiResponse response = codec::Ok(*task, http::status::accepted);
    response.headers.emplace_back("Location", "/api/v1/tasks/" + std::to_string(task->at("id").get<long long>()));
    return response;
  });

  // The history, a page at a time: ?limit=N (1..200, default 100) newest tasks with id < before.
  router.Add(http::verb::get, "/api/v1/tasks", Access::kViewer, [&runner](const ApiRequest& r) {
    std::size_t limit = 100;
    long long before = 0;
    if (const auto it = r.query.find("limit"); it != r.query.end()) {
      const auto n = ParseId(it->second);
      if (!n || *n < 1 || *n > 200) return codec::InvalidField("limit", "an integer in 1..200");
      limit = static_cast<std::size_t>(*n);
    }
    if (const auto it = r.query.find("before"); it != r.query.end()) {
      const auto n = ParseId(it->second);
      if (!n || *n < 1) return codec::InvalidField("before", "a task id (positive integer)");
      before = *n;
    }
    TaskRunner::Page page = runner.List(limit, before);
    json list = json::array();
    for (json& t : page.tasks) list.push_back(std::move(t));
    json steps = json::array();  // the chart, as the engine declares it
    for (const engine::TaskStepInfo& s : engine::TaskSteps()) {
      steps.push_back({{"step", engine::StepNumber(s.step)}, {"name", std::string(s.name)},
                       {"navigates", s.navigates}, {"carrying", s.carrying},
                       {"summary", std::string(s.summary)}});
    }
    return codec::Ok({{"tasks", list},
                      {"next_before", page.next_before > 0 ? json(page.next_before) : json(nullptr)},
                      {"queue", page.paused ? "paused" : "running"},
                      {"steps", std::move(steps)}});
  });

  // After an e-stop the queue holds until an operator says so (a release never starts motion).
  router.Add(http::verb::post, "/api/v1/tasks/resume", Access::kOperator, [&runner](const ApiRequest&) {
    if (auto ok = runner.Resume(); !ok) {
      if (ok.error().Is(core::Condition::kEStop)) return ErrorResponse(http::status::conflict, "estop", ok.error().message);
      return ErrorResponse(ok.error());
    }
    return codec::Ok({{"queue", "running"}});
  });

  router.Add(http::verb::get, "/api/v1/tasks/{id}", Access::kViewer, [&runner](const ApiRequest& r) {
    const std::string text = r.path_params.at("id");
    const auto id = ParseId(text);
    if (!id) return NoTask(text);
    auto task = runner.Get(*id);
    if (!task) return NoTask(text);
    return codec::Ok(*task);
  });

  router.Add(http::verb::post, "/api/v1/tasks/{id}/cancel", Access::kOperator,
             [&runner](const ApiRequest& r) {
               const std::string text = r.path_params.at("id");
               const auto id = ParseId(text);
               if (!id) return NoTask(text);
               auto task = runner.Cancel(*id);
               if (!task) {
                 if (task.error().code == core::ErrorCode::kNotFound) return NoTask(text);
                 return ErrorResponse(http::status::conflict, "task_finished", task.error().message);
               }
               // A running task ends at the loop's next cycle: 202, the end comes on the stream.
               const bool pending = task->value("status", "") == "running";
               return codec::Ok(*task, pending ? http::status::accepted : http::status::ok);
             });
}

}  // namespace youbot::server
