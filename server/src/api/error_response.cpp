#include "youbot/server/api/error_response.hpp"

namespace youbot::server {

http::status ToHttpStatus(core::ErrorCode code) {
  using core::ErrorCode;
  switch (code) {  // no default: -Werror=switch rejects an unmapped new code
    case ErrorCode::kInvalidArgument: return http::status::bad_request;            // 400
    case ErrorCode::kNotFound:        return http::status::not_found;              // 404
    case ErrorCode::kBusy:            return http::status::conflict;               // 409
    case ErrorCode::kUnreachable:
    case ErrorCode::kJointLimit:
    case ErrorCode::kNoGraspFound:
    case ErrorCode::kNoPathFound:     return http::status::unprocessable_entity;   // 422
    case ErrorCode::kHardwareFault:   return http::status::service_unavailable;    // 503
    case ErrorCode::kInternal:        return http::status::internal_server_error;  // 500
    // A task's failures reach a client in the task object, not as a response; as one:
    case ErrorCode::kObjectNotFound:
    case ErrorCode::kReleaseSurfaceNotFound:
    case ErrorCode::kGraspFailed:     return http::status::unprocessable_entity;   // 422
    case ErrorCode::kCancelled:
    case ErrorCode::kEStop:           return http::status::conflict;               // 409
  }
  return http::status::internal_server_error;
}

ApiResponse ErrorResponse(const core::Error& error) {
  nlohmann::json details = nlohmann::json::object();
  if (!error.condition.empty()) details["condition"] = error.condition;
  return ErrorResponse(ToHttpStatus(error.code), std::string(core::to_string(error.code)),
                       error.message, std::move(details));
}

ApiResponse ErrorResponse(http::status status, const std::string& code, const std::string& message,
                          nlohmann::json details) {
  ApiResponse response;
  response.status = status;
  response.body = {{"error", {{"code", code}, {"message", message}, {"details", std::move(details)}}}};
  return response;
}

}  // namespace youbot::server
