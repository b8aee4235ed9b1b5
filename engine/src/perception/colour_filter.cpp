#include "youbot/perception/cloud/colour_filter.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace youbot::perception {
namespace {

bool InRange(double x, const Eigen::Vector2d& r) { return x >= r[0] && x <= r[1]; }

bool Passes(const cv::Vec3f& hls, const ColourFilter& f) {
  // OpenCV HLS on float data: H in [0, 360), L and S in [0, 1].
  return HueInRange(hls[0], f.hue) && InRange(hls[1], f.lightness) && InRange(hls[2], f.saturation);
}

cv::Mat ToHls(const std::vector<std::uint8_t>& rgb, int width, int height) {
  cv::Mat rgb8(height, width, CV_8UC3, const_cast<std::uint8_t*>(rgb.data()));
  cv::Mat rgbf, hls;
  rgb8.convertTo(rgbf, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(rgbf, hls, cv::COLOR_RGB2HLS);
  return hls;
}

}  // namespace

bool HueInRange(double h, const Eigen::Vector2d& hue) {
  if (hue[0] <= hue[1]) return h >= hue[0] && h <= hue[1];
  return h >= hue[0] || h <= hue[1];  // wraps through 0°
}

core::Expected<void> ValidateColourFilter(const ColourFilter& f) {
  if (!f.hue.allFinite() || !f.saturation.allFinite() || !f.lightness.allFinite()) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "colour filter bound is not finite");
  }
  if (f.hue.minCoeff() < 0 || f.hue.maxCoeff() > 360) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "hue bounds must be within [0, 360] deg");
  }
  for (const auto& [name, r] : {std::pair<const char*, Eigen::Vector2d>{"saturation", f.saturation},
                                {"lightness", f.lightness}}) {
    if (r[0] < 0 || r[1] > 1 || r[0] > r[1]) {
      return core::MakeError(core::ErrorCode::kInvalidArgument,
                             std::string(name) + " bounds must satisfy 0 <= lo <= hi <= 1");
    }
  }
  return {};
}

std::map<std::string, ColourFilter> MakeDefaultColourFilters() {
  auto make = [](double lo, double hi) {
    ColourFilter f;
    f.hue = {lo, hi};
    f.saturation = {0.35, 1.0};
    f.lightness = {0.12, 0.85};
    return f;
  };
  return {{"red", make(340, 20)},   {"orange", make(20, 40)}, {"yellow", make(45, 70)},
          {"green", make(90, 160)}, {"blue", make(200, 260)}};
}

std::vector<std::uint8_t> CalcColourMask(const std::vector<std::uint8_t>& rgb, int width,
                                         int height, const ColourFilter& filter) {
  YOUBOT_THROW_UNLESS(width > 0 && height > 0 &&
                      rgb.size() == 3 * static_cast<std::size_t>(width) * height);
  const cv::Mat hls = ToHls(rgb, width, height);
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(width) * height, 0);
  for (int v = 0; v < height; ++v) {
    const cv::Vec3f* row = hls.ptr<cv::Vec3f>(v);
    for (int u = 0; u < width; ++u) {
      mask[static_cast<std::size_t>(v) * width + u] = Passes(row[u], filter) ? 1 : 0;
    }
  }
  return mask;
}

bool PassesColourFilter(std::uint8_t r, std::uint8_t g, std::uint8_t b,
                        const ColourFilter& filter) {
  const std::vector<std::uint8_t> px = {r, g, b};
  return CalcColourMask(px, 1, 1, filter)[0] != 0;
}

core::Expected<ColourFilter> FitColourFilter(const std::vector<std::uint8_t>& rgb,
                                             double hue_margin, double margin) {
  const int n = static_cast<int>(rgb.size() / 3);
  if (n == 0 || rgb.size() % 3 != 0) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "no colour samples");
  }
  const cv::Mat hls = ToHls(rgb, n, 1);
  const cv::Vec3f* px = hls.ptr<cv::Vec3f>(0);
  double sx = 0, sy = 0;
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  for (int i = 0; i < n; ++i) {
    sx += std::cos(px[i][0] * kDeg);
    sy += std::sin(px[i][0] * kDeg);
  }
  const double mean = std::atan2(sy, sx) / kDeg;
  double spread = 0;
  Eigen::Vector2d l(1, 0), s(1, 0);
  for (int i = 0; i < n; ++i) {
    double d = std::fmod(px[i][0] - mean + 540.0, 360.0) - 180.0;
    spread = std::max(spread, std::abs(d));
    l = Eigen::Vector2d(std::min<double>(l[0], px[i][1]), std::max<double>(l[1], px[i][1]));
    s = Eigen::Vector2d(std::min<double>(s[0], px[i][2]), std::max<double>(s[1], px[i][2]));
  }
  ColourFilter f;
  const double half = std::min(180.0, spread + hue_margin);
  if (half >= 180.0) {
    f.hue = {0, 360};
  } else {
    f.hue = {std::fmod(mean - half + 720.0, 360.0), std::fmod(mean + half + 720.0, 360.0)};
  }
  f.lightness = {std::max(0.0, l[0] - margin), std::min(1.0, l[1] + margin)};
  f.saturation = {std::max(0.0, s[0] - margin), std::min(1.0, s[1] + margin)};
  return f;
}

}  // namespace youbot::perception
