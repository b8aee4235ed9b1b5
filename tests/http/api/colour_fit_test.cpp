// The colour fit from a clicked pixel (FitColourRegion) on synthetic camera images, and the
// registry's undo of the last change (ColourRegistry::Undo) against a real SQLite store.
#include "youbot/server/api/colour_fit.hpp"

#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "support/server_process.hpp"
#include "youbot/server/api/colour_registry.hpp"

namespace youbot::server {
namespace {

struct Image {
  int width = 320, height = 240;
  std::vector<std::uint8_t> rgb;
  std::vector<std::uint8_t> object;  // 1 = a pixel of the cube
};

// A grey floor with noise and a darker shadow, and a 10 × 11 px green cube whose top is lit and
// whose sides are in shade (as the simulated camera sees the demo's 3 cm cube 1 m ahead), with
// mixed pixels along its outline.
Image MakeCubeScene(std::uint32_t seed) {
  Image im;
  im.rgb.resize(3 * im.width * im.height);
  im.object.assign(im.width * im.height, 0);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 3);
  auto put = [&](int u, int v, double r, double g, double b) {
    const std::size_t i = 3 * (static_cast<std::size_t>(v) * im.width + u);
    const double n = noise(rng);
    im.rgb[i] = static_cast<std::uint8_t>(std::clamp(r + n, 0.0, 255.0));
    im.rgb[i + 1] = static_cast<std::uint8_t>(std::clamp(g + n, 0.0, 255.0));
    im.rgb[i + 2] = static_cast<std::uint8_t>(std::clamp(b + n, 0.0, 255.0));
  };
  for (int v = 0; v < im.height; ++v) {
    for (int u = 0; u < im.width; ++u) {
      const bool shadow = u >= 160 && u < 176 && v >= 106 && v < 116;
      const double k = shadow ? 0.55 : 1.0;
      put(u, v, 140 * k, 140 * k, 133 * k);
    }
  }
  for (int v = 95; v < 106; ++v) {
    for (int u = 155; u < 165; ++u) {
      im.object[static_cast<std::size_t>(v) * im.width + u] = 1;
      if (v < 99) put(u, v, 34 * 1.6, 170 * 1.6 > 255 ? 255 : 170 * 1.6, 68 * 1.6);  // lit top
      else if (u < 160) put(u, v, 34 * 0.55, 170 * 0.55, 68 * 0.55);             // shaded side
      else put(u, v, 34 * 0.35, 170 * 0.35, 68 * 0.35);                          // darker side
    }
  }
  for (int u = 155; u < 165; ++u) put(u, 106, (34 * 0.4 + 140 * 0.55) / 2, (170 * 0.4 + 140 * 0.55) / 2, (68 * 0.4 + 133 * 0.55) / 2);
  return im;
}

TEST(FitColourRegion, ACubeOfTenPixelsGivesAMaskOfItAndLittleElse) {
  for (std::uint32_t seed = 42; seed < 47; ++seed) {
    const Image im = MakeCubeScene(seed);
    for (const auto& [u, v] : {std::pair{160, 100}, std::pair{157, 96}, std::pair{164, 105}}) {  // middle, top, a corner
      const auto fit = FitColourRegion(im.rgb, im.width, im.height, u, v, 20);
      ASSERT_TRUE(fit) << fit.error().message;
      const auto mask = perception::CalcColourMask(im.rgb, im.width, im.height, fit->filter);
      long cube = 0, hit = 0, leak = 0;
      for (std::size_t i = 0; i < mask.size(); ++i) {
        cube += im.object[i];
        hit += mask[i] && im.object[i];
        leak += mask[i] && !im.object[i];
      }
      EXPECT_GE(double(hit) / cube, 0.8) << "seed " << seed << " click (" << u << ", " << v << ")";
      EXPECT_LT(double(leak) / (mask.size() - cube), 0.01) << "seed " << seed << " click (" << u << ", " << v << ")";
      EXPECT_EQ(fit->mask_pixels, hit + leak);
      EXPECT_LE(fit->region_pixels, 2 * cube) << "the region ran into the floor";
    }
  }
}

TEST(FitColourRegion, AClickOnTheFloorTakesTheFloorAndSaysHowMuch) {
  const Image im = MakeCubeScene(42);
  const auto fit = FitColourRegion(im.rgb, im.width, im.height, 20, 200, 20);
  ASSERT_TRUE(fit);
  EXPECT_GT(fit->mask_pixels, im.width * im.height / 2);  // the preview shows it matches most of the image
}

TEST(FitColourRegion, RefusesAPixelOutsideTheImageOrABadTolerance) {
  const Image im = MakeCubeScene(42);
  EXPECT_EQ(FitColourRegion(im.rgb, im.width, im.height, 320, 10, 20).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(FitColourRegion(im.rgb, im.width, im.height, -1, 10, 20).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(FitColourRegion(im.rgb, im.width, im.height, 10, 10, 0).error().code, core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(FitColourRegion(im.rgb, im.width, im.height, 10, 10, std::nan("")).error().code,
            core::ErrorCode::kInvalidArgument);
  EXPECT_EQ(FitColourRegion(im.rgb, 10, 10, 1, 1, 20).error().code, core::ErrorCode::kInvalidArgument);
}

class ColourRegistryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::MakeTempDir("youbot-colours");
    auto store = Store::Open(dir_ + "/youbot.db");
    ASSERT_TRUE(store);
    store_ = std::move(*store);
    registry_ = std::make_unique<ColourRegistry>(*store_);
    ASSERT_TRUE(registry_->Load());
  }
  void TearDown() override {
    registry_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  static perception::ColourFilter Filter(double lo, double hi) {
    perception::ColourFilter f;
    f.hue = {lo, hi};
    f.saturation = {0.3, 1};
    f.lightness = {0.1, 0.9};
    return f;
  }
  std::string dir_;
  std::unique_ptr<Store> store_;
  std::unique_ptr<ColourRegistry> registry_;
};

TEST_F(ColourRegistryTest, UndoPutsBackWhatTheLastSaveReplacedOnceAndPersistsIt) {
  EXPECT_EQ(registry_->Undo("green").error().code, core::ErrorCode::kNotFound);  // the defaults are no change
  const perception::ColourFilter before = *registry_->Get("green");
  ASSERT_TRUE(registry_->Put("green", Filter(0, 360)));  // a bad fit saved
  const auto undone = registry_->Undo("green");
  ASSERT_TRUE(undone);
  ASSERT_TRUE(undone->has_value());
  EXPECT_EQ((*undone)->hue, before.hue);
  EXPECT_EQ(registry_->Get("green")->hue, before.hue);
  EXPECT_EQ(registry_->Undo("green").error().code, core::ErrorCode::kNotFound);  // one step
  // Stored, not only in memory.
  ColourRegistry reopened(*store_);
  ASSERT_TRUE(reopened.Load());
  EXPECT_EQ(reopened.Get("green")->hue, before.hue);
}

TEST_F(ColourRegistryTest, UndoOfANewNameDeletesItAndUndoOfADeleteRestoresIt) {
  ASSERT_TRUE(registry_->Put("cube", Filter(120, 150)));
  const auto undone = registry_->Undo("cube");
  ASSERT_TRUE(undone);
  EXPECT_FALSE(undone->has_value());
  EXPECT_EQ(registry_->Get("cube").error().code, core::ErrorCode::kNotFound);
  ASSERT_TRUE(registry_->Put("cube", Filter(120, 150)));
  ASSERT_TRUE(registry_->Delete("cube"));
  ASSERT_TRUE(registry_->Undo("cube"));
  EXPECT_EQ(registry_->Get("cube")->hue, Filter(120, 150).hue);
}

}  // namespace
}  // namespace youbot::server
