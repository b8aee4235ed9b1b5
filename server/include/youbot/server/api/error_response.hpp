#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "youbot/core/error.hpp"
#include "youbot/server/api/router.hpp"

namespace youbot::server {

/// HTTP status of an engine/hardware error code (one switch, no default).
http::status ToHttpStatus(core::ErrorCode code);

/// `{"error":{"code","message","details"}}` (api/openapi.yaml#/components/schemas/Error) for an
/// engine error; details.condition carries Error::condition when set.
ApiResponse ErrorResponse(const core::Error& error);

/// The same shape for the server's own codes: invalid_json (400), invalid_request (422,
/// details.field), unauthorized (401), forbidden (403), not_found (404), method_not_allowed
/// (405), conflict codes (409), payload_too_large (413), too_many_requests (429), ...
ApiResponse ErrorResponse(http::status status, const std::string& code, const std::string& message,
                          nlohmann::json details = nlohmann::json::object());

}  // namespace youbot::server
