// FrameCrop: the text form a job spec and a checkpoint config carry, and the crop-and-
// resize that training and inference share.
#include "wla3/models/frame_crop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "wla3/models/gpm/data.h"

namespace wla3::models {
namespace {

std::vector<uint8_t> Pattern(int h, int w) {
  std::vector<uint8_t> im(static_cast<size_t>(h * w * 3));
  for (size_t i = 0; i < im.size(); ++i) im[i] = static_cast<uint8_t>((i * 37 + i / 7) % 251);
  return im;
}

TEST(FrameCrop, TextRoundTripsAndEmptyIsTheWholeFrame) {
  Expected<FrameCrop> whole = FrameCrop::Parse("");
  ASSERT_TRUE(whole.ok());
  EXPECT_TRUE(whole->IsWhole());
  EXPECT_EQ(whole->ToString(), "");
  Expected<FrameCrop> c = FrameCrop::Parse("0.15,0.2,0.85,0.75");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_FALSE(c->IsWhole());
  EXPECT_EQ(c->left, 0.15f);
  EXPECT_EQ(c->bottom, 0.75f);
  Expected<FrameCrop> back = FrameCrop::Parse(c->ToString());
  ASSERT_TRUE(back.ok()) << c->ToString();
  EXPECT_EQ(*back, *c);
  // A crop written as the whole frame is the whole frame.
  EXPECT_TRUE(FrameCrop::Parse("0,0,1,1")->IsWhole());
}

TEST(FrameCrop, BadTextIsRefusedWithTheReason) {
  struct Case {
    const char* text;
    const char* says;
  } cases[] = {
      {"0.1,0.2,0.9", "four fractions"},        {"0.1,0.2,0.9,0.8,1", "four fractions"},
      {"0.1,a,0.9,0.8", "'a' is not a number"}, {"0.1,,0.9,0.8", "'' is not a number"},
      {"0.5,0.2,0.4,0.8", "left < right"},      {"0.1,0.8,0.9,0.8", "top < bottom"},
      {"-0.1,0.2,0.9,0.8", "in [0, 1]"},        {"0.1,0.2,1.5,0.8", "in [0, 1]"},
      {"0.1,nan,0.9,0.8", "in [0, 1]"},
  };
  for (const Case& k : cases) {
    Expected<FrameCrop> c = FrameCrop::Parse(k.text);
    ASSERT_FALSE(c.ok()) << k.text;
    EXPECT_EQ(c.status().code(), Code::kInvalidArgument) << k.text;
    EXPECT_NE(c.status().message().find(k.says), std::string::npos)
        << k.text << ": " << c.status().ToString();
  }
}

TEST(CropResizeRgb, TheWholeFrameIsTheAreaAverageResize) {
  const std::vector<uint8_t> im = Pattern(64, 48);
  std::vector<uint8_t> a(16 * 16 * 3), b(16 * 16 * 3);
  CropResizeRgb(im.data(), 64, 48, FrameCrop{}, 16, a.data());
  gpm::ResizeRgb(im.data(), 64, 48, 16, b.data());
  EXPECT_EQ(a, b);
  // Area average, checked by hand at one output pixel: 64/16 rows x 48/16 columns.
  int sum = 0;
  for (int y = 4; y < 8; ++y)
    for (int x = 6; x < 9; ++x) sum += im[static_cast<size_t>((y * 48 + x) * 3 + 1)];
  EXPECT_EQ(a[static_cast<size_t>((1 * 16 + 2) * 3 + 1)], (sum + 6) / 12);
}

TEST(CropResizeRgb, ACropReadsExactlyItsPixelBox) {
  const int h = 64, w = 64;
  const std::vector<uint8_t> im = Pattern(h, w);
  // [0.25, 0.75) x [0.5, 1) of 64 px: columns 16..47, rows 32..63.
  const FrameCrop crop{0.25f, 0.5f, 0.75f, 1.0f};
  std::vector<uint8_t> sub(32 * 32 * 3);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x)
      for (int c = 0; c < 3; ++c)
        sub[static_cast<size_t>((y * 32 + x) * 3 + c)] =
            im[static_cast<size_t>(((y + 32) * w + x + 16) * 3 + c)];
  std::vector<uint8_t> got(32 * 32 * 3);
  CropResizeRgb(im.data(), h, w, crop, 32, got.data());
  EXPECT_EQ(got, sub);  // a 32 px box read at 32 px is copied as it is
  std::vector<uint8_t> small(16 * 16 * 3), want(16 * 16 * 3);
  CropResizeRgb(im.data(), h, w, crop, 16, small.data());
  gpm::ResizeRgb(sub.data(), 32, 32, 16, want.data());
  EXPECT_EQ(small, want);
}

TEST(CropResizeRgb, ATinyFrameStillGivesAtLeastOnePixel) {
  const std::vector<uint8_t> im = {10, 20, 30, 40, 50, 60};  // 1 x 2 px
  std::vector<uint8_t> got(4 * 4 * 3);
  CropResizeRgb(im.data(), 1, 2, FrameCrop{0.6f, 0.1f, 0.7f, 0.2f}, 4, got.data());
  for (size_t i = 0; i < got.size(); i += 3) {
    EXPECT_EQ(got[i], 40);  // the right pixel, repeated (nearest when growing)
    EXPECT_EQ(got[i + 2], 60);
  }
}

}  // namespace
}  // namespace wla3::models
