#include "youbot/perception/cloud/pcd_format.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

// Written from the format's description (pointclouds.org, "The PCD file format") rather than
// wrapping pcl::PCDReader: PCL 1.13's reader trusts the header (an empty file, random bytes, a
// truncated binary block or an absurd POINTS crash it or make it allocate gigabytes), and PCL
// logs and returns where we want typed errors (style: wrap, never copy, its failures).

namespace youbot::perception {
namespace {

static_assert(sizeof(std::size_t) >= 8, "byte counts below are computed in 64 bits");

constexpr const char* kHeader = "pcd_header";
constexpr const char* kLimits = "pcd_limits";
constexpr const char* kData = "pcd_data";

tl::unexpected<core::Error> Fail(const char* condition, const std::string& message) {
  return core::MakeError(core::ErrorCode::kInvalidArgument, "PCD " + message, condition);
}

enum class Encoding { kAscii, kBinary, kBinaryCompressed };

struct Field {
  std::string name;
  char type = 0;           // 'F', 'I' or 'U'
  std::size_t size = 0;    // bytes of one element
  std::size_t count = 1;   // elements
  std::size_t offset = 0;  // bytes before it in a binary point
  std::size_t bytes() const { return size * count; }
};

struct Header {
  std::vector<Field> fields;
  std::size_t point_bytes = 0;  // Σ size × count
  std::size_t points = 0;
  Encoding encoding = Encoding::kAscii;
  std::array<double, 7> viewpoint = {0, 0, 0, 1, 0, 0, 0};  // tx ty tz qw qx qy qz
  std::size_t data_offset = 0;                              // first byte after the DATA line
  int x = -1, y = -1, z = -1, rgb = -1;                     // field indices
};

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// The next whitespace-separated token of `line` from *pos; empty at the end.
std::string_view NextToken(std::string_view line, std::size_t* pos) {
  while (*pos < line.size() && IsSpace(line[*pos])) ++*pos;
  const std::size_t start = *pos;
  while (*pos < line.size() && !IsSpace(line[*pos])) ++*pos;
  return line.substr(start, *pos - start);
}

std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  for (std::string_view t = NextToken(line, &pos); !t.empty(); t = NextToken(line, &pos)) {
    out.push_back(t);
  }
  return out;
}

// The line starting at *pos (without its '\n'); *pos moves past the '\n', or to the end.
std::string_view NextLine(std::string_view bytes, std::size_t* pos) {
  const std::size_t start = *pos;
  const std::size_t end = bytes.find('\n', start);
  if (end == std::string_view::npos) {
    *pos = bytes.size();
    return bytes.substr(start);
  }
  *pos = end + 1;
  return bytes.substr(start, end - start);
}

// Printable excerpt of untrusted text for a message: at most 40 characters, others as '?'.
std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (std::size_t i = 0; i < s.size() && i < 40; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out.push_back(c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?');
  }
  if (s.size() > 40) out += "...";
  return out + "\"";
}

bool ParseUnsigned(std::string_view t, std::uint64_t* out) {
  const char* end = t.data() + t.size();
  const auto r = std::from_chars(t.data(), end, *out);
  return !t.empty() && r.ec == std::errc() && r.ptr == end;
}

template <typename T>  // float or double; "nan", "inf" and a leading '+' accepted, as PCL writes
bool ParseFloat(std::string_view t, T* out) {
  if (t.size() > 1 && t[0] == '+' && t[1] != '-') t.remove_prefix(1);
  const char* end = t.data() + t.size();
  const auto r = std::from_chars(t.data(), end, *out);
  return !t.empty() && r.ec == std::errc() && r.ptr == end;
}

bool ParseSigned(std::string_view t, std::int64_t* out) {
  if (t.size() > 1 && t[0] == '+' && t[1] != '-') t.remove_prefix(1);
  const char* end = t.data() + t.size();
  const auto r = std::from_chars(t.data(), end, *out);
  return !t.empty() && r.ec == std::errc() && r.ptr == end;
}

// One ascii element of a field; `value` gets the number, `bits` its 32-bit packing (rgb).
bool ParseElement(std::string_view t, const Field& f, double* value, std::uint32_t* bits) {
  if (f.type == 'F') {
    if (f.size == 4) {
      float v;
      if (!ParseFloat(t, &v)) return false;
      std::memcpy(bits, &v, 4);
      *value = v;
    } else {
      double v;
      if (!ParseFloat(t, &v)) return false;
      *value = v;
      *bits = 0;
    }
    return true;
  }
  const int bit_width = static_cast<int>(8 * f.size);
  if (f.type == 'U') {
    std::uint64_t v;
    if (!ParseUnsigned(t, &v)) return false;
    if (bit_width < 64 && v >> bit_width != 0) return false;
    *value = static_cast<double>(v);
    *bits = static_cast<std::uint32_t>(v);
    return true;
  }
  std::int64_t v;
  if (!ParseSigned(t, &v)) return false;
  if (bit_width < 64) {
    const std::int64_t lim = std::int64_t{1} << (bit_width - 1);
    if (v < -lim || v >= lim) return false;
  }
  *value = static_cast<double>(v);
  *bits = static_cast<std::uint32_t>(v);
  return true;
}

// A binary element: F as a number, 4-byte packed fields (rgb) as bits. Little-endian, as written.
double ReadFloat(const std::uint8_t* p, std::size_t size) {
  if (size == 4) {
    float v;
    std::memcpy(&v, p, 4);
    return v;
  }
  double v;
  std::memcpy(&v, p, 8);
  return v;
}

std::uint32_t ReadBits(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

// liblzf's lzf_decompress (as PCL uses it) with every read and write bounds-checked.
// @returns the number of bytes written, or 0 on malformed input or an output too small.
std::size_t LzfDecompress(const std::uint8_t* in, std::size_t in_len, std::uint8_t* out,
                          std::size_t out_len) {
  std::size_t ip = 0, op = 0;
  while (ip < in_len) {
    const std::size_t ctrl = in[ip++];
    if (ctrl < 32) {  // a literal run of ctrl + 1 bytes
      const std::size_t len = ctrl + 1;
      if (len > in_len - ip || len > out_len - op) return 0;
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {  // a back reference: len + 2 bytes from `distance` back (may overlap)
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_len) return 0;
        len += in[ip++];
      }
      if (ip >= in_len) return 0;
      const std::size_t distance = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (distance > op || len > out_len - op) return 0;
      for (std::size_t k = 0; k < len; ++k, ++op) out[op] = out[op - distance];
    }
  }
  return op;
}

std::uint32_t ReadU32(std::string_view bytes, std::size_t at) {
  std::uint32_t v;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

core::Expected<Header> ParseHeader(std::string_view bytes, const PcdLimits& limits) {
  Header h;
  bool have_version = false, have_fields = false, have_size = false, have_type = false,
       have_count = false, have_width = false, have_height = false, have_viewpoint = false,
       have_points = false, have_data = false;
  std::uint64_t width = 0, height = 0, points = 0;
  std::size_t pos = 0;
  int line_no = 0;
  while (!have_data && pos < bytes.size()) {
    const std::string_view line = NextLine(bytes, &pos);
    ++line_no;
    const std::vector<std::string_view> t = Tokens(line);
    if (t.empty() || t[0][0] == '#') continue;
    const std::string where = "header line " + std::to_string(line_no) + " (" +
                              std::string(t[0].substr(0, 16)) + ")";  // printed for known keys only
    auto once = [&](bool* seen) {
      const bool first = !*seen;
      *seen = true;
      return first;
    };
    auto one_number = [&](std::uint64_t* out) -> core::Expected<void> {
      if (t.size() != 2 || !ParseUnsigned(t[1], out)) {
        return Fail(kHeader, where + ": expected one non-negative integer");
      }
      return {};
    };
    // SIZE, TYPE, COUNT: one entry per field, after FIELDS.
    auto per_field = [&]() -> core::Expected<void> {
      if (!have_fields) return Fail(kHeader, where + ": before FIELDS");
      if (t.size() - 1 != h.fields.size()) {
        return Fail(kHeader, where + ": " + std::to_string(t.size() - 1) + " entries for " +
                                 std::to_string(h.fields.size()) + " fields");
      }
      return {};
    };
    const std::string_view key = t[0];
    if (key == "VERSION") {
      if (!once(&have_version)) return Fail(kHeader, where + ": given twice");
      if (t.size() != 2 || !(t[1] == "0.7" || t[1] == ".7" || t[1] == "0.6" || t[1] == ".6")) {
        return Fail(kHeader, where + ": unsupported version (0.7 or 0.6)");
      }
    } else if (key == "FIELDS") {
      if (!once(&have_fields)) return Fail(kHeader, where + ": given twice");
      if (t.size() < 2) return Fail(kHeader, where + ": no field names");
      if (t.size() - 1 > limits.max_fields) {
        return Fail(kLimits, where + ": " + std::to_string(t.size() - 1) + " fields > " +
                                 std::to_string(limits.max_fields));
      }
      for (std::size_t i = 1; i < t.size(); ++i) {
        for (const Field& f : h.fields) {
          if (f.name == t[i] && f.name != "_") {
            return Fail(kHeader, where + ": field " + Quote(t[i]) + " given twice");
          }
        }
        h.fields.push_back(Field{std::string(t[i])});
      }
    } else if (key == "SIZE") {
      if (!once(&have_size)) return Fail(kHeader, where + ": given twice");
      if (auto ok = per_field(); !ok) return tl::unexpected(ok.error());
      for (std::size_t i = 1; i < t.size(); ++i) {
        std::uint64_t s = 0;
        if (!ParseUnsigned(t[i], &s) || !(s == 1 || s == 2 || s == 4 || s == 8)) {
          return Fail(kHeader, where + ": size " + Quote(t[i]) + " is not 1, 2, 4 or 8");
        }
        h.fields[i - 1].size = s;
      }
    } else if (key == "TYPE") {
      if (!once(&have_type)) return Fail(kHeader, where + ": given twice");
      if (auto ok = per_field(); !ok) return tl::unexpected(ok.error());
      for (std::size_t i = 1; i < t.size(); ++i) {
        if (!(t[i] == "F" || t[i] == "I" || t[i] == "U")) {
          return Fail(kHeader, where + ": type " + Quote(t[i]) + " is not F, I or U");
        }
        h.fields[i - 1].type = t[i][0];
      }
    } else if (key == "COUNT") {
      if (!once(&have_count)) return Fail(kHeader, where + ": given twice");
      if (auto ok = per_field(); !ok) return tl::unexpected(ok.error());
      for (std::size_t i = 1; i < t.size(); ++i) {
        std::uint64_t c = 0;
        if (!ParseUnsigned(t[i], &c) || c == 0) {
          return Fail(kHeader, where + ": count " + Quote(t[i]) + " is not a positive integer");
        }
        if (c > limits.max_count) {
          return Fail(kLimits, where + ": count " + std::to_string(c) + " > " +
                                   std::to_string(limits.max_count));
        }
        h.fields[i - 1].count = c;
      }
    } else if (key == "WIDTH") {
      if (!once(&have_width)) return Fail(kHeader, where + ": given twice");
      if (auto ok = one_number(&width); !ok) return tl::unexpected(ok.error());
    } else if (key == "HEIGHT") {
      if (!once(&have_height)) return Fail(kHeader, where + ": given twice");
      if (auto ok = one_number(&height); !ok) return tl::unexpected(ok.error());
    } else if (key == "POINTS") {
      if (!once(&have_points)) return Fail(kHeader, where + ": given twice");
      if (auto ok = one_number(&points); !ok) return tl::unexpected(ok.error());
    } else if (key == "VIEWPOINT") {
      if (!once(&have_viewpoint)) return Fail(kHeader, where + ": given twice");
      if (t.size() != 8)
        return Fail(kHeader, where + ": expected 7 numbers (tx ty tz qw qx qy qz)");
      for (int i = 0; i < 7; ++i) {
        double v;
        if (!ParseFloat(t[i + 1], &v) || !std::isfinite(v)) {
          return Fail(kHeader, where + ": " + Quote(t[i + 1]) + " is not a finite number");
        }
        h.viewpoint[i] = v;
      }
    } else if (key == "DATA") {
      have_data = true;
      if (t.size() != 2)
        return Fail(kHeader, where + ": expected ascii, binary or binary_compressed");
      if (t[1] == "ascii") {
        h.encoding = Encoding::kAscii;
      } else if (t[1] == "binary") {
        h.encoding = Encoding::kBinary;
      } else if (t[1] == "binary_compressed") {
        h.encoding = Encoding::kBinaryCompressed;
      } else {
        return Fail(kHeader,
                    where + ": " + Quote(t[1]) + " is not ascii, binary or binary_compressed");
      }
      h.data_offset = pos;
    } else {
      return Fail(kHeader,
                  "line " + std::to_string(line_no) + ": unknown header entry " + Quote(key));
    }
  }
  if (bytes.empty()) return Fail(kHeader, "file is empty");
  const std::pair<bool, const char*> required[] = {
      {have_version, "VERSION"}, {have_fields, "FIELDS"}, {have_size, "SIZE"},
      {have_type, "TYPE"},       {have_width, "WIDTH"},   {have_height, "HEIGHT"},
      {have_points, "POINTS"},   {have_data, "DATA"}};
  for (const auto& [present, name] : required) {
    if (!present) return Fail(kHeader, std::string("header has no ") + name + " line");
  }

  // The fields: known types and sizes, x y z as F, rgb packed in 4 bytes.
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    Field& f = h.fields[i];
    if (f.type == 'F' && f.size != 4 && f.size != 8) {
      return Fail(kHeader, "field " + Quote(f.name) + ": type F needs size 4 or 8");
    }
    f.offset = h.point_bytes;
    h.point_bytes += f.bytes();
    const int index = static_cast<int>(i);
    if (f.name == "x") h.x = index;
    if (f.name == "y") h.y = index;
    if (f.name == "z") h.z = index;
    if (f.name == "rgb" || (f.name == "rgba" && h.rgb < 0)) h.rgb = index;
  }
  if (h.point_bytes > limits.max_point_bytes) {
    return Fail(kLimits, "point size " + std::to_string(h.point_bytes) + " bytes > " +
                             std::to_string(limits.max_point_bytes));
  }
  if (h.x < 0 || h.y < 0 || h.z < 0) return Fail(kHeader, "no x, y and z fields");
  for (int i : {h.x, h.y, h.z}) {
    const Field& f = h.fields[i];
    if (f.type != 'F' || f.count != 1) {
      return Fail(kHeader, "field " + f.name + " must be TYPE F with COUNT 1");
    }
  }
  if (h.rgb >= 0 && (h.fields[h.rgb].size != 4 || h.fields[h.rgb].count != 1)) {
    return Fail(kHeader, "field " + h.fields[h.rgb].name + " must be SIZE 4 with COUNT 1");
  }

  // The point count.
  if (width > limits.max_points || height > limits.max_points || points > limits.max_points) {
    return Fail(kLimits, "WIDTH " + std::to_string(width) + " × HEIGHT " + std::to_string(height) +
                             ", POINTS " + std::to_string(points) + ": more than " +
                             std::to_string(limits.max_points) + " points");
  }
  if ((height != 0 && width > std::numeric_limits<std::uint64_t>::max() / height) ||
      width * height != points) {
    return Fail(kHeader, "POINTS " + std::to_string(points) + " != WIDTH " + std::to_string(width) +
                             " × HEIGHT " + std::to_string(height));
  }
  h.points = points;
  return h;
}

// Where field f of every point sits in a binary block: base + i · stride.
struct Column {
  const std::uint8_t* base;
  std::size_t stride;
};

}  // namespace

