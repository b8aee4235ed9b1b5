// The WebSocket stream's client-message handler (HandleStreamMessage): any text → a reply that is
// one JSON object of type "subscribed" or "error", and a subscription only with "subscribed"; or a
// teleop command (an object) for the REST handler and no reply text.
// Invariant: the reply parses, nests at most kMaxJsonDepth + 1 levels, and a cloud rate stays in
// (0, max] or is 0.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "youbot/server/api/codec.hpp"
#include "youbot/server/net/stream_hub.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace youbot::server;
  const std::string text(reinterpret_cast<const char*>(data), size);
  StreamSubscription now;
  now.state = size % 2;
  now.cloud_hz = size % 3 ? 0 : 5;
  const StreamReply reply = HandleStreamMessage(text, now, 15);
  if (reply.teleop) {  // a drive command, passed on to the REST handler: an object, nothing else
    if (!reply.teleop->is_object() || !reply.text.empty() || reply.next) std::abort();
    return 0;
  }
  const nlohmann::json j = nlohmann::json::parse(reply.text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("type")) std::abort();
  if (codec::JsonDepth(reply.text) > codec::kMaxJsonDepth + 1) std::abort();
  const bool ack = j["type"] == "subscribed";
  if (ack != reply.next.has_value()) std::abort();
  if (!ack && j["type"] != "error") std::abort();
  if (reply.next) {
    const double hz = reply.next->cloud_hz;
    if (!(hz == 0 || (hz > 0 && hz <= 15)) || !std::isfinite(reply.next->cloud_hz_requested)) std::abort();
  }
  return 0;
}
