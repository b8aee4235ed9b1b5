#pragma once
#include <cstdint>
#include <vector>

#include "youbot/core/error.hpp"
#include "youbot/perception/cloud/colour_filter.hpp"

namespace youbot::server {

/// A colour filter fitted from the region grown around a clicked pixel (POST
/// /colours/{name}/sample with "region": true), with what it would match, before anything is stored.
struct RegionFit {
  perception::ColourFilter filter;
  std::vector<std::uint8_t> region;  ///< row-major, 1 = in the grown region
  long region_pixels = 0;            ///< pixels of the region
  long region_matched = 0;           ///< region pixels the fitted filter passes
  long mask_pixels = 0;              ///< pixels of the whole image the fitted filter passes
};

/// Grows a 4-connected region from pixel (u, v) of an RGB8 image over pixels like the seed (the
/// clicked pixel's colour; the median of its coloured 3×3 neighbours if it is a grey outline pixel
/// among them). For a coloured seed (CIE Lab chroma ≥ 12) "like" is the same hue angle in the a-b
/// plane within `tolerance` degrees and at least a quarter of the seed's chroma, whatever the
/// lightness: an object's lit and shaded faces join, the grey floor and its shadows do not. For a
/// grey seed it is a Lab distance within `tolerance`, lightness counting half. At most
/// `max_pixels`. The filter is fitted to the region with robust statistics: the hue range spans
/// the 5th–95th percentile of the hue deviations from the region's circular median, saturation and
/// lightness their 5th–95th percentiles, each widened by a margin (6°, 0.06): edge pixels mixed
/// with the floor do not stretch it.
/// @param tolerance hue angle [deg] or Lab distance (1–100; 20 is a good start)
/// @returns kInvalidArgument for a pixel outside the image, a bad tolerance or an image of the
///          wrong size.
core::Expected<RegionFit> FitColourRegion(const std::vector<std::uint8_t>& rgb, int width, int height, int u,
                                          int v, double tolerance, long max_pixels = 200000);

}  // namespace youbot::server
