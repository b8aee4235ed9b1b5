#include "youbot/perception/cloud/colour_filter.hpp"

#include <gtest/gtest.h>

namespace youbot::perception {
namespace {

TEST(ColourFilter, RedHueRangeWrapsThroughZero) {
  const ColourFilter red = MakeDefaultColourFilters().at("red");
  ASSERT_GT(red.hue[0], red.hue[1]);  // lo > hi: wraps
  EXPECT_TRUE(PassesColourFilter(220, 30, 30, red));    // hue 0°
  EXPECT_TRUE(PassesColourFilter(220, 30, 80, red));    // hue ≈ 344°, below 360
  EXPECT_TRUE(PassesColourFilter(220, 70, 30, red));    // hue ≈ 13°, above 0
  EXPECT_FALSE(PassesColourFilter(30, 200, 30, red));   // green
  EXPECT_FALSE(PassesColourFilter(220, 160, 30, red));  // orange-yellow, hue ≈ 39°
  EXPECT_FALSE(PassesColourFilter(128, 120, 120, red)); // grey: unsaturated
  EXPECT_TRUE(HueInRange(359.5, {340, 20}));
  EXPECT_TRUE(HueInRange(0.0, {340, 20}));
  EXPECT_FALSE(HueInRange(180.0, {340, 20}));
  EXPECT_TRUE(HueInRange(180.0, {20, 340}));
}

TEST(ColourFilter, DarkerShadingOfTheSameColourStillPasses) {
  const ColourFilter green = MakeDefaultColourFilters().at("green");
  // #22aa44 lit fully and at the scene's ambient 0.35.
  EXPECT_TRUE(PassesColourFilter(0x22, 0xaa, 0x44, green));
  EXPECT_TRUE(PassesColourFilter(12, 60, 24, green));
}

TEST(CalcColourMask, MarksExactlyThePassingPixels) {
  const std::vector<std::uint8_t> rgb = {220, 30, 30, 30, 200, 30, 30, 30, 220, 220, 30, 80};
  const std::vector<std::uint8_t> mask = CalcColourMask(rgb, 2, 2, MakeDefaultColourFilters().at("red"));
  EXPECT_EQ(mask, (std::vector<std::uint8_t>{1, 0, 0, 1}));
}

TEST(ValidateColourFilter, RejectsOutOfRangeBounds) {
  ColourFilter f;
  f.hue = {-5, 20};
  EXPECT_EQ(ValidateColourFilter(f).error().code, core::ErrorCode::kInvalidArgument);
  f.hue = {0, 20};
  f.saturation = {0.8, 0.2};
  EXPECT_FALSE(ValidateColourFilter(f));
  f.saturation = {0.2, 0.8};
  EXPECT_TRUE(ValidateColourFilter(f));
}

TEST(FitColourFilter, CoversRedSamplesAcrossZeroHue) {
  const std::vector<std::uint8_t> samples = {220, 30, 40, 220, 40, 30, 200, 30, 35};
  const auto f = FitColourFilter(samples);
  ASSERT_TRUE(f);
  EXPECT_GT(f->hue[0], f->hue[1]);  // wrapped
  for (std::size_t i = 0; i < samples.size(); i += 3) {
    EXPECT_TRUE(PassesColourFilter(samples[i], samples[i + 1], samples[i + 2], *f));
  }
  EXPECT_FALSE(PassesColourFilter(30, 200, 30, *f));
  EXPECT_FALSE(FitColourFilter({}));
}

}  // namespace
}  // namespace youbot::perception
