#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <iostream>
#include <map>
#include <vector>

#include <Eigen/Geometry>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "youbot/server/api/codec.hpp"
#include "youbot/server/net/stream_hub.hpp"

namespace youbot::server {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using nlohmann::json;

std::vector<CloudPointRgb> BackProject(const core::RgbdFrame& f, int stride) {
  std::vector<CloudPointRgb> out;
  const auto& K = f.intrinsics;
  out.reserve(static_cast<size_t>(K.width) * K.height / static_cast<size_t>(stride * stride));
  for (int v = 0; v < K.height; v += stride) {
    for (int u = 0; u < K.width; u += stride) {
      const size_t i = static_cast<size_t>(v) * K.width + u;
      const double z = f.depth[i];
      if (!(z > 0) || !std::isfinite(z)) continue;
      const Eigen::Vector3d p_W = f.X_WC * Eigen::Vector3d((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
      out.push_back({float(p_W.x()), float(p_W.y()), float(p_W.z()), f.rgb[3 * i], f.rgb[3 * i + 1], f.rgb[3 * i + 2]});
    }
  }
  return out;
}

std::string EncodeCloudFrame(const std::vector<CloudPointRgb>& points, double time, double scale) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(0), hi = Eigen::Vector3f::Constant(0);
  if (!points.empty()) {
    lo = hi = Eigen::Vector3f(points[0].x, points[0].y, points[0].z);
    for (const auto& p : points) {
      lo = lo.cwiseMin(Eigen::Vector3f(p.x, p.y, p.z));
      hi = hi.cwiseMax(Eigen::Vector3f(p.x, p.y, p.z));
    }
  }
  const Eigen::Vector3f origin = 0.5f * (lo + hi);
  // Grow the step if the cloud is wider than ±32767 steps.
  const float extent = (hi - lo).maxCoeff() * 0.5f;
  const float s = std::max(static_cast<float>(scale), extent / 32000.0f);
  const std::uint32_t n = static_cast<std::uint32_t>(points.size());
  std::string out(36 + 9 * static_cast<size_t>(n), '\0');
  char* b = out.data();
  std::memcpy(b, "YBC1", 4);
  std::memcpy(b + 4, &n, 4);
  std::memcpy(b + 8, &time, 8);
  std::memcpy(b + 16, &s, 4);
  std::memcpy(b + 20, origin.data(), 12);
  const std::uint32_t flags = 0;
  std::memcpy(b + 32, &flags, 4);
  std::int16_t* q = reinterpret_cast<std::int16_t*>(b + 36);  // 36 is even: aligned for int16
  std::uint8_t* c = reinterpret_cast<std::uint8_t*>(b + 36 + 6 * static_cast<size_t>(n));
  for (std::uint32_t i = 0; i < n; ++i) {
    const CloudPointRgb& p = points[i];
    const float v[3] = {p.x, p.y, p.z};
    for (int k = 0; k < 3; ++k) {
      const float steps = std::round((v[k] - origin[k]) / s);
      const std::int16_t qs = static_cast<std::int16_t>(std::clamp(steps, -32767.0f, 32767.0f));
      std::memcpy(q + 3 * i + k, &qs, 2);
    }
    c[3 * i] = p.r;
    c[3 * i + 1] = p.g;
    c[3 * i + 2] = p.b;
  }
  return out;
}

namespace {

std::string StreamError(const std::string& code, const std::string& message) {
  return json{{"type", "error"}, {"error", {{"code", code}, {"message", message}, {"details", json::object()}}}}
      .dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace

StreamReply HandleStreamMessage(const std::string& text, const StreamSubscription& current, double max_cloud_hz) {
  if (codec::JsonDepth(text) > codec::kMaxJsonDepth) {
    return {StreamError("invalid_json", "client messages nest at most " + std::to_string(codec::kMaxJsonDepth) +
                                            " levels"),
            std::nullopt};
  }
  const json m = json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object()) return {StreamError("invalid_json", "client messages are JSON objects"), {}};
  for (const auto& item : m.items()) {
    if (item.key() != "subscribe" && item.key() != "unsubscribe" && item.key() != "cloud_hz" && item.key() != "id" &&
        item.key() != "teleop" && item.key() != "cloud_stride") {
      return {StreamError("invalid_request", "unknown field " + item.key().substr(0, 64) +
                                                 " (expected subscribe, unsubscribe, cloud_hz, cloud_stride, teleop)"),
              {}};
    }
  }
  if (m.contains("teleop")) {  // a drive command: only teleop and id
    if (m.size() > (m.contains("id") ? 2u : 1u)) {
      return {StreamError("invalid_request", "a teleop message carries only teleop and id"), {}};
    }
    if (!m["teleop"].is_object()) {
      return {StreamError("invalid_request", "teleop must be an object {vx, vy, wz, ttl}"), {}};
    }
    StreamReply r;
    r.teleop = m["teleop"];
    if (m.contains("id")) r.id = m["id"];
    return r;
  }
  StreamSubscription next = current;
  if (m.contains("cloud_hz")) {
    const json& v = m["cloud_hz"];
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() <= 0 || v.get<double>() > max_cloud_hz) {
      return {StreamError("invalid_request", "cloud_hz must be a number in (0, " + std::to_string(max_cloud_hz) + "]"),
              {}};
    }
    next.cloud_hz_requested = v.get<double>();
  }
  if (m.contains("cloud_stride")) {
    const json& v = m["cloud_stride"];
    if (!v.is_number_integer() || v.get<long long>() < 1 || v.get<long long>() > 16) {
      return {StreamError("invalid_request", "cloud_stride must be an integer in [1, 16]"), {}};
    }
    next.cloud_stride = static_cast<int>(v.get<long long>());
  }
  bool cloud = current.cloud_hz > 0;
  for (const char* key : {"subscribe", "unsubscribe"}) {
    if (!m.contains(key)) continue;
    const json& list = m[key];
    if (!list.is_array()) return {StreamError("invalid_request", std::string(key) + " must be an array of topics"), {}};
    for (const json& t : list) {
      const bool on = std::string(key) == "subscribe";
      if (t == "state") next.state = on;
      else if (t == "tasks") next.tasks = on;
      else if (t == "cloud") cloud = on;
      else return {StreamError("invalid_request", "unknown topic (expected state, tasks, cloud)"), {}};
    }
  }
  next.cloud_hz = cloud ? next.cloud_hz_requested : 0.0;
  json ack = {{"type", "subscribed"}, {"state", next.state}, {"tasks", next.tasks}, {"cloud_hz", next.cloud_hz},
              {"cloud_stride", next.cloud_stride}};
  if (m.contains("id")) ack["id"] = m["id"];
  return {ack.dump(-1, ' ', false, json::error_handler_t::replace), next};
}

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  enum class Kind { kState, kPlan, kControl, kCloud };

  WebSocketSession(beast::tcp_stream&& stream, std::shared_ptr<StreamHub> hub, Role role, std::shared_ptr<void> slot)
      : ws_(std::move(stream)), hub_(std::move(hub)), role_(role), slot_(std::move(slot)) {}

  void Start(beast::http::request<beast::http::string_body>&& req) {
    // The control lease's owner: ?client= (a browser cannot set headers on a WebSocket) or X-Client-Id.
    if (const auto id = req.find("X-Client-Id"); id != req.end() && !id->value().empty()) {
      client_id_ = std::string(id->value()).substr(0, 64);
    } else {
      const std::string target(req.target());
      for (size_t at = target.find('?'); at != std::string::npos; at = target.find('&', at + 1)) {
        if (target.compare(at + 1, 7, "client=") != 0) continue;
        const size_t end = target.find('&', at + 1);
        const std::string v = target.substr(at + 8, end == std::string::npos ? std::string::npos : end - at - 8);
        if (!v.empty()) client_id_ = v.substr(0, 64);
        break;
      }
    }
    websocket::stream_base::timeout t;
    t.handshake_timeout = std::chrono::seconds(10);
    t.idle_timeout = hub_->limits().idle_timeout;  // a ping after half of it; closed at the end
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.read_message_max(64 << 10);
    // A browser that offered subprotocols (the dashboard: "youbot.v1" and "bearer.TOKEN") must get
    // one of them back; the token's is never echoed.
    bool offered_v1 = false;
    if (const auto p = req.find(beast::http::field::sec_websocket_protocol); p != req.end()) {
      const std::string offered(p->value());
      for (size_t at = offered.find("youbot.v1"); at != std::string::npos; at = offered.find("youbot.v1", at + 1)) {
        const bool starts = at == 0 || offered[at - 1] == ',' || offered[at - 1] == ' ';
        const size_t end = at + 9;
        if (starts && (end == offered.size() || offered[end] == ',' || offered[end] == ' ')) offered_v1 = true;
      }
    }
    ws_.set_option(websocket::stream_base::decorator([offered_v1](websocket::response_type& res) {
      res.set(beast::http::field::server, "youbot-server");
      if (offered_v1) res.set(beast::http::field::sec_websocket_protocol, "youbot.v1");
    }));
    auto self = shared_from_this();
    auto request = std::make_shared<beast::http::request<beast::http::string_body>>(std::move(req));
    ws_.async_accept(*request, [self, request](beast::error_code ec) {
      if (ec) return;
      self->hub_->Join(self);
      self->Send(Kind::kControl, std::make_shared<const std::string>(
                                      json{{"type", "hello"},
                                           {"role", self->role_ == Role::kOperator ? "operator" : "viewer"},
                                           {"topics", {"state", "tasks", "cloud"}}}
                                          .dump()),
                 false);
      self->Read();
    });
  }

  /// Queues a message; the policy depends on its kind (see StreamLimits).
  void Send(Kind kind, std::shared_ptr<const std::string> payload, bool binary) {
    net::post(ws_.get_executor(), [self = shared_from_this(), kind, payload = std::move(payload), binary] {
      self->Enqueue(kind, payload, binary);
    });
  }

  bool wants_state() const { return state_; }
  bool wants_tasks() const { return tasks_; }
  bool wants_cloud() const { return cloud_hz_ > 0; }
  double cloud_hz() const { return cloud_hz_; }
  int cloud_stride() const { return cloud_stride_; }

  /// Rate gate for clouds (called from any thread).
  bool CloudDue(std::chrono::steady_clock::time_point now) {
    const double hz = cloud_hz_;
    if (hz <= 0) return false;
    std::lock_guard<std::mutex> lock(gate_);
    if (now - last_cloud_ < std::chrono::duration<double>(0.95 / hz)) return false;
    last_cloud_ = now;
    return true;
  }

  void Close() {
    net::post(ws_.get_executor(), [self = shared_from_this()] { self->DoClose(websocket::close_code::going_away); });
  }

 private:
  struct Outgoing {
    Kind kind;
    std::shared_ptr<const std::string> payload;
    bool binary;
  };

  void Enqueue(Kind kind, std::shared_ptr<const std::string> payload, bool binary) {
    if (closing_) return;
    const StreamLimits& lim = hub_->limits();
    // The front element may be in flight; never touch it.
    const size_t first = writing_ ? 1 : 0;
    if (kind == Kind::kState || kind == Kind::kPlan) {  // latest only
      for (size_t i = first; i < queue_.size(); ++i) {
        if (queue_[i].kind == kind) {
          queued_bytes_ += payload->size() - queue_[i].payload->size();
          queue_[i].payload = payload;
          if (kind == Kind::kState) hub_->replaced_states++;
          return;
        }
      }
    } else if (kind == Kind::kCloud) {
      size_t clouds = 0;
      for (size_t i = first; i < queue_.size(); ++i) clouds += queue_[i].kind == Kind::kCloud;
      while (clouds >= lim.max_queued_clouds) {
        for (size_t i = first; i < queue_.size(); ++i) {
          if (queue_[i].kind == Kind::kCloud) {
            queued_bytes_ -= queue_[i].payload->size();
            queue_.erase(queue_.begin() + static_cast<long>(i));
            hub_->dropped_clouds++;
            --clouds;
            break;
          }
        }
      }
    } else {
      size_t control = 0;
      for (const Outgoing& o : queue_) control += o.kind == Kind::kControl;
      if (control >= lim.max_queued_control) {  // never drop a control message: close instead
        hub_->closed_slow++;
        return DoClose(websocket::close_code::policy_error);
      }
    }
    queued_bytes_ += payload->size();
    if (queued_bytes_ > lim.max_queued_bytes) {
      hub_->closed_slow++;
      return DoClose(websocket::close_code::policy_error);
    }
    queue_.push_back({kind, std::move(payload), binary});
    if (!writing_) Write();
  }

  void Write() {
    writing_ = true;
    const Outgoing& o = queue_.front();
    ws_.binary(o.binary);
    ws_.async_write(net::buffer(*o.payload), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->OnWrite(ec);
    });
  }

