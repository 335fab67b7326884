// Mosaic layout and composition: tiles land at their wall offsets divided by
// the thumbnail scale, bezel gaps and tiles without a thumbnail stay grey.
#include "client/mosaic.h"

#include <gtest/gtest.h>

#include "common/wall.h"
#include "tests/client/test_walls.h"

namespace tessera::client {
namespace {

using test::wall2x2;
using test::wall3x1Bezels;

RgbImage solid(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  RgbImage image(w, h);
  for (std::size_t i = 0; i < image.pixels.size(); i += 3) {
    image.pixels[i] = r;
    image.pixels[i + 1] = g;
    image.pixels[i + 2] = b;
  }
  return image;
}

std::array<std::uint8_t, 3> pixel(const RgbImage& image, int x, int y) {
  const std::uint8_t* p = image.row(y) + static_cast<std::size_t>(x) * 3;
  return {p[0], p[1], p[2]};
}

const std::array<std::uint8_t, 3> kGrey = {kMosaicGrey, kMosaicGrey, kMosaicGrey};

TEST(MosaicLayout, TwoByTwoTilesTouch) {
  const WallConfig wall = wall2x2();
  const MosaicLayout layout = layoutMosaic(wall, 80, 64);  // factor 4
  EXPECT_DOUBLE_EQ(layout.scale, 4.0);
  EXPECT_EQ(layout.width, 160);
  EXPECT_EQ(layout.height, 128);
  ASSERT_EQ(layout.cells.size(), 4u);
  for (int t = 0; t < 4; ++t) {
    const MosaicCell& cell = layout.cells[static_cast<std::size_t>(t)];
    const TileConfig& tile = wall.tiles[static_cast<std::size_t>(t)];
    EXPECT_EQ(cell.x, tile.column * 80) << "tile " << t;
    EXPECT_EQ(cell.y, tile.row * 64) << "tile " << t;  // row 0 is the top
    EXPECT_EQ(cell.width, 80);
    EXPECT_EQ(cell.height, 64);
  }
}

TEST(MosaicLayout, ThreeByOneKeepsBezelGaps) {
  const WallConfig wall = wall3x1Bezels();
  ASSERT_EQ(wall.wallWidthPx(), 340);
  const MosaicLayout layout = layoutMosaic(wall, 50, 40);  // factor 2
  EXPECT_EQ(layout.width, 170);
  EXPECT_EQ(layout.height, 40);
  ASSERT_EQ(layout.cells.size(), 3u);
  for (int t = 0; t < 3; ++t) {
    const int column = wall.tiles[static_cast<std::size_t>(t)].column;
    EXPECT_EQ(layout.cells[static_cast<std::size_t>(t)].x, column * 60) << "tile " << t;
    EXPECT_EQ(layout.cells[static_cast<std::size_t>(t)].y, 0);
    EXPECT_EQ(layout.cells[static_cast<std::size_t>(t)].width, 50);
  }
}

TEST(MosaicLayout, NonIntegerFactorRoundsTheMosaicUp) {
  const WallConfig wall = wall2x2();
  const MosaicLayout layout = layoutMosaic(wall, 100, 80);  // factor 3.2
  EXPECT_EQ(layout.width, 200);                             // 640 / 3.2
  EXPECT_EQ(layout.height, 160);                            // 512 / 3.2
  EXPECT_EQ(layout.cells[static_cast<std::size_t>(wall.tileAt(1, 1))].x, 100);
  EXPECT_EQ(layout.cells[static_cast<std::size_t>(wall.tileAt(1, 1))].y, 80);
}

TEST(Mosaic, PlacesThumbnailsAndLeavesGapsGrey) {
  const WallConfig wall = wall3x1Bezels();
  Mosaic mosaic(layoutMosaic(wall, 50, 40));
  const int left = wall.tileAt(0, 0), right = wall.tileAt(2, 0);
  mosaic.setThumbnail(left, solid(50, 40, 200, 0, 0), 7, 8);
  mosaic.setThumbnail(right, solid(50, 40, 0, 0, 200), 7, 8);
  EXPECT_TRUE(mosaic.hasThumbnail(left));
  EXPECT_FALSE(mosaic.hasThumbnail(wall.tileAt(1, 0)));
  EXPECT_EQ(mosaic.thumbnailFrame(left), 7u);
  EXPECT_EQ(mosaic.thumbnailSeq(right), 8u);

  const RgbImage image = mosaic.compose({});
  ASSERT_EQ(image.width, 170);
  ASSERT_EQ(image.height, 40);
  const std::array<std::uint8_t, 3> red = {200, 0, 0}, blue = {0, 0, 200};
  EXPECT_EQ(pixel(image, 0, 0), red);
  EXPECT_EQ(pixel(image, 49, 39), red);
  EXPECT_EQ(pixel(image, 50, 0), kGrey);  // first bezel
  EXPECT_EQ(pixel(image, 59, 39), kGrey);
  EXPECT_EQ(pixel(image, 60, 20), kGrey);  // middle tile: no thumbnail yet
  EXPECT_EQ(pixel(image, 109, 20), kGrey);
  EXPECT_EQ(pixel(image, 115, 20), kGrey);  // second bezel
  EXPECT_EQ(pixel(image, 120, 0), blue);
  EXPECT_EQ(pixel(image, 169, 39), blue);
}

TEST(Mosaic, ResizesAThumbnailOfTheWrongSizeToItsCell) {
  const WallConfig wall = wall2x2();
  Mosaic mosaic(layoutMosaic(wall, 80, 64));
  const int t = wall.tileAt(1, 1);
  mosaic.setThumbnail(t, solid(10, 10, 0, 255, 0), 1, 1);
  const RgbImage image = mosaic.compose({});
  const std::array<std::uint8_t, 3> green = {0, 255, 0};
  EXPECT_EQ(pixel(image, 80, 64), green);
  EXPECT_EQ(pixel(image, 159, 127), green);
  EXPECT_EQ(pixel(image, 79, 63), kGrey);
}

TEST(Mosaic, LabelsDarkenOnlyTheirBand) {
  const WallConfig wall = wall2x2();
  Mosaic mosaic(layoutMosaic(wall, 80, 64));
  for (int t = 0; t < 4; ++t) mosaic.setThumbnail(t, solid(80, 64, 250, 250, 250), 1, 1);
  std::vector<std::vector<std::string>> labels(4);
  labels[0] = {"0 (0,0)", "30.0 fps", "bar 0.05 ms"};
  const RgbImage image = mosaic.compose(labels);
  // Below the label band of tile 0 and in the unlabelled tiles: untouched.
  const std::array<std::uint8_t, 3> white = {250, 250, 250};
  EXPECT_EQ(pixel(image, 40, 60), white);
  EXPECT_EQ(pixel(image, 120, 2), white);
  // Left of the glyphs, the band is darkened.
  const std::array<std::uint8_t, 3> darkened = {125, 125, 125};
  EXPECT_EQ(pixel(image, 1, 1), darkened);
}

TEST(Mosaic, AMissingTileKeepsItsPictureFramedAndTinted) {
  const WallConfig wall = wall2x2();
  Mosaic mosaic(layoutMosaic(wall, 80, 64));
  for (int t = 0; t < 4; ++t) mosaic.setThumbnail(t, solid(80, 64, 0, 0, 240), 1, 1);
  mosaic.setMissing(1, true);
  EXPECT_TRUE(mosaic.missing(1));
  EXPECT_TRUE(mosaic.hasThumbnail(1));
  const RgbImage image = mosaic.compose({}, nullptr, 2);
  const std::array<std::uint8_t, 3> red = {kMosaicMissingRgb[0], kMosaicMissingRgb[1], kMosaicMissingRgb[2]};
  const std::array<std::uint8_t, 3> blue = {0, 0, 240};
  // Tile 1 is column 1, row 0: x 160..319, y 0..127 at zoom 2; a 4 px frame.
  EXPECT_EQ(pixel(image, 160, 60), red);
  EXPECT_EQ(pixel(image, 319, 60), red);
  EXPECT_EQ(pixel(image, 240, 127), red);
  // Inside: the last picture, tinted: (2 c + red_c) / 3.
  const std::array<std::uint8_t, 3> dimmed = {static_cast<std::uint8_t>(kMosaicMissingRgb[0] / 3),
                                              static_cast<std::uint8_t>(kMosaicMissingRgb[1] / 3),
                                              static_cast<std::uint8_t>((2 * 240 + kMosaicMissingRgb[2]) / 3)};
  EXPECT_EQ(pixel(image, 240, 64), dimmed);
  // The other tiles are untouched, and so is tile 1 once it is back.
  EXPECT_EQ(pixel(image, 159, 60), blue);
  EXPECT_EQ(pixel(image, 100, 200), blue);
  mosaic.setMissing(1, false);
  EXPECT_EQ(pixel(mosaic.compose({}, nullptr, 2), 160, 60), blue);
}

}  // namespace
}  // namespace tessera::client
