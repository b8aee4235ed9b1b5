#include "youbot/perception/cloud/pcd_format.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace youbot::perception {
namespace {

constexpr const char* kXyzRgbHeader =
    "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\n"
    "TYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n";

struct Point {
  float x, y, z;
  std::uint32_t rgb;
};
const Point kPoints[3] = {
    {1.0f, 2.0f, 3.0f, 0x112233}, {-0.5f, 0.25f, 0.125f, 0xff0000}, {0.0f, 0.0f, -1.5f, 0x00ff80}};

std::string Bytes(const void* p, std::size_t n) {
  return std::string(static_cast<const char*>(p), n);
}

std::string AsciiPcd() {
  return std::string(kXyzRgbHeader) +
         "DATA ascii\n1 2 3 1122867\n-0.5 0.25 0.125 16711680\n0 0 -1.5 65408\n";
}

std::string BinaryPcd() {
  std::string out = std::string(kXyzRgbHeader) + "DATA binary\n";
  for (const Point& p : kPoints) out += Bytes(&p, sizeof p);
  return out;
}

void ExpectThePoints(const PcdCloud& c) {
  ASSERT_EQ(c.cloud.size(), 3);
  ASSERT_TRUE(c.has_rgb);
  ASSERT_EQ(c.cloud.rgb.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(c.cloud.points(0, i), kPoints[i].x) << i;
    EXPECT_EQ(c.cloud.points(1, i), kPoints[i].y) << i;
    EXPECT_EQ(c.cloud.points(2, i), kPoints[i].z) << i;
    EXPECT_EQ(c.cloud.rgb[i], kPoints[i].rgb) << i;
  }
  EXPECT_EQ(c.cloud.view, std::vector<int>(3, 0));
  ASSERT_EQ(c.cloud.viewpoints.size(), 1u);
  EXPECT_FALSE(c.has_viewpoint);
  EXPECT_EQ(c.declared_points, 3u);
}

TEST(ParsePcd, ReadsAsciiAndBinaryAlike) {
  const auto ascii = ParsePcd(AsciiPcd());
  ASSERT_TRUE(ascii) << ascii.error().message;
  ExpectThePoints(*ascii);
  const auto binary = ParsePcd(BinaryPcd());
  ASSERT_TRUE(binary) << binary.error().message;
  ExpectThePoints(*binary);
}

TEST(ParsePcd, ReadsBinaryCompressed) {
  // PCL's layout: the fields one after another (all x, all y, ...); here every x is 1.0f so that
  // the LZF block has a back reference as well as literal runs.
  const float x = 1.0f, y[4] = {0, 1, 2, 3}, z[4] = {0.5f, 0.25f, -0.25f, 4};
  const std::uint32_t rgb[4] = {0x010203, 0x0a0b0c, 0xffffff, 0};
  const std::string rest = Bytes(y, 16) + Bytes(z, 16) + Bytes(rgb, 16);
  std::string lzf = "\x03" + Bytes(&x, 4);  // a literal run of 4 bytes: x[0]
  lzf += std::string("\xe0\x03\x03", 3);    // back reference: 7 + 3 + 2 = 12 bytes from 4 back
  lzf += "\x1f" + rest.substr(0, 32);       // literal runs of 32 and 16 bytes
  lzf += "\x0f" + rest.substr(32);
  const std::string head =
      "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 4\n"
      "HEIGHT 1\nPOINTS 4\nDATA binary_compressed\n";
  auto pcd = [&](std::uint32_t compressed, std::uint32_t uncompressed, const std::string& data) {
    return head + Bytes(&compressed, 4) + Bytes(&uncompressed, 4) + data;
  };
  const auto c = ParsePcd(pcd(static_cast<std::uint32_t>(lzf.size()), 64, lzf));
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c->cloud.size(), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(c->cloud.points(0, i), 1.0) << i;
    EXPECT_EQ(c->cloud.points(1, i), y[i]) << i;
    EXPECT_EQ(c->cloud.points(2, i), z[i]) << i;
    EXPECT_EQ(c->cloud.rgb[i], rgb[i]) << i;
  }
  const std::uint32_t n = static_cast<std::uint32_t>(lzf.size());
  std::string far = lzf;
  far[6] = '\x09';  // the back reference reaches 10 bytes back, before the first byte
  for (const auto& [bytes, what] : std::vector<std::pair<std::string, const char*>>{
           {pcd(n, 64, far), "reference before the start"},
           {pcd(n, 63, lzf), "uncompressed size != POINTS x point size"},
           {pcd(n + 1, 64, lzf), "block longer than the file"},
           {pcd(n - 1, 64, lzf.substr(0, n - 1)), "block cut short"},
           {pcd(1, 64, "\x01"), "64 bytes claimed from 1"},
           {head + "\x05", "no size header"}}) {
    const auto e = ParsePcd(bytes);
    ASSERT_FALSE(e) << what;
    EXPECT_EQ(e.error().code, core::ErrorCode::kInvalidArgument) << what;
    EXPECT_EQ(e.error().condition, "pcd_data") << what;
  }
}

