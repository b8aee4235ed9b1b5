// libFuzzer target: perception::ParsePcd (engine/src/perception/pcd_format.cpp), the PCD reader
// of youbot-grasp, on arbitrary bytes. It must parse or refuse (kInvalidArgument with a
// condition), never crash or allocate far beyond the input; a parsed cloud is consistent.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "youbot/perception/cloud/pcd_format.hpp"

namespace {

void Check(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "ParsePcd: %s\n", what);
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using youbot::perception::ParsePcd;
  const auto r = ParsePcd(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!r) {
    Check(r.error().code == youbot::core::ErrorCode::kInvalidArgument, "error code");
    Check(!r.error().message.empty() && !r.error().condition.empty(), "error message");
    return 0;
  }
  const auto n = static_cast<std::size_t>(r->cloud.size());
  Check(n <= r->declared_points, "more points than POINTS");
  Check(r->cloud.view.size() == n, "one view index per point");
  Check(r->cloud.viewpoints.size() == 1, "one viewpoint");
  Check(r->cloud.rgb.size() == (r->has_rgb ? n : 0), "one colour per point");
  Check(r->cloud.points.allFinite(), "finite points");
  for (std::uint32_t c : r->cloud.rgb) Check(c <= 0xFFFFFF, "colour is 0xRRGGBB");
  return 0;
}
