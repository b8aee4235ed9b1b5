// The server through real sockets: the start line, auth, the error shape, limits, shutdown.
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <boost/asio/buffers_iterator.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <gtest/gtest.h>

#include "support/server_process.hpp"
#include "youbot/engine/kinematics/youbot_kinematics.hpp"

namespace youbot::server {
namespace {

using test::Request;

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    data_dir_ = new std::string(test::MakeTempDir("youbot-http"));
    server_ = new test::ServerProcess();
    ASSERT_TRUE(server_->Start({"--data-dir", *data_dir_, "--viewer-token", "viewer-secret-1"}))
        << server_->start_line();
  }
  static void TearDownTestSuite() {
    delete server_;
    std::filesystem::remove_all(*data_dir_);
    delete data_dir_;
  }
  static int port() { return server_->port(); }
  static const std::string& token() { return server_->token(); }
  static test::ServerProcess* server_;
  static std::string* data_dir_;
};
test::ServerProcess* ServerTest::server_ = nullptr;
std::string* ServerTest::data_dir_ = nullptr;

void ExpectErrorShape(const test::HttpReply& r, unsigned status, const std::string& code) {
  EXPECT_EQ(r.status, status) << r.body;
  const nlohmann::json j = r.json();
  ASSERT_TRUE(j.is_object()) << r.body;
  ASSERT_TRUE(j.contains("error")) << r.body;
  EXPECT_EQ(j["error"]["code"], code) << r.body;
  EXPECT_TRUE(j["error"]["message"].is_string());
  EXPECT_TRUE(j["error"]["details"].is_object());
}

TEST_F(ServerTest, PrintsTheStartLineWithAGeneratedTokenStoredPrivately) {
  EXPECT_EQ(server_->start_line().rfind("listening on http://127.0.0.1:", 0), 0u);
  EXPECT_EQ(token().size(), 64u);
  const std::string path = *data_dir_ + "/token";
  std::ifstream in(path);
  std::string stored;
  std::getline(in, stored);
  EXPECT_EQ(stored, token());
  struct stat st;
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600);
}

TEST_F(ServerTest, HealthIsOpenWithoutAToken) {
  const auto r = Request(port(), "GET", "/api/v1/health");
  EXPECT_EQ(r.status, 200u);
  EXPECT_EQ(r.json()["status"], "ok");
  EXPECT_EQ(r.json()["backend"], "sim");
  EXPECT_TRUE(r.json()["version"].is_string());
}

TEST_F(ServerTest, RefusesMissingAndWrongTokensWith401) {
  const std::string body = R"({"joints":[1,1,-1,1,1]})";
  ExpectErrorShape(Request(port(), "POST", "/api/v1/kinematics/fk", body), 401, "unauthorized");
  ExpectErrorShape(Request(port(), "POST", "/api/v1/kinematics/fk", body, "not-the-token"), 401, "unauthorized");
  EXPECT_EQ(Request(port(), "POST", "/api/v1/kinematics/fk?token=" + token(), body).status, 200u);
  EXPECT_EQ(Request(port(), "POST", "/api/v1/kinematics/fk", body, "viewer-secret-1").status, 200u);
}

TEST_F(ServerTest, ForwardKinematicsMatchesTheEngine) {
  const engine::ArmModel model = engine::MakeYoubotArmModel();
  core::ArmVector q;
  q << 1.2, 0.8, -1.9, 2.1, 2.9;
  const core::Pose2d base{0.5, -1.0, 0.7};
  const nlohmann::json body = {{"joints", {q[0], q[1], q[2], q[3], q[4]}},
                               {"base", {{"x", base.x}, {"y", base.y}, {"yaw", base.yaw}}}};
  const auto r = Request(port(), "POST", "/api/v1/kinematics/fk", body.dump(), token());
  ASSERT_EQ(r.status, 200u) << r.body;
  const Eigen::Isometry3d X = engine::CalcTcpPose(model, base, q);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.json()["tcp"]["position"][i].get<double>(), X.translation()[i], 1e-12);
  EXPECT_TRUE(r.json()["within_limits"].get<bool>());
}