TEST(ParsePcd, DropsNonFinitePointsAndSkipsOtherFields) {
  // An organised 2 × 2 cloud as PCL writes one: a NaN point, a descriptor, padding, float rgb.
  float packed;
  const std::uint32_t bits = 0x112233;
  std::memcpy(&packed, &bits, 4);
  char rgb_text[32];
  std::snprintf(rgb_text, sizeof rgb_text, "%.9g", packed);
  const std::string pcd =
      std::string(
          "VERSION .7\nFIELDS x y z desc _ rgb\nSIZE 8 4 4 2 1 4\nTYPE F F F I U F\n"
          "COUNT 1 1 1 3 2 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0.1 0 0.5 1 0 0 0\n"
          "POINTS 4\nDATA ascii\n") +
      "1 2 3 -32768 5 32767 0 255 " + rgb_text + "\n" +
      "nan nan nan 0 0 0 0 0 0\n\n" +  // a blank line is not a point
      "4 5 6 0 0 0 0 0 " + rgb_text + "\n" + "+7 -8 9e-1 1 2 3 4 5 " + rgb_text + "\n";
  const auto c = ParsePcd(pcd);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->declared_points, 4u);
  ASSERT_EQ(c->cloud.size(), 3);
  EXPECT_EQ(c->cloud.points(0, 2), 7.0);
  EXPECT_EQ(c->cloud.points(1, 2), -8.0);
  EXPECT_FLOAT_EQ(static_cast<float>(c->cloud.points(2, 2)), 0.9f);
  EXPECT_EQ(c->cloud.rgb, std::vector<std::uint32_t>(3, 0x112233));
  EXPECT_TRUE(c->has_viewpoint);
  EXPECT_EQ(c->cloud.viewpoints.at(0), Eigen::Vector3d(0.1, 0, 0.5));
}

// PCL writes a TYPE F rgb field in ascii as its uint32 packing; alpha (rgba) is dropped.
TEST(ParsePcd, ReadsAnAsciiFloatRgbWrittenAsItsInteger) {
  const auto c = ParsePcd(
      "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\n"
      "HEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 1122867\n1 2 3 4278190335\n");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->cloud.rgb, (std::vector<std::uint32_t>{0x112233, 0x0000ff}));
}

TEST(ParsePcd, AcceptsAnEmptyCloudAndAnXyzCloud) {
  const auto empty = ParsePcd(
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA "
      "binary\n");
  ASSERT_TRUE(empty) << empty.error().message;
  EXPECT_TRUE(empty->cloud.empty());
  EXPECT_FALSE(empty->has_rgb);
  const auto xyz = ParsePcd(
      "VERSION 0.7\r\nFIELDS x y z\r\nSIZE 4 4 4\r\nTYPE F F F\r\nCOUNT 1 1 1\r\nWIDTH 1\r\n"
      "HEIGHT 1\r\nPOINTS 1\r\nDATA ascii\r\n1 2 3\r\n");
  ASSERT_TRUE(xyz) << xyz.error().message;
  EXPECT_EQ(xyz->cloud.size(), 1);
  EXPECT_TRUE(xyz->cloud.rgb.empty());
}

