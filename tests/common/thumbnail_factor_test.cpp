// The automatic thumbnail factor: the mosaic of thumbnails covers the mosaic
// view (about 1280x800) at 1:1 or better with the largest factor that does,
// for walls of large and small tiles, wide and tall.
#include <gtest/gtest.h>

#include "common/thumbnail_factor.h"

namespace tessera {
namespace {

WallConfig grid(int columns, int rows, int px_w, int px_h) {
  WallConfig w;
  w.bottom_left_m = {0, 0, 0};
  w.bottom_right_m = {0.001 * px_w * columns, 0, 0};
  w.top_left_m = {0, 0.001 * px_h * rows, 0};
  w.columns = columns, w.rows = rows;
  w.tile_width_px = px_w, w.tile_height_px = px_h;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) w.tiles.push_back({c, r, r * columns + c, {}});
  return w;
}

TEST(ThumbnailFactor, LargestThatStillFillsTheMosaicView) {
  EXPECT_EQ(autoThumbFactor(grid(2, 2, 1280, 1024)), 2);  // 2560x2048 -> 1000x800 view
  EXPECT_EQ(autoThumbFactor(grid(2, 2, 320, 256)), 1);    // smaller than the view: full size
  EXPECT_EQ(autoThumbFactor(grid(4, 4, 1920, 1080)), 6);
  EXPECT_EQ(autoThumbFactor(grid(3, 1, 1920, 1080)), 4);  // 5760 wide -> 1280 view
  EXPECT_EQ(autoThumbFactor(grid(1, 1, 1280, 1024)), 1);
  EXPECT_EQ(autoThumbFactor(grid(64, 64, 16384, 16384)), kMaxThumbFactor);
  // The tighter direction decides: 5118 / 1280 px wide is 3, 256 / 64 high 4.
  EXPECT_EQ(autoThumbFactor(grid(3, 1, 1706, 256)), 3);
  for (const WallConfig& w : {grid(2, 2, 1280, 1024), grid(4, 4, 1920, 1080), grid(8, 2, 640, 480),
                              grid(1, 6, 1080, 1920), grid(3, 3, 333, 777), grid(3, 1, 1706, 256)}) {
    const int f = autoThumbFactor(w);
    int view_w = 0, view_h = 0;
    mosaicViewSize(w, view_w, view_h);
    // The mosaic at f covers the view; at f + 1 it would not.
    EXPECT_GE(w.wallWidthPx() / f, view_w);
    EXPECT_GE(w.wallHeightPx() / f, view_h);
    EXPECT_TRUE(w.wallWidthPx() / (f + 1) < view_w || w.wallHeightPx() / (f + 1) < view_h);
  }
}

TEST(ThumbnailFactor, MosaicViewKeepsTheWallsAspectWithin1280x800) {
  int w = 0, h = 0;
  mosaicViewSize(grid(2, 2, 1280, 1024), w, h);
  EXPECT_EQ(w, 1000);
  EXPECT_EQ(h, 800);
  mosaicViewSize(grid(3, 1, 1920, 1080), w, h);
  EXPECT_EQ(w, 1280);
  EXPECT_EQ(h, 240);
}

}  // namespace
}  // namespace tessera
