// Tile sub-frusta with exact expected values: a 2x2 wall, a 3x1 wall with
// bezels, a tile far off-axis, and the NDC relation that makes tiles stitch.
#include <cmath>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "common/wall.h"

namespace tessera {
namespace {

constexpr double kEps = 1e-12;

WallConfig grid(double width_m, double height_m, int columns, int rows, int px_w, int px_h, double bezel_x,
                double bezel_y) {
  WallConfig w;
  w.bottom_left_m = {0, 0, 0};
  w.bottom_right_m = {width_m, 0, 0};
  w.top_left_m = {0, height_m, 0};
  w.columns = columns;
  w.rows = rows;
  w.tile_width_px = px_w;
  w.tile_height_px = px_h;
  w.bezel_x_m = bezel_x;
  w.bezel_y_m = bezel_y;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) w.tiles.push_back({c, r, r * columns + c, {}});
  return w;
}

// near 1 m and tan(fov/2) = 0.5: the whole-wall window's top is at 0.5.
Camera unitCamera() {
  Camera c;
  c.fov_y_rad = 2.0 * std::atan(0.5);
  c.near_m = 1.0;
  c.far_m = 100.0;
  return c;
}

void expectFrustum(const Frustum& f, double l, double r, double b, double t) {
  EXPECT_NEAR(f.left, l, kEps);
  EXPECT_NEAR(f.right, r, kEps);
  EXPECT_NEAR(f.bottom, b, kEps);
  EXPECT_NEAR(f.top, t, kEps);
  EXPECT_EQ(f.near_m, 1.0);
  EXPECT_EQ(f.far_m, 100.0);
}

TEST(WallFrustum, TwoByTwoQuarters) {
  // 2.0 m x 1.6 m: aspect 1.25, so the window is [-0.625, 0.625] x [-0.5, 0.5].
  const WallConfig w = grid(2.0, 1.6, 2, 2, 1280, 1024, 0, 0);
  const Camera cam = unitCamera();
  expectFrustum(wallFrustum(w, cam), -0.625, 0.625, -0.5, 0.5);
  expectFrustum(tileFrustum(w, cam, 0), -0.625, 0.0, 0.0, 0.5);   // column 0, row 0 (top left)
  expectFrustum(tileFrustum(w, cam, 1), 0.0, 0.625, 0.0, 0.5);    // top right
  expectFrustum(tileFrustum(w, cam, 2), -0.625, 0.0, -0.5, 0.0);  // bottom left
  expectFrustum(tileFrustum(w, cam, 3), 0.0, 0.625, -0.5, 0.0);   // bottom right
  EXPECT_EQ(w.wallWidthPx(), 2560);
  EXPECT_EQ(w.wallHeightPx(), 2048);
  EXPECT_EQ(w.tileOffsetXPx(3), 1280);
  EXPECT_EQ(w.tileOffsetYPx(3), 1024);
}

TEST(WallFrustum, ThreeByOneWithBezelsExcludesMullions) {
  // Tiles 1.0 m wide, bezels 0.1 m: the wall is 3.2 m x 0.8 m, aspect 4, so
  // the window is [-2, 2] x [-0.5, 0.5]; each metre of wall is 1.25 window
  // units. Tile 0 covers [0, 1.0] m, tile 1 [1.1, 2.1] m, tile 2 [2.2, 3.2] m.
  const WallConfig w = grid(3.2, 0.8, 3, 1, 1000, 800, 0.1, 0.0);
  const Camera cam = unitCamera();
  expectFrustum(tileFrustum(w, cam, 0), -2.0, -0.75, -0.5, 0.5);
  expectFrustum(tileFrustum(w, cam, 1), -0.625, 0.625, -0.5, 0.5);
  expectFrustum(tileFrustum(w, cam, 2), 0.75, 2.0, -0.5, 0.5);
  // 1000 px per metre: each 0.1 m bezel is 100 px in the full wall image.
  EXPECT_EQ(w.wallWidthPx(), 3200);
  EXPECT_EQ(w.wallHeightPx(), 800);
  EXPECT_EQ(w.tileOffsetXPx(1), 1100);
  EXPECT_EQ(w.tileOffsetXPx(2), 2200);
}

TEST(WallFrustum, FarOffAxisTile) {
  // A 4 m x 0.5 m strip of four tiles: the window is [-4, 4] x [-0.5, 0.5]
  // and the rightmost tile [2, 4] does not contain the view axis at all.
  const WallConfig w = grid(4.0, 0.5, 4, 1, 512, 256, 0, 0);
  const Camera cam = unitCamera();
  const Frustum f = tileFrustum(w, cam, 3);
  expectFrustum(f, 2.0, 4.0, -0.5, 0.5);
  // The eye's forward axis is outside this tile's frustum; a point straight
  // ahead is culled, a point towards the right edge is kept.
  const FrustumPlanes planes = frustumPlanes(f);
  const glm::dvec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  EXPECT_FALSE(boxMayBeVisible(planes, {0, 0, -10}, axes, {0.1, 0.1, 0.1}));
  EXPECT_TRUE(boxMayBeVisible(planes, {30, 0, -10}, axes, {0.1, 0.1, 0.1}));
}

TEST(WallFrustum, TileProjectionIsWholeProjectionScaledInNdc) {
  // Invariant 1 in matrix form: a point's tile NDC equals its whole-wall NDC
  // mapped affinely onto the tile's part of the wall.
  const WallConfig w = grid(2.0, 1.6, 2, 2, 1280, 1024, 0, 0);
  const Camera cam = unitCamera();
  const glm::dmat4 whole = projectionReversedZ(wallFrustum(w, cam));
  const glm::dmat4 tile = projectionReversedZ(tileFrustum(w, cam, 3));  // bottom right
  for (const glm::dvec4 p : {glm::dvec4(0.1, -0.2, -3.0, 1), glm::dvec4(0.5, -0.05, -7.5, 1)}) {
    const glm::dvec4 a = whole * p, b = tile * p;
    const double ax = a.x / a.w, ay = a.y / a.w, bx = b.x / b.w, by = b.y / b.w;
    EXPECT_NEAR(bx, ax * 2.0 - 1.0, 1e-12);  // x in [0, 1] of the whole maps to [-1, 1]
    EXPECT_NEAR(by, ay * 2.0 + 1.0, 1e-12);  // y in [-1, 0] maps to [-1, 1]
    EXPECT_NEAR(a.z / a.w, b.z / b.w, 1e-15);
  }
}

TEST(WallFrustum, ReversedZDepthRange) {
  Frustum f;
  f.near_m = 1e-3;
  f.far_m = 1e7;
  const glm::dmat4 p = projectionReversedZ(f);
  auto depth = [&](double z) {
    const glm::dvec4 c = p * glm::dvec4(0, 0, z, 1);
    return c.z / c.w;
  };
  EXPECT_NEAR(depth(-1e-3), 1.0, 1e-12);
  EXPECT_NEAR(depth(-1e7), 0.0, 1e-12);
  EXPECT_GT(depth(-10.0), depth(-10.001));
}

TEST(WallFrustum, PixelRectOfWholeImageIsWallFrustum) {
  const WallConfig w = grid(3.2, 0.8, 3, 1, 1000, 800, 0.1, 0.0);
  const Camera cam = unitCamera();
  const Frustum a = pixelRectFrustum(w, cam, 0, 0, w.wallWidthPx(), w.wallHeightPx());
  const Frustum b = wallFrustum(w, cam);
  expectFrustum(a, b.left, b.right, b.bottom, b.top);
}

}  // namespace
}  // namespace tessera
