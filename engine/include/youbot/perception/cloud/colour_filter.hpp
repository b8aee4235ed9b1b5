#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "youbot/core/error.hpp"

namespace youbot::perception {

/// A named colour filter in HSL, as in the contracts (`/api/v1/colours/{name}`): hue in degrees
/// 0–360, where lo > hi wraps through 0 (red = [340, 20]); saturation and lightness 0–1. Bounds
/// are inclusive.
struct ColourFilter {
  Eigen::Vector2d hue = {0, 360};        ///< [deg]
  Eigen::Vector2d saturation = {0, 1};
  Eigen::Vector2d lightness = {0, 1};
};

/// @returns kInvalidArgument for a non-finite bound, hue outside [0, 360], or saturation /
///          lightness outside [0, 1] or with lo > hi.
core::Expected<void> ValidateColourFilter(const ColourFilter& filter);

/// True when hue h [deg] lies in [lo, hi], or, for lo > hi, in [lo, 360) ∪ [0, hi].
bool HueInRange(double h, const Eigen::Vector2d& hue);

/// The filters every installation starts with: red, green, blue, yellow, orange (saturated
/// colours, lightness 0.12–0.85 so that shading does not push them out).
std::map<std::string, ColourFilter> MakeDefaultColourFilters();

/// Mask (row-major, 1 = passes) of an RGB8 image (3 bytes per pixel, width × height); the
/// HSL conversion is OpenCV's (cv::COLOR_RGB2HLS on float data, so hue keeps full precision).
std::vector<std::uint8_t> CalcColourMask(const std::vector<std::uint8_t>& rgb, int width,
                                         int height, const ColourFilter& filter);

/// The filter test for one colour (r, g, b in 0–255), with the same conversion as the mask.
bool PassesColourFilter(std::uint8_t r, std::uint8_t g, std::uint8_t b,
                        const ColourFilter& filter);

/// Fits a filter to sample colours (RGB8 triplets): hue range around their circular mean
/// covering all samples plus `hue_margin` [deg], saturation/lightness ranges widened by
/// `margin`. For POST /colours/{name}/sample. @returns kInvalidArgument with no samples.
core::Expected<ColourFilter> FitColourFilter(const std::vector<std::uint8_t>& rgb,
                                             double hue_margin = 8, double margin = 0.1);

}  // namespace youbot::perception