  void OnWrite(beast::error_code ec) {
    writing_ = false;
    if (!queue_.empty()) {
      queued_bytes_ -= queue_.front().payload->size();
      queue_.pop_front();
    }
    if (ec) return Fail();
    hub_->sent_messages++;
    if (!queue_.empty() && !closing_) Write();
  }

  void Read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->OnRead(ec); });
  }

  void OnRead(beast::error_code ec) {
    if (ec) return Fail();
    const std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    HandleClientMessage(text);
    Read();
  }

  void HandleClientMessage(const std::string& text) {
    StreamSubscription now;
    now.state = state_;
    now.tasks = tasks_;
    now.cloud_hz = cloud_hz_;
    now.cloud_hz_requested = cloud_hz_requested_;
    now.cloud_stride = cloud_stride_;
    StreamReply reply = HandleStreamMessage(text, now, hub_->limits().max_cloud_hz);
    if (reply.teleop) {  // the REST handler decides (role, bounds, e-stop, lease)
      ApiRequest request;
      request.method = beast::http::verb::post;
      request.path = "/api/v1/robot/base/velocity";
      request.body = reply.teleop->dump();
      request.role = role_;
      request.client_id = client_id_;
      const ApiResponse answer = hub_->HandleCommand(std::move(request));
      json out;
      if (static_cast<unsigned>(answer.status) < 300) {
        out = answer.body;
        out["type"] = "teleop";
      } else {
        out = {{"type", "error"}, {"status", static_cast<unsigned>(answer.status)},
               {"error", answer.body.value("error", json::object())}};
      }
      if (!reply.id.is_null()) out["id"] = reply.id;
      Enqueue(Kind::kControl, std::make_shared<const std::string>(out.dump(-1, ' ', false, json::error_handler_t::replace)),
              false);
      return;
    }
    if (reply.next) {
      state_ = reply.next->state;
      tasks_ = reply.next->tasks;
      cloud_hz_ = reply.next->cloud_hz;
      cloud_hz_requested_ = reply.next->cloud_hz_requested;
      cloud_stride_ = reply.next->cloud_stride;
    }
    Enqueue(Kind::kControl, std::make_shared<const std::string>(std::move(reply.text)), false);
  }

  void DoClose(websocket::close_code code) {
    if (closing_) return;
    closing_ = true;
    // The front message may be in flight (its buffer is being written): keep it until OnWrite.
    while (queue_.size() > (writing_ ? 1u : 0u)) {
      queued_bytes_ -= queue_.back().payload->size();
      queue_.pop_back();
    }
    hub_->Leave(this);
    ws_.async_close(code, [self = shared_from_this()](beast::error_code) {});
  }

  void Fail() {
    if (!closing_) {
      closing_ = true;
      hub_->Leave(this);
    }
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

  websocket::stream<beast::tcp_stream> ws_;
  std::shared_ptr<StreamHub> hub_;
  Role role_;
  std::string client_id_ = "anonymous";
  std::shared_ptr<void> slot_;
  beast::flat_buffer buffer_;
  std::deque<Outgoing> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool closing_ = false;
  std::atomic<bool> state_{false}, tasks_{false};
  std::atomic<double> cloud_hz_{0};
  std::atomic<int> cloud_stride_{2};
  double cloud_hz_requested_ = 5;
  std::mutex gate_;
  std::chrono::steady_clock::time_point last_cloud_;
};

