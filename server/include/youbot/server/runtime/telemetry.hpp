#pragma once
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "youbot/server/net/stream_hub.hpp"
#include "youbot/server/runtime/control_loop.hpp"

namespace youbot::server {

/// Prometheus counters of the server (GET /metrics). Thread-safe.
class Metrics {
 public:
  void ObserveRequest(const std::string& method, unsigned status, double seconds);
  void CountTaskOutcome(const std::string& status);
  /// The text exposition format (version 0.0.4).
  std::string Render(const StreamHub::Stats& stream, const RobotSnapshot& robot, double loop_period) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, unsigned>, std::uint64_t> requests_;
  static constexpr double kBuckets[] = {0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1, 5};
  std::uint64_t latency_buckets_[8] = {};
  std::uint64_t latency_count_ = 0;
  double latency_sum_ = 0;
  std::map<std::string, std::uint64_t> task_outcomes_;
};

/// Streams camera clouds to the hub at the highest rate a subscriber asked for (none: idle),
/// each subscriber's at the density it asked for (StreamHub::PublishClouds).
class CloudStreamer {
 public:
  CloudStreamer(ControlLoop& loop, std::shared_ptr<StreamHub> hub);
  ~CloudStreamer();
  void Start();
  void Stop();

 private:
  void Run();
  ControlLoop& loop_;
  std::shared_ptr<StreamHub> hub_;
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace youbot::server
