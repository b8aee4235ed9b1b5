// The stream's fan-out (StreamHub) through real WebSocket connections on loopback: subscribers
// get what is published in order, a stalled subscriber neither blocks the publisher nor the
// others (its clouds dropped oldest first and counted; its task events never dropped: it is cut
// off instead), unsubscribing stops a topic, many subscribers each get everything.
#include "youbot/server/net/stream_hub.hpp"

#include <chrono>
#include <cstring>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <gtest/gtest.h>

namespace youbot::server {
namespace {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;
using namespace std::chrono_literals;

// Waits up to a minute for `done` (a hang guard, not a bound).
template <class Pred>
bool Eventually(Pred done) {
  for (const auto end = std::chrono::steady_clock::now() + 1min; std::chrono::steady_clock::now() < end;) {
    if (done()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return done();
}

// One stream client: a WebSocket on its own io_context, read with a deadline.
class Client {
 public:
  struct Message {
    bool binary = false;
    std::string data;
    json text() const { return json::parse(data, nullptr, false); }
  };

  // Connects through `acceptor` and hands the upgrade request to `hub`, as HttpServer does.
  // `small_buffers`: the kernel holds little of what the client does not read (a slow link).
  Client(tcp::acceptor& acceptor, StreamHub& hub, bool small_buffers = false, Role role = Role::kViewer,
         const std::string& target = "/api/v1/stream")
      : ws_(ioc_) {
    tcp::socket& socket = beast::get_lowest_layer(ws_).socket();
    socket.open(tcp::v4());
    if (small_buffers) socket.set_option(net::socket_base::receive_buffer_size(4096));
    socket.connect(acceptor.local_endpoint());
    auto server_side = std::async(std::launch::async, [&acceptor, &hub, small_buffers, role] {
      tcp::socket s = acceptor.accept();
      if (small_buffers) s.set_option(net::socket_base::send_buffer_size(4096));
      beast::flat_buffer buffer;
      beast::http::request<beast::http::string_body> req;
      beast::http::read(s, buffer, req);
      hub.Accept(beast::tcp_stream(std::move(s)), std::move(req), role);
    });
    beast::error_code ec;
    bool done = false;
    ws_.async_handshake("127.0.0.1", target, [&](beast::error_code e) {
      ec = e;
      done = true;
    });
    ioc_.run_for(1min);
    server_side.get();
    EXPECT_TRUE(done && !ec) << "handshake: " << ec.message();
    const auto hello = Read();
    EXPECT_TRUE(hello && hello->text().value("type", "") == "hello");  // joined the hub
  }

  // The next message, or nullopt when none came within a minute or the stream ended.
  std::optional<Message> Read() {
    buffer_.clear();
    bool done = false;
    beast::error_code ec;
    ws_.async_read(buffer_, [&](beast::error_code e, std::size_t) {
      ec = e;
      done = true;
    });
    ioc_.restart();
    ioc_.run_for(1min);
    if (!done) {
      beast::get_lowest_layer(ws_).socket().close();
      ioc_.restart();
      ioc_.run();
      ADD_FAILURE() << "no message within a minute";
      return std::nullopt;
    }
    if (ec) {
      error_ = ec;
      return std::nullopt;
    }
    return Message{ws_.got_binary(), beast::buffers_to_string(buffer_.data())};
  }

  // Sends a client message and returns the hub's answer (the "subscribed" ack).
  json Ask(const json& message) {
    beast::error_code ec;
    ws_.text(true);
    ws_.write(net::buffer(message.dump()), ec);
    EXPECT_FALSE(ec) << ec.message();
    const auto reply = Read();
    return reply ? reply->text() : json();
  }

  // Why the stream ended (after Read returned nullopt), and the close code the server sent.
  beast::error_code error() const { return error_; }
  websocket::close_code close_code() const { return static_cast<websocket::close_code>(ws_.reason().code); }

  void Close() {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

 private:
  net::io_context ioc_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  beast::error_code error_;
};

class StreamHubTest : public ::testing::Test {
 protected:
  void Start(StreamLimits limits = {}) {
    limits.idle_timeout = 10min;  // a stalled test client sends no pong: not what is tested here
    hub_ = std::make_shared<StreamHub>(limits);
    acceptor_ = std::make_unique<tcp::acceptor>(ioc_, tcp::endpoint(net::ip::make_address("127.0.0.1"), 0));
    thread_ = std::thread([this] { ioc_.run(); });
  }
  void TearDown() override {
    if (hub_) {
      hub_->CloseAll();
      EXPECT_TRUE(Eventually([&] { return hub_->stats().clients == 0; }));
    }
    work_.reset();
    ioc_.stop();
    if (thread_.joinable()) thread_.join();
  }
  std::unique_ptr<Client> Connect(bool small_buffers = false, Role role = Role::kViewer,
                                  const std::string& target = "/api/v1/stream") {
    return std::make_unique<Client>(*acceptor_, *hub_, small_buffers, role, target);
  }
  static json Event(int seq, std::size_t pad = 0) {
    return {{"type", "task"}, {"seq", seq}, {"pad", std::string(pad, 'p')}};
  }

  net::io_context ioc_;
  net::executor_work_guard<net::io_context::executor_type> work_ = net::make_work_guard(ioc_);
  std::unique_ptr<tcp::acceptor> acceptor_;
  std::shared_ptr<StreamHub> hub_;
  std::thread thread_;
};

TEST_F(StreamHubTest, SubscribersGetWhatIsPublishedOnTheirTopicsInOrder) {
  Start();
  auto tasks = Connect();
  auto state = Connect();
  EXPECT_EQ(tasks->Ask({{"subscribe", {"tasks"}}}),
            (json{{"type", "subscribed"}, {"state", false}, {"tasks", true}, {"cloud_hz", 0.0}, {"cloud_stride", 2}}));
  EXPECT_EQ(state->Ask({{"subscribe", {"state"}}, {"id", 3}}).value("id", 0), 3);
  EXPECT_EQ(hub_->stats().clients, 2u);
  for (int i = 0; i < 20; ++i) hub_->PublishEvent(Event(i));
  hub_->PublishState({{"type", "state"}, {"time", 1.5}});
  for (int i = 0; i < 20; ++i) {
    const auto m = tasks->Read();
    ASSERT_TRUE(m);
    EXPECT_FALSE(m->binary);
    EXPECT_EQ(m->text().value("seq", -1), i);
  }
  // The state subscriber got no task event: the state is its next message.
  const auto s = state->Read();
  ASSERT_TRUE(s);
  EXPECT_EQ(s->text(), (json{{"type", "state"}, {"time", 1.5}}));
}

// Drive commands on the stream go to the command handler as the REST teleop call, with the
// session's role and client id: the router's access rule refuses a viewer (403 in the error),
// what the handler refuses comes back in the REST error shape, each reply carries the id.
TEST_F(StreamHubTest, TeleopMessagesBecomeTheRestCallWithTheSessionsRoleAndClient) {
  Start();
  std::mutex mutex;
  std::vector<ApiRequest> seen;
  Router router;
  router.Add(http::verb::post, "/api/v1/robot/base/velocity", Access::kOperator, [&](const ApiRequest& r) {
    std::lock_guard<std::mutex> lock(mutex);
    seen.push_back(r);
    const json body = json::parse(r.body);
    if (body.value("ttl", 0.0) > 0.5) {
      ApiResponse e;
      e.status = http::status::unprocessable_entity;
      e.body = {{"error", {{"code", "invalid_request"}, {"message", "ttl"}, {"details", {{"field", "ttl"}}}}}};
      return e;
    }
    ApiResponse ok;
    ok.body = {{"accepted", true}, {"expires_in", body.value("ttl", 0.15)}};
    return ok;
  });
  hub_->set_command_handler([&router](ApiRequest r) { return router.Dispatch(std::move(r)); });

  auto op = Connect(false, Role::kOperator, "/api/v1/stream?token=x&client=web-abc");
  const json ok = op->Ask({{"teleop", {{"vx", 0.2}, {"vy", 0}, {"wz", 0}, {"ttl", 0.5}}}, {"id", 7}});
  EXPECT_EQ(ok.value("type", ""), "teleop");
  EXPECT_EQ(ok.value("id", 0), 7);
  EXPECT_EQ(ok.value("expires_in", 0.0), 0.5);
  {
    std::lock_guard<std::mutex> lock(mutex);
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_EQ(seen[0].client_id, "web-abc");
    EXPECT_EQ(seen[0].role, Role::kOperator);
    EXPECT_EQ(json::parse(seen[0].body).value("vx", 0.0), 0.2);
  }
  const json refused = op->Ask({{"teleop", {{"vx", 0.2}, {"ttl", 0.9}}}, {"id", 8}});
  EXPECT_EQ(refused.value("type", ""), "error");
  EXPECT_EQ(refused.value("status", 0), 422);
  EXPECT_EQ(refused["error"].value("code", ""), "invalid_request");
  EXPECT_EQ(refused.value("id", 0), 8);

  auto viewer = Connect(false, Role::kViewer);
  const json forbidden = viewer->Ask({{"teleop", {{"vx", 0.2}}}, {"id", 9}});
  EXPECT_EQ(forbidden.value("status", 0), 403);
  EXPECT_EQ(forbidden["error"].value("code", ""), "forbidden");
  EXPECT_EQ(forbidden.value("id", 0), 9);
  // Malformed: not an object, or mixed with a subscription (the REST handler never sees them).
  EXPECT_EQ(op->Ask({{"teleop", 3}})["error"].value("code", ""), "invalid_request");
  EXPECT_EQ(op->Ask({{"teleop", {{"vx", 0.1}}}, {"subscribe", {"state"}}})["error"].value("code", ""),
            "invalid_request");
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(seen.size(), 2u);  // the viewer's and the malformed ones never reached it
}

// Per-client decimation: each cloud subscriber gets the frame of the stride it asked for, and
// each stride is encoded once per publication however many clients share it.
TEST_F(StreamHubTest, EachCloudSubscriberGetsItsOwnDensityEncodedOncePerStride) {
  Start();
  auto fine = Connect();
  auto coarse = Connect();
  auto coarse2 = Connect();
  EXPECT_EQ(fine->Ask({{"subscribe", {"cloud"}}, {"cloud_hz", 10}}).value("cloud_stride", 0), 2);  // the default
  EXPECT_EQ(coarse->Ask({{"subscribe", {"cloud"}}, {"cloud_hz", 10}, {"cloud_stride", 8}}).value("cloud_stride", 0), 8);
  EXPECT_EQ(coarse2->Ask({{"subscribe", {"cloud"}}, {"cloud_stride", 8}}).value("cloud_stride", 0), 8);
  EXPECT_EQ(coarse->Ask({{"cloud_stride", 0}})["error"].value("code", ""), "invalid_request");
  EXPECT_EQ(coarse->Ask({{"cloud_stride", 2.5}})["error"].value("code", ""), "invalid_request");
  std::map<int, int> encoded;
  hub_->PublishClouds([&](int stride) {
    encoded[stride]++;
    return std::make_shared<const std::string>("stride " + std::to_string(stride));
  });
  EXPECT_EQ(encoded, (std::map<int, int>{{2, 1}, {8, 1}}));
  const auto a = fine->Read(), b = coarse->Read(), c = coarse2->Read();
  ASSERT_TRUE(a && b && c);
  EXPECT_TRUE(a->binary);
  EXPECT_EQ(a->data, "stride 2");
  EXPECT_EQ(b->data, "stride 8");
  EXPECT_EQ(c->data, "stride 8");
}

TEST_F(StreamHubTest, AnUnsubscribedTopicStopsAndAClosedClientLeaves) {
  Start();
  auto client = Connect();
  client->Ask({{"subscribe", {"tasks", "state"}}});
  hub_->PublishEvent(Event(1));
  ASSERT_EQ(client->Read()->text().value("seq", -1), 1);
  EXPECT_EQ(client->Ask({{"unsubscribe", {"tasks"}}}).value("tasks", true), false);
  hub_->PublishEvent(Event(2));  // not for this client any more
  hub_->PublishState({{"type", "state"}, {"time", 2.0}});
  const auto next = client->Read();
  ASSERT_TRUE(next);
  EXPECT_EQ(next->text().value("type", ""), "state") << "after unsubscribing: " << next->data;
  client->Close();
  EXPECT_TRUE(Eventually([&] { return hub_->stats().clients == 0; })) << "the closed client stays listed";
}

TEST_F(StreamHubTest, ManySubscribersEachGetEveryEvent) {
  Start();
  std::vector<std::unique_ptr<Client>> clients;
  for (int k = 0; k < 24; ++k) {
    clients.push_back(Connect());
    clients.back()->Ask({{"subscribe", {"tasks"}}});
  }
  EXPECT_EQ(hub_->stats().clients, 24u);
  for (int i = 0; i < 50; ++i) hub_->PublishEvent(Event(i, 100));
  for (std::size_t k = 0; k < clients.size(); ++k) {
    for (int i = 0; i < 50; ++i) {
      const auto m = clients[k]->Read();
      ASSERT_TRUE(m) << "client " << k;
      ASSERT_EQ(m->text().value("seq", -1), i) << "client " << k;
    }
  }
}

// A client that stops reading while task events keep coming: the publisher and a reading client
// go on undisturbed; the stalled client's queue is bounded (events are never dropped, so it is
// cut off with policy_error once the bound is passed).
TEST_F(StreamHubTest, AStalledSubscriberIsCutOffWithoutHoldingUpTheOthers) {
  StreamLimits limits;
  limits.max_queued_bytes = 2 << 20;
  Start(limits);
  auto stalled = Connect(/*small_buffers=*/true);
  auto reader = Connect();
  stalled->Ask({{"subscribe", {"tasks"}}});
  reader->Ask({{"subscribe", {"tasks"}}});
  // 64 events of 100 kB (6.4 MB, past the 2 MB bound plus what the kernel buffers hold), each
  // published once the reader got the one before last.
  constexpr int kEvents = 64;
  for (int i = 0; i < kEvents; ++i) {
    hub_->PublishEvent(Event(i, 100000));
    if (i >= 1) {
      const auto m = reader->Read();
      ASSERT_TRUE(m) << "event " << i - 1;
      ASSERT_EQ(m->text().value("seq", -1), i - 1);
    }
  }
  const auto last = reader->Read();
  ASSERT_TRUE(last);
  EXPECT_EQ(last->text().value("seq", -1), kEvents - 1);
  ASSERT_TRUE(Eventually([&] { return hub_->stats().closed_slow == 1; })) << "the stalled client was not cut off";
  EXPECT_EQ(hub_->stats().clients, 1u);
  // The stalled client reads what reached it: a gapless prefix, then the close.
  int seq = 0;
  while (auto m = stalled->Read()) {
    if (m->text().value("type", "") != "task") continue;
    EXPECT_EQ(m->text().value("seq", -1), seq++) << "an event was dropped, not the client";
  }
  EXPECT_LT(seq, kEvents);
  EXPECT_EQ(stalled->error(), websocket::error::closed) << stalled->error().message();
  EXPECT_EQ(stalled->close_code(), websocket::close_code::policy_error);
}

// Clouds to a client that does not read: at most max_queued_clouds wait, the oldest are dropped
// (and counted), the client stays connected and, when it reads again, the last cloud it gets is
// the newest; a reading client gets every frame.
TEST_F(StreamHubTest, AStalledCloudSubscriberGetsFewerButTheNewestClouds) {
  StreamLimits limits;
  limits.max_cloud_hz = 1e9;  // no rate gate in the way: the queue policy alone decides
  Start(limits);
  auto stalled = Connect(/*small_buffers=*/true);
  auto reader = Connect();
  const json cloud = {{"subscribe", {"cloud", "tasks"}}, {"cloud_hz", 1e9}};
  stalled->Ask(cloud);
  reader->Ask(cloud);
  EXPECT_EQ(hub_->WantedCloudHz(), 1e9);
  constexpr int kFrames = 60;
  const auto frame = [](int i) {  // 50 000 points, ~450 kB, its index as its time
    std::vector<CloudPointRgb> points(50000, CloudPointRgb{0.1f * i, 0, 0, 1, 2, 3});
    return std::make_shared<const std::string>(EncodeCloudFrame(points, i));
  };
  const auto time_of = [](const Client::Message& m) {
    double t = -1;
    if (m.binary && m.data.size() >= 16 && m.data.compare(0, 4, "YBC1") == 0) std::memcpy(&t, m.data.data() + 8, 8);
    return t;
  };
  for (int i = 0; i < kFrames; ++i) {
    hub_->PublishCloud(frame(i));
    const auto m = reader->Read();  // the reader keeps up: it gets each one
    ASSERT_TRUE(m);
    ASSERT_EQ(time_of(*m), i);
  }
  hub_->PublishEvent(Event(-1));  // the end marker, behind every queued cloud
  EXPECT_GE(hub_->stats().dropped_clouds, 1u);
  EXPECT_EQ(hub_->stats().closed_slow, 0u);
  EXPECT_EQ(hub_->stats().clients, 2u) << "a slow cloud reader is not cut off";
  int received = 0;
  double newest = -1;
  for (;;) {
    const auto m = stalled->Read();
    ASSERT_TRUE(m) << "the stalled client lost its stream";
    if (!m->binary) break;  // the end marker
    EXPECT_GT(time_of(*m), newest) << "clouds out of order";
    newest = time_of(*m);
    ++received;
  }
  EXPECT_LT(received, kFrames);
  EXPECT_EQ(newest, kFrames - 1) << "the newest cloud was dropped";
}

}  // namespace
}  // namespace youbot::server
