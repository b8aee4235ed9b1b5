#pragma once
#include <atomic>
#include <functional>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>

#include <boost/beast/core/tcp_stream.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>
#include <nlohmann/json.hpp>

#include "youbot/core/types.hpp"
#include "youbot/server/api/router.hpp"

namespace youbot::server {

class WebSocketSession;

/// Per-client queue limits of the stream (api/openapi.yaml, "WebSocket stream").
struct StreamLimits {
  std::size_t max_queued_clouds = 2;       ///< older cloud frames are dropped beyond this
  std::size_t max_queued_control = 512;    ///< task/error messages; beyond this the client is closed
  std::size_t max_queued_bytes = 16 << 20; ///< whole queue; beyond this the client is closed
  double max_cloud_hz = 15;                ///< upper bound of a client's cloud_hz
  int max_cloud_stride = 16;               ///< coarsest decimation a client may ask for
  std::chrono::seconds idle_timeout{15};   ///< dead peers (no pong) are closed within this
};

/// Fan-out of the WebSocket stream `GET /api/v1/stream`: state and plan (latest-only), task
/// events (never dropped), point clouds (binary, drop-oldest). Thread-safe.
class StreamHub : public std::enable_shared_from_this<StreamHub> {
 public:
  explicit StreamHub(StreamLimits limits = {}) : limits_(limits) {}

  /// Takes over an authenticated upgrade request (called by HttpServer).
  /// `slot` is held as long as the session lives (the server's connection count).
  void Accept(boost::beast::tcp_stream&& stream,
              boost::beast::http::request<boost::beast::http::string_body>&& req, Role role,
              std::shared_ptr<void> slot = nullptr);

  /// {"type":"state",...} to "state" subscribers; a queued, unsent state is replaced.
  void PublishState(const nlohmann::json& message);
  /// {"type":"task",...} etc. to "tasks" subscribers; never dropped.
  void PublishEvent(const nlohmann::json& message);
  /// {"type":"plan",...} to "tasks" subscribers; a queued, unsent plan is replaced.
  void PublishPlan(const nlohmann::json& message);
  /// A binary cloud frame (EncodeCloudFrame) to "cloud" subscribers whose rate allows it.
  void PublishCloud(std::shared_ptr<const std::string> frame);
  /// Per-client decimation: `encode(stride)` makes the frame of every stride-th pixel; it is
  /// called once per stride that a subscriber whose rate allows a frame now asked for (outside
  /// the hub's lock), and each gets the frame of its own stride.
  using CloudEncoder = std::function<std::shared_ptr<const std::string>(int stride)>;
  void PublishClouds(const CloudEncoder& encode);

  /// Whether any client subscribed to "state" (none: the state message need not be built).
  bool WantsState() const;
  /// Highest cloud_hz among cloud subscribers (0 = nobody wants clouds).
  double WantedCloudHz() const;

  /// What a `{"teleop":{…}}` client message becomes: the REST call
  /// POST /api/v1/robot/base/velocity with that body, the session's role and client id (the
  /// composition root passes Router::Dispatch). Unset: teleop messages are refused.
  using CommandHandler = std::function<ApiResponse(ApiRequest)>;
  void set_command_handler(CommandHandler handler) {
    std::lock_guard<std::mutex> lock(mutex_);
    command_handler_ = std::move(handler);
  }
  /// Runs the handler (called by sessions); 503 when none is set.
  ApiResponse HandleCommand(ApiRequest request) const;

  struct Stats {
    std::size_t clients = 0;
    std::uint64_t dropped_clouds = 0;
    std::uint64_t replaced_states = 0;
    std::uint64_t closed_slow = 0;
    std::uint64_t sent_messages = 0;
  };
  Stats stats() const;

  /// Closes every session (server shutdown).
  void CloseAll();

  // For sessions.
  void Join(const std::shared_ptr<WebSocketSession>& s);
  void Leave(WebSocketSession* s);
  const StreamLimits& limits() const { return limits_; }
  std::atomic<std::uint64_t> dropped_clouds{0}, replaced_states{0}, closed_slow{0}, sent_messages{0};

 private:
  StreamLimits limits_;
  mutable std::mutex mutex_;
  std::set<std::shared_ptr<WebSocketSession>> sessions_;
  CommandHandler command_handler_;
};

/// Binary cloud frame (little-endian), documented in api/openapi.yaml:
///   0  char[4] "YBC1"      4  uint32 count N     8  float64 time [s]
///   16 float32 scale [m]  20 float32 origin x, y, z [m] (frame: world)   32 uint32 flags (0)
///   36 int16[3N] positions: p = origin + scale·q     36+6N  uint8[3N] colours r, g, b
struct CloudPointRgb {
  float x, y, z;
  std::uint8_t r, g, b;
};
/// Back-projects the valid depth pixels of every stride-th row and column into W:
/// p_C = ((u − cx)/fx·z, (v − cy)/fy·z, z), p_W = X_WC·p_C, with the pixel's colour.
std::vector<CloudPointRgb> BackProject(const core::RgbdFrame& frame, int stride = 1);

/// What a stream client asked for so far (its subscriptions).
struct StreamSubscription {
  bool state = false, tasks = false;
  double cloud_hz = 0;            ///< 0 = no clouds
  double cloud_hz_requested = 5;  ///< the rate used when "cloud" is subscribed
  int cloud_stride = 2;           ///< every cloud_stride-th pixel in u and v (1–16): the density
};
/// One client message (text) applied to `current`: the reply to send (a "subscribed" ack or an
/// "error") and, when accepted, the new subscription. Pure; nesting deeper than 32 is refused.
struct StreamReply {
  std::string text;
  std::optional<StreamSubscription> next;
  /// A `{"teleop":{"vx","vy","wz","ttl"},"id"}` message: the command's body (its fields are
  /// checked by the REST handler it is passed to) and its id; `text` is then empty.
  std::optional<nlohmann::json> teleop = std::nullopt;
  nlohmann::json id = nullptr;
};
StreamReply HandleStreamMessage(const std::string& text, const StreamSubscription& current, double max_cloud_hz);

std::string EncodeCloudFrame(const std::vector<CloudPointRgb>& points, double time, double scale = 0.001);

}  // namespace youbot::server
