#include "youbot/server/api/router.hpp"

#include <stdexcept>

#include <gtest/gtest.h>

#include "youbot/server/api/auth.hpp"

namespace youbot::server {
namespace {

Router MakeRouter() {
  Router router;
  router.Add(http::verb::get, "/api/v1/state", Access::kViewer, [](const ApiRequest&) { return ApiResponse{}; });
  router.Add(http::verb::post, "/api/v1/tasks/{id}/cancel", Access::kOperator, [](const ApiRequest& r) {
    ApiResponse out;
    out.body = {{"id", r.path_params.at("id")}};
    return out;
  });
  router.Add(http::verb::get, "/api/v1/boom", Access::kOpen,
             [](const ApiRequest&) -> ApiResponse { throw std::logic_error("bug"); });
  return router;
}

TEST(Router, AnswersMethodNotAllowedWhenOnlyVerbDiffers) {
  EXPECT_EQ(MakeRouter().Dispatch({http::verb::delete_, "/api/v1/state", {}, {}, "", Role::kOperator}).status,
            http::status::method_not_allowed);
}

TEST(Router, AnswersNotFoundForAnUnknownPath) {
  EXPECT_EQ(MakeRouter().Dispatch({http::verb::get, "/api/v1/nope", {}, {}, "", Role::kOperator}).status,
            http::status::not_found);
}

TEST(Router, CapturesPathParameters) {
  const ApiResponse r = MakeRouter().Dispatch({http::verb::post, "/api/v1/tasks/42/cancel", {}, {}, "", Role::kOperator});
  EXPECT_EQ(r.status, http::status::ok);
  EXPECT_EQ(r.body["id"], "42");
}

TEST(Router, EnforcesRoles) {
  const Router router = MakeRouter();
  EXPECT_EQ(router.Dispatch({http::verb::get, "/api/v1/state", {}, {}, "", Role::kNone}).status,
            http::status::unauthorized);
  EXPECT_EQ(router.Dispatch({http::verb::get, "/api/v1/state", {}, {}, "", Role::kViewer}).status, http::status::ok);
  EXPECT_EQ(router.Dispatch({http::verb::post, "/api/v1/tasks/1/cancel", {}, {}, "", Role::kViewer}).status,
            http::status::forbidden);
}

TEST(Router, TurnsAHandlerExceptionInto500) {
  const ApiResponse r = MakeRouter().Dispatch({http::verb::get, "/api/v1/boom", {}, {}, "", Role::kNone});
  EXPECT_EQ(r.status, http::status::internal_server_error);
  EXPECT_EQ(r.body["error"]["code"], "internal");
}

TEST(Auth, TellsRolesApartAndThrottlesRepeatedFailures) {
  Auth auth("operator-token", "viewer-token");
  EXPECT_EQ(auth.Authenticate("operator-token"), Role::kOperator);
  EXPECT_EQ(auth.Authenticate("viewer-token"), Role::kViewer);
  EXPECT_EQ(auth.Authenticate("operator-tokex"), Role::kNone);
  EXPECT_EQ(auth.Authenticate(""), Role::kNone);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < Auth::kMaxFailures; ++i) auth.RecordFailure("10.0.0.1", t0);
  EXPECT_TRUE(auth.IsThrottled("10.0.0.1", t0 + std::chrono::seconds(1)));
  EXPECT_FALSE(auth.IsThrottled("10.0.0.2", t0 + std::chrono::seconds(1)));
  EXPECT_FALSE(auth.IsThrottled("10.0.0.1", t0 + Auth::kWindow + std::chrono::seconds(1)));
}

TEST(ConstantTimeEquals, ComparesWholeStrings) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abcd"));
}

}  // namespace
}  // namespace youbot::server