TEST_F(ServerTest, InverseKinematicsReachesThePoseAndOptimisesRho2) {
  const nlohmann::json body = {{"pose", {{"position", {1.0, 0.5, 0.05}}, {"rpy", {0, M_PI, 0.3}}}}};
  const auto r = Request(port(), "POST", "/api/v1/kinematics/ik", body.dump(), token());
  ASSERT_EQ(r.status, 200u) << r.body;
  const auto j = r.json();
  EXPECT_TRUE(j["rho2_optimised"].get<bool>());
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(j["tcp"]["position"][i].get<double>(), body["pose"]["position"][i].get<double>(), 1e-9);
  }
  // The joints it returns put the TCP there (checked through the FK endpoint).
  const nlohmann::json fk = {{"joints", j["joints"]}, {"base", j["base"]}};
  const auto f = Request(port(), "POST", "/api/v1/kinematics/fk", fk.dump(), token());
  EXPECT_NEAR(f.json()["tcp"]["position"][2].get<double>(), 0.05, 1e-9);
}

TEST_F(ServerTest, UnreachablePosesAre422NamingTheCondition) {
  nlohmann::json body = {{"pose", {{"position", {1.0, 0.0, 0.95}}, {"rpy", {0, M_PI, 0}}}}};
  auto r = Request(port(), "POST", "/api/v1/kinematics/ik", body.dump(), token());
  ExpectErrorShape(r, 422, "unreachable");
  EXPECT_EQ(r.json()["error"]["details"]["condition"], "dexterous_workspace");
  body["redundancy"] = {{"rho2", 0.6}};
  body["pose"]["position"] = {1.0, 0.0, 0.1};
  r = Request(port(), "POST", "/api/v1/kinematics/ik", body.dump(), token());
  ExpectErrorShape(r, 422, "unreachable");
  EXPECT_EQ(r.json()["error"]["details"]["condition"], "rho2_range");
  body["redundancy"] = {{"rho2", 0.2}, {"rho1", 3.05}};
  r = Request(port(), "POST", "/api/v1/kinematics/ik", body.dump(), token());
  ExpectErrorShape(r, 422, "joint_limit");
}

TEST_F(ServerTest, BadBodiesGetTheErrorShapeNeverACrash) {
  const std::string fk = "/api/v1/kinematics/fk";
  ExpectErrorShape(Request(port(), "POST", fk, "{\"joints\": [1,2", token()), 400, "invalid_json");
  ExpectErrorShape(Request(port(), "POST", fk, std::string(2000, '['), token()), 400, "invalid_json");
  ExpectErrorShape(Request(port(), "POST", fk, "{\"joints\": \"\xff\xfe\"}", token()), 400, "invalid_json");
  ExpectErrorShape(Request(port(), "POST", fk, "[1,2,3]", token()), 422, "invalid_request");
  auto r = Request(port(), "POST", fk, R"({"joints":[1,2,3]})", token());
  ExpectErrorShape(r, 422, "invalid_request");
  EXPECT_EQ(r.json()["error"]["details"]["field"], "joints");
  // 1e400 overflows a double: the parser refuses the number, like any malformed JSON.
  ExpectErrorShape(Request(port(), "POST", fk, R"({"joints":[1,2,3,4,1e400]})", token()), 400, "invalid_json");
  r = Request(port(), "POST", fk, R"({"joints":[1,2,3,4,"5"]})", token());
  ExpectErrorShape(r, 422, "invalid_request");
  EXPECT_EQ(r.json()["error"]["details"]["field"], "joints[4]");
  r = Request(port(), "POST", fk, R"({"joints":[1,2,3,4,5],"jionts":1})", token());
  ExpectErrorShape(r, 422, "invalid_request");
  EXPECT_EQ(r.json()["error"]["details"]["field"], "jionts");
  ExpectErrorShape(Request(port(), "GET", "/api/v1/nothing-here", "", token()), 404, "not_found");
  ExpectErrorShape(Request(port(), "GET", fk, "", token()), 405, "method_not_allowed");
  // The server still answers after all that.
  EXPECT_EQ(Request(port(), "GET", "/api/v1/health").status, 200u);
}

TEST_F(ServerTest, OversizedBodiesAndHeadersAreRefusedWith413And431) {
  ExpectErrorShape(Request(port(), "POST", "/api/v1/kinematics/fk", std::string(2 << 20, ' '), token()), 413,
                   "payload_too_large");
  const auto r = Request(port(), "GET", "/api/v1/health", "", "", {{"X-Filler", std::string(40000, 'a')}});
  ExpectErrorShape(r, 431, "header_too_large");
}

