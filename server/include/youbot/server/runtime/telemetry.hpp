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
  static constexpr double kBuckets[] = {0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1, 5};
  // The request counters, in shards: each I/O thread counts into its own (a lock and a cache
  // line no other thread touches on the hot path); Render sums them.
  struct alignas(64) RequestShard {
    std::mutex mutex;
    std::map<std::pair<std::string, unsigned>, std::uint64_t> requests;
    std::uint64_t latency_buckets[8] = {};
    std::uint64_t latency_count = 0;
    double latency_sum = 0;
  };
  static constexpr int kShards = 8;
  mutable RequestShard shards_[kShards];
  std::atomic<int> next_shard_{0};
  mutable std::mutex mutex_;  // task_outcomes_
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