TEST(ParsePcd, RefusesMalformedFilesNamingTheProblem) {
  const std::string v = "VERSION 0.7\n";
  const std::string xyz = v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  const std::string one = "WIDTH 1\nHEIGHT 1\nPOINTS 1\n";
  struct Case {
    std::string bytes;
    const char* condition;
    const char* what;
  };
  const std::vector<Case> cases = {
      {"", "pcd_header", "empty"},
      {"\n\n# only comments\n", "pcd_header", "no header lines"},
      {xyz + one, "pcd_header", "no DATA"},
      {xyz + one + "DATA ascii", "pcd_data", "DATA without data (1 point declared)"},
      {"\x89PNG\r\n\x1a\n", "pcd_header", "another format"},
      {"VERSION 0.8\n", "pcd_header", "unknown version"},
      {v + "FIELDS x y z\nFIELDS x y z\n", "pcd_header", "FIELDS twice"},
      {v + "FIELDS x y x\n", "pcd_header", "a field twice"},
      {v + "SIZE 4 4 4\n", "pcd_header", "SIZE before FIELDS"},
      {v + "FIELDS x y z\nSIZE 4 4\n", "pcd_header", "SIZE short"},
      {v + "FIELDS x y z\nSIZE 4 4 3\n", "pcd_header", "size 3"},
      {v + "FIELDS x y z\nTYPE F F D\n", "pcd_header", "type D"},
      {v + "FIELDS x y z\nCOUNT 1 1 0\n", "pcd_header", "count 0"},
      {v + "FIELDS x y z\nCOUNT 1 1 100000\n", "pcd_limits", "count 1e5"},
      {v + "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\n" + one + "DATA ascii\n1 2 3\n", "pcd_header",
       "F of 2 bytes"},
      {v + "FIELDS x y\nSIZE 4 4\nTYPE F F\n" + one + "DATA ascii\n1 2\n", "pcd_header", "no z"},
      {v + "FIELDS x y z\nSIZE 4 4 4\nTYPE F F U\n" + one + "DATA ascii\n1 2 3\n", "pcd_header",
       "z as U"},
      {v + "FIELDS x y z rgb\nSIZE 4 4 4 2\nTYPE F F F U\n" + one + "DATA ascii\n1 2 3 4\n",
       "pcd_header", "rgb of 2 bytes"},
      {xyz + "WIDTH -1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n", "pcd_header", "negative WIDTH"},
      {xyz + "WIDTH 1x\nHEIGHT 1\nPOINTS 1\nDATA ascii\n", "pcd_header", "WIDTH 1x"},
      {xyz + "WIDTH 2\nHEIGHT 1\nPOINTS 1\nDATA ascii\n", "pcd_header", "POINTS != W x H"},
      {xyz + "WIDTH 99999999999999999999\nHEIGHT 1\nPOINTS 1\nDATA ascii\n", "pcd_header",
       "WIDTH past 2^64"},
      {xyz + "WIDTH 30000000\nHEIGHT 1\nPOINTS 30000000\nDATA ascii\n", "pcd_limits", "3e7 points"},
      {xyz + one + "VIEWPOINT 0 0 0 1 0 0\nDATA ascii\n1 2 3\n", "pcd_header", "VIEWPOINT of 6"},
      {xyz + one + "VIEWPOINT 0 0 inf 1 0 0 0\nDATA ascii\n1 2 3\n", "pcd_header", "VIEWPOINT inf"},
      {xyz + one + "COLUMNS x\nDATA ascii\n1 2 3\n", "pcd_header", "unknown entry"},
      {xyz + one + "DATA text\n1 2 3\n", "pcd_header", "unknown DATA"},
      {xyz + one + "DATA ascii\n1 2\n", "pcd_data", "too few numbers"},
      {xyz + one + "DATA ascii\n1 2 3 4\n", "pcd_data", "too many numbers"},
      {xyz + one + "DATA ascii\n1 2 3\n4 5 6\n", "pcd_data", "too many points"},
      {xyz + one + "DATA ascii\n1 2 zz\n", "pcd_data", "not a number"},
      {xyz + one + "DATA ascii\n1 2 1e999\n", "pcd_data", "out of float range"},
      {v + "FIELDS x y z u\nSIZE 4 4 4 1\nTYPE F F F U\n" + one + "DATA ascii\n1 2 3 256\n",
       "pcd_data", "256 as U1"},
      {v + "FIELDS x y z i\nSIZE 4 4 4 1\nTYPE F F F I\n" + one + "DATA ascii\n1 2 3 -129\n",
       "pcd_data", "-129 as I1"},
      {xyz + one + "DATA binary\n" + std::string(11, '\0'), "pcd_data", "binary short"},
      {xyz + one + "DATA binary\n" + std::string(13, '\0'), "pcd_data", "binary long"},
  };
  for (const Case& c : cases) {
    const auto r = ParsePcd(c.bytes);
    ASSERT_FALSE(r) << c.what;
    EXPECT_EQ(r.error().code, core::ErrorCode::kInvalidArgument) << c.what;
    EXPECT_EQ(r.error().condition, c.condition) << c.what << ": " << r.error().message;
  }
}

// Seeded mutations of valid files (seed 42): each one parses or is refused; none crashes, and a
// parsed one is consistent. The fuzz target (tests/fuzz/fuzz_pcd.cpp) does this at length.
TEST(ParsePcd, MutatedFilesParseOrAreRefused) {
  std::mt19937 rng(42);
  const std::string valid[] = {AsciiPcd(), BinaryPcd()};
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bytes = valid[trial % 2];
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % bytes.size();
      switch (rng() % 3) {
        case 0:
          bytes[at] = static_cast<char>(rng());
          break;
        case 1:
          bytes.erase(at, 1 + rng() % 8);
          break;
        default:
          bytes.insert(at, 1, "0123456789 \n-.e"[rng() % 16]);
          break;
      }
      if (bytes.empty()) bytes = "x";
    }
    const auto r = ParsePcd(bytes);
    if (!r) continue;
    ASSERT_EQ(static_cast<std::size_t>(r->cloud.size()), r->cloud.view.size()) << trial;
    ASSERT_LE(static_cast<std::size_t>(r->cloud.size()), r->declared_points) << trial;
    ASSERT_TRUE(r->cloud.points.allFinite()) << trial;
    ASSERT_EQ(r->cloud.rgb.size(), r->has_rgb ? r->cloud.view.size() : 0u) << trial;
  }
}

}  // namespace
}  // namespace youbot::perception
