// Blend shares: over every point of the wall the projectors' shares add up
// to one, fall off across each overlap and nowhere else.
#include <gtest/gtest.h>

#include "projector/blend.h"
#include "tests/projector/projector_walls.h"

namespace tessera {
namespace {

// Each tile's share at whole-wall pixel (x, y), 0 where it does not cover it.
double shareAt(const WallConfig& wall, const std::vector<BlendMap>& maps, int t, int x, int y) {
  const int tx = x - wall.tileOffsetXPx(t), ty = y - wall.tileOffsetYPx(t);
  if (tx < 0 || ty < 0 || tx >= wall.tile_width_px || ty >= wall.tile_height_px) return 0.0;
  return maps[t].share[static_cast<std::size_t>(ty) * wall.tile_width_px + tx];
}

std::vector<BlendMap> allMaps(const WallConfig& wall) {
  std::vector<BlendMap> maps;
  for (int t = 0; t < wall.tileCount(); ++t) maps.push_back(blendMap(wall, t));
  return maps;
}

TEST(Blend, TwoProjectorsSharesAddUpToOneAndFallOffAcrossTheOverlap) {
  const WallConfig wall = test::twoProjectors(R"({"curve": 2})");
  ASSERT_EQ(wall.wallWidthPx(), 340);
  ASSERT_EQ(wall.tileOffsetXPx(1), 140);
  const std::vector<BlendMap> maps = allMaps(wall);
  for (int y : {0, 80, 159}) {
    double last = 1.0;
    for (int x = 0; x < 340; ++x) {
      const double a = shareAt(wall, maps, 0, x, y), b = shareAt(wall, maps, 1, x, y);
      EXPECT_NEAR(a + b, 1.0, 1e-6) << x << "," << y;
      if (x < 140) {
        EXPECT_EQ(a, 1.0) << x;
      }
      if (x >= 200) {
        EXPECT_EQ(b, 1.0) << x;
      }
      if (x >= 140 && x < 200) {
        EXPECT_LT(a, last) << x;  // strictly falling across the overlap
        EXPECT_GT(a, 0.0) << x;
      }
      last = a;
    }
  }
  // Symmetric: the middle of the overlap (pixels 169 and 170) shares alike.
  EXPECT_NEAR(shareAt(wall, maps, 0, 169, 80), shareAt(wall, maps, 1, 170, 80), 1e-6);
  EXPECT_EQ(maps[0].most_covering, 1);  // no black lift asked: not counted
}

TEST(Blend, CurveOneIsALinearRamp) {
  const WallConfig wall = test::twoProjectors(R"({"curve": 1})");
  const std::vector<BlendMap> maps = allMaps(wall);
  for (int x = 140; x < 200; ++x) {
    // The overlap is wall pixels 140..199, so 60 wide; at pixel centre x + 0.5.
    EXPECT_NEAR(shareAt(wall, maps, 0, x, 10), (200.0 - (x + 0.5)) / 60.0, 1e-6) << x;
  }
}

TEST(Blend, FourProjectorsAddUpToOneEverywhereAndTheMiddleHasFour) {
  const WallConfig wall = test::fourProjectors(R"({"curve": 3, "black_lift": 0.01})");
  ASSERT_EQ(wall.wallWidthPx(), 200);
  ASSERT_EQ(wall.wallHeightPx(), 170);
  EXPECT_EQ(mostCoveringTiles(wall), 4);
  const std::vector<BlendMap> maps = allMaps(wall);
  EXPECT_EQ(maps[0].most_covering, 4);
  int four = 0;
  for (int y = 0; y < 170; ++y) {
    for (int x = 0; x < 200; ++x) {
      double sum = 0.0;
      int covering = 0;
      for (int t = 0; t < 4; ++t) {
        const double s = shareAt(wall, maps, t, x, y);
        sum += s;
        covering += s > 0.0;
      }
      ASSERT_NEAR(sum, 1.0, 1e-6) << x << "," << y;
      four += covering == 4;
    }
  }
  EXPECT_EQ(four, 40 * 30);  // the middle: 40 pixels across, 30 down
  // A pixel of the middle counts four tiles over it.
  EXPECT_EQ(maps[0].covering[static_cast<std::size_t>(85) * 120 + 100], 4);
}

TEST(Blend, TilesThatDoNotOverlapKeepEveryPixel) {
  const WallConfig wall = parseWallConfig(R"({
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [2, 0, 0], "top_left_m": [0, 0.8, 0],
             "columns": 2, "rows": 1, "tile_pixels": [100, 80], "blend": {}}})",
                                          "grid.json");
  for (int t = 0; t < 2; ++t) {
    const BlendMap map = blendMap(wall, t);
    for (float s : map.share) ASSERT_EQ(s, 1.0f);
  }
  EXPECT_EQ(mostCoveringTiles(wall), 1);
}

}  // namespace
}  // namespace tessera