void StreamHub::Accept(beast::tcp_stream&& stream, beast::http::request<beast::http::string_body>&& req, Role role,
                       std::shared_ptr<void> slot) {
  std::make_shared<WebSocketSession>(std::move(stream), shared_from_this(), role, std::move(slot))
      ->Start(std::move(req));
}

void StreamHub::Join(const std::shared_ptr<WebSocketSession>& s) {
  std::lock_guard<std::mutex> lock(mutex_);
  sessions_.insert(s);
}

void StreamHub::Leave(WebSocketSession* s) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = sessions_.begin(); it != sessions_.end(); ++it) {
    if (it->get() == s) {
      sessions_.erase(it);
      return;
    }
  }
}

void StreamHub::PublishState(const json& message) {
  auto payload = std::make_shared<const std::string>(message.dump(-1, ' ', false, json::error_handler_t::replace));
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : sessions_) {
    if (s->wants_state()) s->Send(WebSocketSession::Kind::kState, payload, false);
  }
}

void StreamHub::PublishEvent(const json& message) {
  auto payload = std::make_shared<const std::string>(message.dump(-1, ' ', false, json::error_handler_t::replace));
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : sessions_) {
    if (s->wants_tasks()) s->Send(WebSocketSession::Kind::kControl, payload, false);
  }
}

