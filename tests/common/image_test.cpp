// Image helpers: box downsampling (thumbnails), blits (mosaic), and the
// OpenImageIO file round trip and comparison.
#include <algorithm>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "common/image.h"
#include "image_io/image_io.h"
#include "tests/common/test_dir.h"

namespace tessera {
namespace {

TEST(Image, DownsampleAveragesBoxesIncludingPartialEdges) {
  RgbImage img(5, 3);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) img.row(y)[x * 3] = static_cast<std::uint8_t>(10 * (y * 5 + x));
  const RgbImage s = downsample(img, 2);
  ASSERT_EQ(s.width, 3);
  ASSERT_EQ(s.height, 2);
  EXPECT_EQ(s.row(0)[0], 30);   // (0 + 10 + 50 + 60) / 4
  EXPECT_EQ(s.row(0)[6], 65);   // (40 + 90) / 2, a partial box
  EXPECT_EQ(s.row(1)[6], 140);  // the single corner pixel
}

// Against the definition, pixel by pixel: every channel of every output
// pixel is the rounded mean of the source pixels its box covers, for sizes
// and factors that leave partial boxes at the right and bottom edges.
TEST(Image, DownsampleIsTheRoundedMeanOfEachBox) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const int w = 1 + static_cast<int>(rng() % 90), h = 1 + static_cast<int>(rng() % 40);
    const int factor = 1 + static_cast<int>(rng() % 9);
    RgbImage img(w, h);
    for (std::uint8_t& v : img.pixels) v = static_cast<std::uint8_t>(rng());
    const RgbImage s = downsample(img, factor);
    ASSERT_EQ(s.width, (w + factor - 1) / factor);
    ASSERT_EQ(s.height, (h + factor - 1) / factor);
    for (int oy = 0; oy < s.height; ++oy) {
      for (int ox = 0; ox < s.width; ++ox) {
        for (int c = 0; c < 3; ++c) {
          unsigned sum = 0, count = 0;
          for (int y = oy * factor; y < std::min(h, (oy + 1) * factor); ++y) {
            for (int x = ox * factor; x < std::min(w, (ox + 1) * factor); ++x) sum += img.row(y)[3 * x + c], ++count;
          }
          ASSERT_EQ(s.row(oy)[3 * ox + c], (sum + count / 2) / count)
              << w << "x" << h << " by " << factor << ", pixel " << ox << "," << oy << " channel " << c;
        }
      }
    }
  }
}

TEST(Image, BlitClipsToTheDestination) {
  RgbImage dst(4, 4, 0), src(3, 3, 200);
  blit(src, dst, 2, -1);
  EXPECT_EQ(dst.row(0)[2 * 3], 200);
  EXPECT_EQ(dst.row(1)[3 * 3], 200);
  EXPECT_EQ(dst.row(2)[3 * 3], 0);
  EXPECT_EQ(dst.row(0)[1 * 3], 0);
}

TEST(ImageIo, WritesAtomicallyAndReadsBack) {
  const tessera::test::TestDir scratch("tessera_image_test");
  const std::filesystem::path& dir = scratch.path;
  RgbImage img(7, 5, 0);
  img.row(2)[3 * 3 + 1] = 255;
  std::string error;
  const std::string path = (dir / "a.png").string();
  ASSERT_TRUE(writeImage(path, img, error)) << error;
  RgbImage back;
  ASSERT_TRUE(readImage(path, back, error)) << error;
  EXPECT_EQ(back.pixels, img.pixels);
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
  ImageDifference diff;
  ASSERT_TRUE(compareImages(img, back, 0.0, diff, error)) << error;
  EXPECT_EQ(diff.pixels_over, 0);
  back.row(0)[0] = 255;
  ASSERT_TRUE(compareImages(img, back, 0.5, diff, error)) << error;
  EXPECT_EQ(diff.pixels_over, 1);
  EXPECT_FALSE(writeImage((dir / "x.unknown-format").string(), img, error));
}

TEST(ImageIo, DrawsLabels) {
  RgbImage img(200, 40, 0);
  const float white[3] = {1, 1, 1};
  if (!drawText(img, 2, 2, "tile 0 12.5 fps", 16, white))
    GTEST_SKIP() << "no DejaVu font installed (fonts-dejavu-core)";
  long lit = 0;
  for (std::uint8_t v : img.pixels) lit += v > 128;
  EXPECT_GT(lit, 50);
}

}  // namespace
}  // namespace tessera
