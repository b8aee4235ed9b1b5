#include "youbot/server/api/colour_fit.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace youbot::server {

namespace {

cv::Mat Convert(const std::vector<std::uint8_t>& rgb, int width, int height, int code) {
  cv::Mat in(height, width, CV_8UC3, const_cast<std::uint8_t*>(rgb.data()));
  cv::Mat f, out;
  in.convertTo(f, CV_32FC3, 1.0 / 255.0);
  cv::cvtColor(f, out, code);
  return out;
}

// The q-quantile (0–1) of `values` (reordered).
double Quantile(std::vector<double>& values, double q) {
  const std::size_t k = std::min(values.size() - 1, static_cast<std::size_t>(std::floor(q * (values.size() - 1) + 0.5)));
  std::nth_element(values.begin(), values.begin() + static_cast<long>(k), values.end());
  return values[k];
}

double WrapDegrees(double d) {  // to (-180, 180]
  d = std::fmod(d + 180.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

}  // namespace

core::Expected<RegionFit> FitColourRegion(const std::vector<std::uint8_t>& rgb, int width, int height, int u, int v,
                                          double tolerance, long max_pixels) {
  if (width <= 0 || height <= 0 || rgb.size() != 3 * static_cast<std::size_t>(width) * height) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "the image is not width × height RGB8");
  }
  if (u < 0 || v < 0 || u >= width || v >= height) {
    return core::MakeError(core::ErrorCode::kInvalidArgument,
                           "pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") is outside the image");
  }
  if (!std::isfinite(tolerance) || tolerance < 1 || tolerance > 100) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "tolerance must be within [1, 100]");
  }
  const cv::Mat lab = Convert(rgb, width, height, cv::COLOR_RGB2Lab);  // L 0–100, a, b about ±100
  // The seed colour: the clicked pixel's (the median of its 3×3 neighbours if it is grey while
  // most of them are coloured: a click on a mixed pixel of an outline).
  constexpr double kColoured = 12;  // chroma [Lab units] above which the hue angle means something
  auto chroma_at = [&](int uu, int vv) {
    const cv::Vec3f& p = lab.at<cv::Vec3f>(vv, uu);
    return std::hypot(p[1], p[2]);
  };
  cv::Vec3f seed = lab.at<cv::Vec3f>(v, u);
  if (chroma_at(u, v) < kColoured) {
    std::array<std::vector<double>, 3> window;
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= width || vv >= height || chroma_at(uu, vv) < kColoured) continue;
        const cv::Vec3f& p = lab.at<cv::Vec3f>(vv, uu);
        for (int c = 0; c < 3; ++c) window[c].push_back(p[c]);
      }
    }
    if (window[0].size() >= 5) {
      seed = cv::Vec3f(static_cast<float>(Quantile(window[0], 0.5)), static_cast<float>(Quantile(window[1], 0.5)),
                       static_cast<float>(Quantile(window[2], 0.5)));
    }
  }
  // A coloured seed: same hue angle in the a-b plane (within `tolerance` degrees) and at least a
  // quarter of its chroma, whatever the lightness — an object's lit and shaded faces join, the grey
  // floor and its shadows do not. A grey seed: Lab distance, lightness counting half.
  const double seed_chroma = std::hypot(seed[1], seed[2]);
  const double seed_angle = std::atan2(seed[2], seed[1]) * 180.0 / 3.14159265358979323846;
  auto similar = [&](int uu, int vv) {
    const cv::Vec3f& p = lab.at<cv::Vec3f>(vv, uu);
    if (seed_chroma >= kColoured) {
      const double chroma = std::hypot(p[1], p[2]);
      if (chroma < std::max(kColoured * 0.5, seed_chroma / 4)) return false;
      const double angle = std::atan2(p[2], p[1]) * 180.0 / 3.14159265358979323846;
      return std::abs(WrapDegrees(angle - seed_angle)) <= tolerance;
    }
    const double dl = 0.5 * (p[0] - seed[0]), da = p[1] - seed[1], db = p[2] - seed[2];
    return dl * dl + da * da + db * db <= tolerance * tolerance;
  };

  RegionFit fit;
  fit.region.assign(static_cast<std::size_t>(width) * height, 0);
  std::deque<std::pair<int, int>> todo;
  // Start from the clicked pixel, or the nearest similar one of the window (a click on an edge).
  for (int r = 0; r <= 2 && todo.empty(); ++r) {
    for (int dv = -r; dv <= r && todo.empty(); ++dv) {
      for (int du = -r; du <= r; ++du) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= width || vv >= height || !similar(uu, vv)) continue;
        todo.emplace_back(uu, vv);
        fit.region[static_cast<std::size_t>(vv) * width + uu] = 1;
        break;
      }
    }
  }
  while (!todo.empty() && fit.region_pixels < max_pixels) {
    const auto [cu, cv_] = todo.front();
    todo.pop_front();
    ++fit.region_pixels;
    const int next[4][2] = {{cu + 1, cv_}, {cu - 1, cv_}, {cu, cv_ + 1}, {cu, cv_ - 1}};
    for (const auto& n : next) {
      if (n[0] < 0 || n[1] < 0 || n[0] >= width || n[1] >= height) continue;
      std::uint8_t& in = fit.region[static_cast<std::size_t>(n[1]) * width + n[0]];
      if (in || !similar(n[0], n[1])) continue;
      in = 1;
      todo.emplace_back(n[0], n[1]);
    }
  }
  for (const auto& [qu, qv] : todo) fit.region[static_cast<std::size_t>(qv) * width + qu] = 0;  // beyond the cap
  if (fit.region_pixels == 0) {
    return core::MakeError(core::ErrorCode::kInvalidArgument, "no pixel near the click is like its surroundings");
  }

  // Robust statistics of the region in HLS (the filters' space).
  const cv::Mat hls = Convert(rgb, width, height, cv::COLOR_RGB2HLS);  // H 0–360, L, S 0–1
  std::vector<double> hue, light, sat;
  double sx = 0, sy = 0;
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  for (int i = 0; i < width * height; ++i) {
    if (!fit.region[static_cast<std::size_t>(i)]) continue;
    const cv::Vec3f& p = hls.at<cv::Vec3f>(i / width, i % width);
    hue.push_back(p[0]);
    light.push_back(p[1]);
    sat.push_back(p[2]);
    sx += std::cos(p[0] * kDeg);
    sy += std::sin(p[0] * kDeg);
  }
  const double mean = std::atan2(sy, sx) / kDeg;
  std::vector<double> dev;
  dev.reserve(hue.size());
  for (const double h : hue) dev.push_back(WrapDegrees(h - mean));
  const double centre = mean + Quantile(dev, 0.5);  // the circular median, near enough
  for (std::size_t i = 0; i < hue.size(); ++i) dev[i] = WrapDegrees(hue[i] - centre);
  constexpr double kHueMargin = 6, kMargin = 0.06;
  const double lo = Quantile(dev, 0.05) - kHueMargin, hi = Quantile(dev, 0.95) + kHueMargin;
  if (hi - lo >= 360) {
    fit.filter.hue = {0, 360};
  } else {
    fit.filter.hue = {std::fmod(centre + lo + 720.0, 360.0), std::fmod(centre + hi + 720.0, 360.0)};
  }
  fit.filter.saturation = {std::max(0.0, Quantile(sat, 0.05) - kMargin), std::min(1.0, Quantile(sat, 0.95) + kMargin)};
  fit.filter.lightness = {std::max(0.0, Quantile(light, 0.05) - kMargin),
                          std::min(1.0, Quantile(light, 0.95) + kMargin)};

  const std::vector<std::uint8_t> mask = perception::CalcColourMask(rgb, width, height, fit.filter);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    fit.mask_pixels += mask[i];
    fit.region_matched += mask[i] && fit.region[i];
  }
  return fit;
}

}  // namespace youbot::server