void StreamHub::PublishPlan(const json& message) {
  auto payload = std::make_shared<const std::string>(message.dump(-1, ' ', false, json::error_handler_t::replace));
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : sessions_) {
    if (s->wants_tasks()) s->Send(WebSocketSession::Kind::kPlan, payload, false);
  }
}

void StreamHub::PublishCloud(std::shared_ptr<const std::string> frame) {
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : sessions_) {
    if (s->CloudDue(now)) s->Send(WebSocketSession::Kind::kCloud, frame, true);
  }
}

void StreamHub::PublishClouds(const CloudEncoder& encode) {
  const auto now = std::chrono::steady_clock::now();
  std::vector<std::shared_ptr<WebSocketSession>> due;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& s : sessions_) {
      if (s->CloudDue(now)) due.push_back(s);
    }
  }
  std::map<int, std::shared_ptr<const std::string>> frames;  // one encoding per stride
  for (const auto& s : due) {
    const int stride = s->cloud_stride();
    auto it = frames.find(stride);
    if (it == frames.end()) it = frames.emplace(stride, encode(stride)).first;
    if (it->second) s->Send(WebSocketSession::Kind::kCloud, it->second, true);
  }
}

double StreamHub::WantedCloudHz() const {
  std::lock_guard<std::mutex> lock(mutex_);
  double hz = 0;
  for (const auto& s : sessions_) hz = std::max(hz, s->cloud_hz());
  return hz;
}

bool StreamHub::WantsState() const {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& s : sessions_) {
    if (s->wants_state()) return true;
  }
  return false;
}

ApiResponse StreamHub::HandleCommand(ApiRequest request) const {
  CommandHandler handler;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    handler = command_handler_;
  }
  if (!handler) {
    ApiResponse r;
    r.status = beast::http::status::service_unavailable;
    r.body = {{"error", {{"code", "unavailable"}, {"message", "this server takes no commands on the stream"},
                         {"details", json::object()}}}};
    return r;
  }
  return handler(std::move(request));
}

StreamHub::Stats StreamHub::stats() const {
  Stats st;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    st.clients = sessions_.size();
  }
  st.dropped_clouds = dropped_clouds;
  st.replaced_states = replaced_states;
  st.closed_slow = closed_slow;
  st.sent_messages = sent_messages;
  return st;
}

void StreamHub::CloseAll() {
  std::set<std::shared_ptr<WebSocketSession>> all;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    all = sessions_;
  }
  for (const auto& s : all) s->Close();
}

}  // namespace youbot::server
