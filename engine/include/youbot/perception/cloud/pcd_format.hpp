#pragma once
#include <cstddef>
#include <string_view>

#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/perception/cloud/point_cloud.hpp"

namespace youbot::perception {

/// Bounds of ParsePcd(). A file past one is refused before anything is allocated for it.
struct PcdLimits {
  std::size_t max_points = 20'000'000;  ///< POINTS (= WIDTH × HEIGHT); an Xtion frame is 307 200
  std::size_t max_fields = 256;         ///< entries of FIELDS
  std::size_t max_count = 4096;         ///< COUNT of one field (FPFH 33, VFH 308, SHOT 352)
  std::size_t max_point_bytes = 65536;  ///< bytes of one point (Σ SIZE × COUNT)
};

/// A point cloud read from a PCD file.
struct PcdCloud {
  PointCloud cloud;      ///< the finite points (NaN/inf ones, e.g. of organised clouds, dropped);
                         ///< view all 0, viewpoints = {the VIEWPOINT's origin} (0 without one);
                         ///< rgb: one 0xRRGGBB per point when has_rgb, else empty
  bool has_rgb = false;  ///< the file has an `rgb` or `rgba` field (packed, 4 bytes)
  /// A VIEWPOINT other than the identity (origin 0, quaternion 1 0 0 0).
  bool has_viewpoint = false;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< VIEWPOINT's (w x y z)
  std::size_t declared_points = 0;  ///< POINTS of the header, the dropped non-finite ones included
};

/// Parses the bytes of a PCD file (PCL's format v0.7, or 0.6 / .7 / .6 headers) without PCL: the
/// header is validated completely before any data is read, so no input can make it read out of
/// bounds or allocate more than a small multiple of its own size.
/// Header: `#` comment lines, then VERSION, FIELDS, SIZE, TYPE, COUNT (optional: all 1), WIDTH,
/// HEIGHT, VIEWPOINT (optional: 7 finite numbers), POINTS, in any order after FIELDS, each once;
/// DATA (ascii | binary | binary_compressed) last. SIZE/TYPE/COUNT have one entry per field;
/// TYPE is I or U (SIZE 1, 2, 4, 8) or F (4, 8); fields x, y, z are required, F, COUNT 1; an
/// `rgb`/`rgba` field is 4 bytes, COUNT 1; other fields are skipped; `_` (padding) may repeat,
/// other names may not. POINTS = WIDTH × HEIGHT ≤ limits.max_points.
/// Data: ascii — one point per line, exactly Σ COUNT numbers each, within range of their type;
/// binary — exactly POINTS × point size bytes, little-endian; binary_compressed — PCL's LZF
/// block (compressed and uncompressed sizes, then the fields one after another), decompressed
/// with bounds checks to exactly POINTS × point size bytes.
/// @returns the cloud, or kInvalidArgument with a message naming the line, field or byte count
///          at fault and `condition` one of "pcd_header", "pcd_limits", "pcd_data".
core::Expected<PcdCloud> ParsePcd(std::string_view bytes, const PcdLimits& limits = {});

}  // namespace youbot::perception