TEST_F(ServerTest, ForeignBrowserOriginsAreRefused) {
  const auto r = Request(port(), "POST", "/api/v1/kinematics/fk", R"({"joints":[1,1,-1,1,1]})", token(),
                         {{"Origin", "http://evil.example"}});
  ExpectErrorShape(r, 403, "origin_not_allowed");
  const auto same = Request(port(), "POST", "/api/v1/kinematics/fk", R"({"joints":[1,1,-1,1,1]})", token(),
                            {{"Origin", "http://127.0.0.1:" + std::to_string(port())}});
  EXPECT_EQ(same.status, 200u);
}

// A browser's WebSocket cannot carry headers: the dashboard offers its token as the subprotocol
// "bearer.TOKEN" beside "youbot.v1" (so that no URL with a token reaches a console), and gets
// "youbot.v1" back, never the token; a wrong one is 401 before the handshake.
TEST_F(ServerTest, TheStreamTakesItsTokenFromASubprotocolAndEchoesOnlyYoubotV1) {
  auto upgrade = [&](const std::string& protocols) {  // the response's header only
    boost::asio::io_context ioc;
    boost::asio::ip::tcp::socket socket(ioc);
    socket.connect({boost::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port())});
    boost::asio::write(socket, boost::asio::buffer(
                                   "GET /api/v1/stream HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port()) +
                                   "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                                   "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
                                   "Sec-WebSocket-Protocol: " + protocols + "\r\n\r\n"));
    boost::asio::streambuf buf;
    boost::system::error_code ec;
    boost::asio::read_until(socket, buf, "\r\n\r\n", ec);
    return std::string(boost::asio::buffers_begin(buf.data()), boost::asio::buffers_end(buf.data()));
  };
  const std::string ok = upgrade("youbot.v1, bearer." + token());
  EXPECT_NE(ok.find("101"), std::string::npos) << ok.substr(0, 200);
  EXPECT_NE(ok.find("Sec-WebSocket-Protocol: youbot.v1"), std::string::npos) << ok.substr(0, 300);
  EXPECT_EQ(ok.find(token()), std::string::npos) << "the token came back";
  const std::string wrong = upgrade("youbot.v1, bearer.not-the-token");
  EXPECT_NE(wrong.find("401"), std::string::npos) << wrong.substr(0, 200);
}

TEST_F(ServerTest, MalformedHttpIsAnsweredAndClosed) {
  const std::string reply = test::RawExchange(port(), "THIS IS NOT HTTP\r\n\r\n");
  EXPECT_NE(reply.find("400"), std::string::npos) << reply;
  EXPECT_EQ(Request(port(), "GET", "/api/v1/health").status, 200u);
}

TEST(ServerLifecycle, ReusesItsStoredTokenAndStopsCleanlyOnSigterm) {
  const std::string dir = test::MakeTempDir("youbot-life");
  std::string first;
  {
    test::ServerProcess s;
    ASSERT_TRUE(s.Start({"--data-dir", dir}));
    first = s.token();
    EXPECT_EQ(s.Stop(SIGTERM), 0);
  }
  test::ServerProcess s;
  ASSERT_TRUE(s.Start({"--data-dir", dir}));
  EXPECT_EQ(s.token(), first);  // a bookmarked start URL keeps working
  EXPECT_EQ(s.Stop(SIGINT), 0);
  std::filesystem::remove_all(dir);
}

TEST(ServerLifecycle, BadUsageExitsWithStatus2) {
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"--speed", "fast"}, {"--backend", "gazebo"}, {"--bogus", "1"}, {"--run-task", "green"}}) {
    test::ServerProcess s;
    EXPECT_FALSE(s.Start(args));
    EXPECT_EQ(s.Stop(SIGTERM), 2) << args[0];
  }
}

TEST(ServerLifecycle, RefusesTheRealRobotWithoutAnOperatorToken) {
  test::ServerProcess s;
  EXPECT_FALSE(s.Start({"--backend", "ros", "--data-dir", test::MakeTempDir("youbot-ros")}));
  EXPECT_EQ(s.Stop(SIGTERM), 2);
}

}  // namespace
}  // namespace youbot::server
