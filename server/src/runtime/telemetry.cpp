#include "youbot/server/runtime/telemetry.hpp"

#include <cmath>
#include <sstream>

namespace youbot::server {

void Metrics::ObserveRequest(const std::string& method, unsigned status, double seconds) {
  thread_local const Metrics* owner = nullptr;
  thread_local int index = 0;
  if (owner != this) {
    owner = this;
    index = next_shard_.fetch_add(1, std::memory_order_relaxed) % kShards;
  }
  RequestShard& shard = shards_[index];
  std::lock_guard<std::mutex> lock(shard.mutex);
  const auto it = shard.requests.find({method, status});
  if (it != shard.requests.end()) ++it->second;
  else shard.requests[{method, status}] = 1;
  for (int i = 0; i < 8; ++i) {
    if (seconds <= kBuckets[i]) shard.latency_buckets[i]++;
  }
  shard.latency_count++;
  shard.latency_sum += seconds;
}

void Metrics::CountTaskOutcome(const std::string& status) {
  std::lock_guard<std::mutex> lock(mutex_);
  task_outcomes_[status]++;
}

std::string Metrics::Render(const StreamHub::Stats& stream, const RobotSnapshot& robot, double loop_period) const {
  std::ostringstream out;
  std::map<std::pair<std::string, unsigned>, std::uint64_t> requests;
  std::uint64_t latency_buckets[8] = {};
  std::uint64_t latency_count = 0;
  double latency_sum = 0;
  for (RequestShard& shard : shards_) {
    std::lock_guard<std::mutex> shard_lock(shard.mutex);
    for (const auto& [key, n] : shard.requests) requests[key] += n;
    for (int i = 0; i < 8; ++i) latency_buckets[i] += shard.latency_buckets[i];
    latency_count += shard.latency_count;
    latency_sum += shard.latency_sum;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  out << "# HELP youbot_http_requests_total HTTP requests answered, by method and status.\n"
         "# TYPE youbot_http_requests_total counter\n";
  for (const auto& [key, n] : requests) {
    out << "youbot_http_requests_total{method=\"" << key.first << "\",status=\"" << key.second << "\"} " << n << "\n";
  }
  out << "# HELP youbot_http_request_duration_seconds Time to answer a request.\n"
         "# TYPE youbot_http_request_duration_seconds histogram\n";
  for (int i = 0; i < 8; ++i) {
    out << "youbot_http_request_duration_seconds_bucket{le=\"" << kBuckets[i] << "\"} " << latency_buckets[i] << "\n";
  }
  out << "youbot_http_request_duration_seconds_bucket{le=\"+Inf\"} " << latency_count << "\n"
      << "youbot_http_request_duration_seconds_sum " << latency_sum << "\n"
      << "youbot_http_request_duration_seconds_count " << latency_count << "\n";
  out << "# HELP youbot_ws_clients Connected WebSocket stream clients.\n# TYPE youbot_ws_clients gauge\n"
      << "youbot_ws_clients " << stream.clients << "\n";
  out << "# HELP youbot_ws_dropped_cloud_frames_total Cloud frames dropped for slow readers.\n"
         "# TYPE youbot_ws_dropped_cloud_frames_total counter\n"
      << "youbot_ws_dropped_cloud_frames_total " << stream.dropped_clouds << "\n";
  out << "# HELP youbot_ws_replaced_states_total State messages replaced by a newer one before sending.\n"
         "# TYPE youbot_ws_replaced_states_total counter\n"
      << "youbot_ws_replaced_states_total " << stream.replaced_states << "\n";
  out << "# HELP youbot_ws_closed_slow_total Clients closed because they stopped reading.\n"
         "# TYPE youbot_ws_closed_slow_total counter\n"
      << "youbot_ws_closed_slow_total " << stream.closed_slow << "\n";
  out << "# HELP youbot_ws_messages_sent_total Messages written to stream clients.\n"
         "# TYPE youbot_ws_messages_sent_total counter\n"
      << "youbot_ws_messages_sent_total " << stream.sent_messages << "\n";
  out << "# HELP youbot_control_loop_period_seconds Robot time per control cycle.\n"
         "# TYPE youbot_control_loop_period_seconds gauge\n"
      << "youbot_control_loop_period_seconds " << loop_period << "\n";
  out << "# HELP youbot_control_loop_cycle_wall_seconds Wall time of the last control cycle.\n"
         "# TYPE youbot_control_loop_cycle_wall_seconds gauge\n"
      << "youbot_control_loop_cycle_wall_seconds " << robot.cycle_wall_seconds << "\n";
  out << "# HELP youbot_control_loop_period_wall_seconds Wall time between the starts of two control cycles.\n"
         "# TYPE youbot_control_loop_period_wall_seconds histogram\n";
  {
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < RobotSnapshot::kPeriodBuckets.size(); ++i) {
      cumulative += robot.period_counts[i];
      out << "youbot_control_loop_period_wall_seconds_bucket{le=\"" << RobotSnapshot::kPeriodBuckets[i]
          << "\"} " << cumulative << "\n";
    }
    cumulative += robot.period_counts.back();
    out << "youbot_control_loop_period_wall_seconds_bucket{le=\"+Inf\"} " << cumulative << "\n"
        << "youbot_control_loop_period_wall_seconds_count " << cumulative << "\n";
  }
  out << "# HELP youbot_control_loop_period_max_seconds Longest wall time between two cycle starts.\n"
         "# TYPE youbot_control_loop_period_max_seconds gauge\n"
      << "youbot_control_loop_period_max_seconds " << robot.period_max << "\n";
  out << "# HELP youbot_control_loop_cycles_total Control cycles run.\n# TYPE youbot_control_loop_cycles_total counter\n"
      << "youbot_control_loop_cycles_total " << robot.cycle << "\n";
  out << "# HELP youbot_robot_time_seconds Robot (simulated) time.\n# TYPE youbot_robot_time_seconds gauge\n"
      << "youbot_robot_time_seconds " << robot.state.time << "\n";
  out << "# HELP youbot_estop_engaged 1 while the emergency stop is latched.\n# TYPE youbot_estop_engaged gauge\n"
      << "youbot_estop_engaged " << (robot.estop ? 1 : 0) << "\n";
  out << "# HELP youbot_tasks_total Tasks finished, by outcome.\n# TYPE youbot_tasks_total counter\n";
  for (const char* s : {"succeeded", "failed", "cancelled"}) {
    const auto it = task_outcomes_.find(s);
    out << "youbot_tasks_total{status=\"" << s << "\"} " << (it == task_outcomes_.end() ? 0 : it->second) << "\n";
  }
  return out.str();
}

CloudStreamer::CloudStreamer(ControlLoop& loop, std::shared_ptr<StreamHub> hub)
    : loop_(loop), hub_(std::move(hub)) {}

CloudStreamer::~CloudStreamer() { Stop(); }

void CloudStreamer::Start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] { Run(); });
}

void CloudStreamer::Stop() {
  if (!running_.exchange(false)) return;
  thread_.join();
}

void CloudStreamer::Run() {
  using Clock = std::chrono::steady_clock;
  while (running_) {
    const double hz = hub_->WantedCloudHz();
    if (hz <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      continue;
    }
    const auto start = Clock::now();
    // One camera frame, decimated per client (each subscriber's cloud_stride).
    const auto f = loop_.RunOnLoop<std::shared_ptr<const core::RgbdFrame>>(
        [](hw::RobotBackend& b) -> core::Expected<std::shared_ptr<const core::RgbdFrame>> {
          auto frame = b.ReadCamera();
          if (!frame) return tl::unexpected(frame.error());
          return std::make_shared<const core::RgbdFrame>(std::move(*frame));
        },
        std::chrono::milliseconds(2000));
    if (f) {
      hub_->PublishClouds([&f](int stride) {
        return std::make_shared<const std::string>(EncodeCloudFrame(BackProject(**f, stride), (*f)->time));
      });
    }
    const auto next = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
    while (running_ && Clock::now() < next) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace youbot::server
