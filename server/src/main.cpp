// youbot-server: the only composition root. Wires the hardware backend, the engine, the control
// loop and the HTTP/WebSocket server together (../shared/docs/contracts.md, "Programs").
#include <csignal>
#include <mutex>
#include <set>
#include <iostream>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>

#include "youbot/engine/kinematics/youbot_kinematics.hpp"
#include "youbot/hw/ros_backend.hpp"
#include "youbot/hw/scene_json.hpp"
#include "youbot/hw/sim_backend.hpp"
#include "youbot/server/api/auth.hpp"
#include "youbot/server/api/colour_registry.hpp"
#include "youbot/server/api/services.hpp"
#include "youbot/server/api/task_handlers.hpp"
#include "youbot/server/net/stream_hub.hpp"
#include "youbot/server/runtime/control_loop.hpp"
#include "youbot/server/runtime/telemetry.hpp"
#include "youbot/server/runtime/store.hpp"
#include "youbot/server/api/codec.hpp"
#include "youbot/server/api/kinematics_handlers.hpp"
#include "youbot/server/api/router.hpp"
#include "youbot/server/net/http_server.hpp"
#include "youbot/server/runtime/options.hpp"

namespace net = boost::asio;
using namespace youbot;
using namespace youbot::server;

int main(int argc, char** argv) {
  const auto options = ParseOptions(argc, argv);
  if (!options) {
    std::cerr << "youbot-server: " << options.error().message << "\n" << UsageText();
    return 2;
  }
  if (options->help) {
    std::cout << UsageText();
    return 0;
  }
  if (options->backend == "ros" && (options->token.empty())) {
    std::cerr << "youbot-server: --backend ros drives a real robot: give an operator token "
                 "(--token or YOUBOT_TOKEN); a generated one is refused\n";
    return 2;
  }
  std::string error;
  const std::string token = LoadOrCreateToken(options->token, options->data_dir, &error);
  if (token.empty()) {
    std::cerr << "youbot-server: " << error << "\n";
    return 2;
  }
  Auth auth(token, options->viewer_token);
  const engine::ArmModel arm = engine::MakeYoubotArmModel();

  // Persistence: colours and task history survive restarts (and kill -9).
  auto store = Store::Open(options->data_dir + "/youbot.db");
  if (!store) {
    std::cerr << "youbot-server: " << store.error().message << "\n";
    return 2;
  }
  ColourRegistry colours(**store);
  if (auto ok = colours.Load(); !ok) {
    std::cerr << "youbot-server: " << ok.error().message << "\n";
    return 2;
  }

  // The hardware layer: the backend named by --backend, from the registry.
  hw::BackendRegistry registry;
  hw::RegisterSimBackend(registry);
  hw::RegisterRosBackend(registry);
  hw::BackendOptions backend_options;
  backend_options.scene = options->scene;
  backend_options.speed = options->speed;
  backend_options.seed = options->seed;
  backend_options.ros_args = options->ros_args;
  backend_options.gripper_offset = options->gripper_offset;
  backend_options.camera_mount = options->camera_mount;
  auto made = registry.Make(options->backend, backend_options);
  if (!made) {
    std::cerr << "youbot-server: " << made.error().message << "\n";
    return 2;
  }
  std::unique_ptr<hw::RobotBackend> backend = std::move(made->backend);
  const double gripper_offset = made->gripper_offset;
  const hw::CameraMount camera_mount = made->camera_mount;

  ControlLoopConfig loop_config;
  // A paced loop (the real robot, or a simulation at a speed) runs at real-time priority where
  // the system allows it; a free-running simulation (--speed 0) would hold a core with it.
  if (made->paced) loop_config.realtime_priority = 20;
  ControlLoop loop(*backend, arm, gripper_offset, gripper_offset + 0.023, loop_config);
  Services services{arm, loop, colours, backend->scene_control(), backend->name(), {}, {}, {}, {}};
  TaskRunnerConfig task_config;  // pick-and-place tasks (docs/autonomy.md)
  task_config.task.arm = arm;
  task_config.task.gripper_min = gripper_offset;
  task_config.task.gripper_max = gripper_offset + 0.023;
  task_config.camera_mount = camera_mount;
  // Faithful time: the simulated world lives through the robot's thinking (--speed 0: at least
  // its wall time; else speed × it), a real robot's world needs no help.
  task_config.think_factor =
      made->simulated ? options->think_scale * (options->speed > 0 ? options->speed : 1.0) : 0.0;
  task_config.hold_world = made->simulated && !made->paced;  // free-running only
  auto hub = std::make_shared<StreamHub>();
  Metrics metrics;
  TaskRunner tasks(loop, **store, colours, task_config);
  if (auto ok = tasks.Load(); !ok) {
    std::cerr << "youbot-server: " << ok.error().message << "\n";
    return 2;
  }
  std::mutex finished_mutex;
  std::set<long long> finished;  // tasks already counted in the metrics
  tasks.set_event_observer([&](const nlohmann::json& task) {
    hub->PublishEvent({{"type", "task"}, {"task", task}});  // never dropped (stream `tasks`)
    const std::string status = task.value("status", "");
    if (status == "succeeded" || status == "failed" || status == "cancelled") {
      std::lock_guard<std::mutex> lock(finished_mutex);
      if (finished.insert(task.value("id", 0LL)).second) metrics.CountTaskOutcome(status);
    }
  });
  tasks.set_plan_observer([&](nlohmann::json plan) {
    plan["type"] = "plan";
    hub->PublishPlan(plan);  // latest only (stream `tasks`)
  });
  tasks.Attach();
  services.cancel_tasks = [&tasks](const std::string& reason) { tasks.CancelAll(reason); };
  Store& db = **store;
  services.queue_paused = [&tasks] { return tasks.paused(); };
  services.on_estop = [&tasks, &db](bool latched) -> core::Expected<void> {
    if (auto ok = db.SetFlag("estop", latched); !ok) return ok;
    if (!latched) return {};
    auto paused = tasks.Pause();
    tasks.RequestCancelAll("estop");
    return paused;
  };
  // The latch outlives the process: a server that stopped latched (kill -9 included) comes up
  // latched, with the queue paused, until an operator releases it.
  if (auto latched = db.GetFlag("estop"); !latched) {
    std::cerr << "youbot-server: " << latched.error().message << "\n";
    return 2;
  } else if (*latched) {
    loop.EngageEStop();
    std::cerr << "{\"level\":\"warn\",\"msg\":\"the e-stop was engaged when the server stopped: it stays engaged\"}"
              << std::endl;
  }

  Router router;
  router.Add(http::verb::get, "/api/v1/health", Access::kOpen, [&](const ApiRequest&) {
    return codec::Ok({{"status", "ok"}, {"backend", services.backend_name}, {"version", YOUBOT_VERSION}});
  });
  RegisterKinematicsRoutes(router, arm);
  RegisterRobotRoutes(router, services);
  RegisterCameraRoutes(router, services);
  RegisterColourRoutes(router, services);
  RegisterSimRoutes(router, services);
  RegisterTaskRoutes(router, tasks);
  // The stream's drive commands go through the same route as REST teleop (roles, bounds, e-stop).
  hub->set_command_handler([&router](ApiRequest request) { return router.Dispatch(std::move(request)); });

  // Streaming and operations.
  loop.set_state_observer([&](const RobotSnapshot& snapshot) {
    // Built on the loop thread at 20 Hz, once for every subscriber (the same bytes to each), and
    // not at all while nobody subscribed.
    if (!hub->WantsState()) return;
    nlohmann::json state = RobotToJson(snapshot, arm, services.backend_name);
    state["type"] = "state";
    state["queue"] = tasks.paused() ? "paused" : "running";
    hub->PublishState(state);
  });
  router.Add(http::verb::get, "/metrics", Access::kViewer, [&](const ApiRequest&) {
    ApiResponse r;
    r.content_type = "text/plain; version=0.0.4";
    r.raw = metrics.Render(hub->stats(), loop.Snapshot(), loop.config().period);
    const std::string sched = loop.scheduling();
    r.raw += "# HELP youbot_control_loop_realtime_priority SCHED_FIFO priority of the control loop thread (0: normal).\n"
             "# TYPE youbot_control_loop_realtime_priority gauge\n"
             "youbot_control_loop_realtime_priority " +
             (sched.rfind("SCHED_FIFO ", 0) == 0 ? sched.substr(11) : std::string("0")) + "\n";
    return r;
  });
  CloudStreamer clouds(loop, hub);
  loop.Start();
  clouds.Start();
  if (!options->run_task.empty()) {  // headless batch: one task, its object as the last line
    const std::string& spec = options->run_task;
    const auto colon = spec.find(':');
    auto task = colon == std::string::npos
                    ? core::Expected<nlohmann::json>(core::MakeError(core::ErrorCode::kInvalidArgument, "--run-task wants OBJECT:RELEASE"))
                    : tasks.Submit(spec.substr(0, colon), spec.substr(colon + 1));
    std::optional<nlohmann::json> done;
    if (task) done = tasks.WaitFinished(task->at("id").get<long long>(), std::chrono::hours(24));
    clouds.Stop();
    loop.Stop();
    tasks.Shutdown();
    if (!task) {
      std::cerr << "youbot-server: --run-task " << spec << ": " << task.error().message << "\n";
      return 2;
    }
    std::cout << (done ? *done : *task).dump() << std::endl;
    return done && done->value("status", "") == "succeeded" ? 0 : 3;
  }

  net::io_context ioc;
  HttpServerConfig http_config;
  http_config.host = options->host;
  http_config.port = options->port;
  http_config.web_dir = options->web_dir.empty() ? std::string(YOUBOT_WEB_DIR) : options->web_dir;
  http_config.allowed_origins = options->allowed_origins;
  http_config.allowed_hosts = options->allowed_hosts;
  HttpServer server(ioc, http_config, router, auth);
  server.set_upgrade_handler([hub](boost::beast::tcp_stream&& stream,
                                   boost::beast::http::request<boost::beast::http::string_body>&& req, Role role,
                                   std::shared_ptr<void> slot) {
    hub->Accept(std::move(stream), std::move(req), role, std::move(slot));
  });
  server.set_request_observer([&metrics](const std::string& method, const std::string& path, unsigned status,
                                         double seconds) {
    metrics.ObserveRequest(method, status, seconds);
    // Structured access log of refusals and slow answers (the path has no query: tokens stay out).
    if (status >= 400 || seconds > 0.25) {
      std::cerr << nlohmann::json{{"level", status >= 500 ? "error" : "info"}, {"msg", "request"}, {"method", method},
                                  {"path", path}, {"status", status}, {"ms", seconds * 1000}}
                       .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)
                << std::endl;
    }
  });
  const auto port = server.Listen();
  if (!port) {
    std::cerr << "youbot-server: " << port.error().message << "\n";
    return 2;
  }

  net::signal_set signals(ioc, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code&, int) {
    server.Stop();
    hub->CloseAll();
    ioc.stop();
  });

  const std::string shown_host = options->host == "0.0.0.0" ? "127.0.0.1" : options->host;
  std::cout << "listening on http://" << shown_host << ":" << *port << "/?token=" << token << std::endl;

  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i) threads.emplace_back([&] { ioc.run(); });
  for (std::thread& t : threads) t.join();
  clouds.Stop();
  loop.Stop();  // motion stops; the robot is left at rest
  tasks.Shutdown();  // a task still queued or running ends as cancelled
  std::cerr << "{\"level\":\"info\",\"msg\":\"stopped\"}" << std::endl;
  return 0;
}
