// libFuzzer target: hw::ParseScene (hw/src/scene/scene_json.cpp) on arbitrary bytes, the text a
// client sends with PUT /api/v1/sim/scene or passes to --scene. It must return a scene or an
// error: never crash, hang, abort, throw or exhaust memory (scripts/fuzz.sh, docs/fuzzing.md).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "youbot/hw/scene_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const youbot::core::Expected<youbot::core::Scene> scene = youbot::hw::ParseScene(text);
  if (!scene) {
    if (scene.error().code != youbot::core::ErrorCode::kInvalidArgument ||
        scene.error().message.empty()) {
      std::fprintf(stderr, "ParseScene: error without kInvalidArgument or message\n");
      std::abort();
    }
  }
  return 0;
}