core::Expected<PcdCloud> ParsePcd(std::string_view bytes, const PcdLimits& limits) {
  core::Expected<Header> parsed = ParseHeader(bytes, limits);
  if (!parsed) return tl::unexpected(parsed.error());
  const Header& h = *parsed;
  const bool rgb = h.rgb >= 0;

  std::vector<double> xyz;          // 3 per finite point
  std::vector<std::uint32_t> rgbs;  // 1 per finite point, when rgb
  auto keep = [&](double x, double y, double z, std::uint32_t c) {
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) return;
    xyz.insert(xyz.end(), {x, y, z});
    if (rgb) rgbs.push_back(c & 0xFFFFFF);
  };

  const std::string_view data = bytes.substr(h.data_offset);
  if (h.encoding == Encoding::kAscii) {
    std::size_t elements = 0;
    for (const Field& f : h.fields) elements += f.count;
    std::size_t pos = 0, point = 0, line_no = 0;
    std::vector<double> values(h.fields.size());
    std::vector<std::uint32_t> bits(h.fields.size());
    while (pos < data.size()) {
      const std::string_view line = NextLine(data, &pos);
      ++line_no;
      std::size_t at = 0;
      if (NextToken(line, &at).empty()) continue;  // a blank line
      if (point == h.points) {
        return Fail(kData, "ascii data line " + std::to_string(line_no) + ": more than POINTS " +
                               std::to_string(h.points) + " points");
      }
      at = 0;
      for (std::size_t fi = 0; fi < h.fields.size(); ++fi) {
        const Field& f = h.fields[fi];
        for (std::size_t c = 0; c < f.count; ++c) {
          const std::string_view token = NextToken(line, &at);
          if (token.empty()) {
            return Fail(kData, "ascii data line " + std::to_string(line_no) + ": fewer than " +
                                   std::to_string(elements) + " numbers");
          }
          double v = 0;
          std::uint32_t b = 0;
          std::uint64_t packed = 0;
          // PCL writes a TYPE F rgb field as its uint32 packing in ascii (packed floats are
          // NaN or tiny); older writers print the float: an integer token is the packing.
          const bool rgb_as_integer = static_cast<int>(fi) == h.rgb && f.type == 'F' &&
                                      ParseUnsigned(token, &packed) && packed <= 0xFFFFFFFFu;
          if (rgb_as_integer) {
            b = static_cast<std::uint32_t>(packed);
          } else if (!ParseElement(token, f, &v, &b)) {
            return Fail(kData, "ascii data line " + std::to_string(line_no) + ": " + Quote(token) +
                                   " is not a number of type " + f.type + std::to_string(f.size) +
                                   " (field " + f.name + ")");
          }
          if (c == 0) {
            values[fi] = v;
            bits[fi] = b;
          }
        }
      }
      if (!NextToken(line, &at).empty()) {
        return Fail(kData, "ascii data line " + std::to_string(line_no) + ": more than " +
                               std::to_string(elements) + " numbers");
      }
      keep(values[h.x], values[h.y], values[h.z], rgb ? bits[h.rgb] : 0);
      ++point;
    }
    if (point != h.points) {
      return Fail(kData, "ascii data has " + std::to_string(point) + " points, POINTS says " +
                             std::to_string(h.points));
    }
  } else {
    if (h.points != 0 && h.point_bytes > std::numeric_limits<std::size_t>::max() / h.points) {
      return Fail(kLimits, "POINTS × point size overflows");  // only with limits raised absurdly
    }
    const std::size_t expected = h.points * h.point_bytes;
    const auto* raw = reinterpret_cast<const std::uint8_t*>(data.data());
    std::vector<std::uint8_t> unpacked;
    std::vector<Column> columns(h.fields.size());
    if (h.encoding == Encoding::kBinary) {
      if (data.size() != expected) {
        return Fail(kData, "binary data is " + std::to_string(data.size()) + " bytes, POINTS " +
                               std::to_string(h.points) + " × " + std::to_string(h.point_bytes) +
                               " bytes per point = " + std::to_string(expected));
      }
      for (std::size_t i = 0; i < h.fields.size(); ++i) {
        columns[i] = Column{raw + h.fields[i].offset, h.point_bytes};
      }
    } else {
      if (data.size() < 8) {
        return Fail(kData, "binary_compressed data is " + std::to_string(data.size()) +
                               " bytes, less than its 8-byte size header");
      }
      const std::size_t compressed = ReadU32(data, 0), uncompressed = ReadU32(data, 4);
      if (compressed > data.size() - 8) {
        return Fail(kData, "binary_compressed block of " + std::to_string(compressed) +
                               " bytes, but only " + std::to_string(data.size() - 8) + " follow");
      }
      if (uncompressed != expected) {
        return Fail(kData, "binary_compressed: uncompressed size " + std::to_string(uncompressed) +
                               " != POINTS " + std::to_string(h.points) + " × " +
                               std::to_string(h.point_bytes) + " bytes per point");
      }
      // LZF turns at most 3 bytes into 264: a larger claim is a lie; never allocate for it.
      if (uncompressed > 88 * compressed) {
        return Fail(kData, "binary_compressed: " + std::to_string(compressed) +
                               " bytes cannot hold " + std::to_string(uncompressed));
      }
      unpacked.resize(uncompressed);
      if (uncompressed > 0 &&
          LzfDecompress(raw + 8, compressed, unpacked.data(), unpacked.size()) != uncompressed) {
        return Fail(kData, "binary_compressed: corrupt LZF data");
      }
      // Decompressed, the fields come one after another: all x, then all y, …
      for (std::size_t i = 0; i < h.fields.size(); ++i) {
        columns[i] = Column{unpacked.data() + h.points * h.fields[i].offset, h.fields[i].bytes()};
      }
    }
    const std::size_t float_size[3] = {h.fields[h.x].size, h.fields[h.y].size, h.fields[h.z].size};
    xyz.reserve(3 * h.points);
    if (rgb) rgbs.reserve(h.points);
    for (std::size_t i = 0; i < h.points; ++i) {
      const double x = ReadFloat(columns[h.x].base + i * columns[h.x].stride, float_size[0]);
      const double y = ReadFloat(columns[h.y].base + i * columns[h.y].stride, float_size[1]);
      const double z = ReadFloat(columns[h.z].base + i * columns[h.z].stride, float_size[2]);
      keep(x, y, z, rgb ? ReadBits(columns[h.rgb].base + i * columns[h.rgb].stride) : 0);
    }
  }

  PcdCloud out;
  const std::size_t n = xyz.size() / 3;
  out.cloud.points =
      Eigen::Map<const Eigen::Matrix3Xd>(xyz.data(), 3, static_cast<Eigen::Index>(n));
  out.cloud.view.assign(n, 0);
  out.cloud.viewpoints = {Eigen::Vector3d(h.viewpoint[0], h.viewpoint[1], h.viewpoint[2])};
  out.cloud.rgb = std::move(rgbs);
  out.has_rgb = rgb;
  out.orientation =
      Eigen::Quaterniond(h.viewpoint[3], h.viewpoint[4], h.viewpoint[5], h.viewpoint[6]);
  out.has_viewpoint =
      out.cloud.viewpoints[0].norm() > 0 || !out.orientation.toRotationMatrix().isIdentity();
  out.declared_points = h.points;
  return out;
}

}  // namespace youbot::perception
