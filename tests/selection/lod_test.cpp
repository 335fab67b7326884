// Screen-space error with exact values: distances to boxes (inside, face,
// edge, corner; 10^7 m from the origin), the near-plane clamp, the coarsest
// level under the threshold, refinement of inner nodes, and the whole wall's
// focal length in pixels.
#include <cmath>

#include <gtest/gtest.h>

#include "selection/lod.h"
#include "selection/selection_view.h"
#include "test_hierarchy.h"

namespace tessera::selection {
namespace {

using testing::box;
using testing::setLevels;

TEST(Lod, DistanceToBox) {
  const Box3 b = box({0, 0, 0}, {1, 2, 3});
  EXPECT_EQ(distanceToBox(b, {0.5, 1, 1}), 0.0);   // inside
  EXPECT_EQ(distanceToBox(b, {1, 2, 3}), 0.0);     // on a corner
  EXPECT_EQ(distanceToBox(b, {0.5, 1, -2}), 2.0);  // facing a face
  EXPECT_EQ(distanceToBox(b, {4, 6, 1}), 5.0);     // beside an edge: 3, 4
  EXPECT_EQ(distanceToBox(b, {-2, -3, 9}), 7.0);   // beyond a corner: 2, 3, 6
}

TEST(Lod, DistanceToBoxFarFromTheOrigin) {
  const double o = 1e7;
  const Box3 b = box({o, o, o}, {o + 1, o + 1, o + 1});
  EXPECT_EQ(distanceToBox(b, {o + 4, o + 5, o + 0.5}), 5.0);
  // A millimetre survives 10^7 m of offset.
  EXPECT_NEAR(distanceToBox(b, {o + 1.001, o + 0.5, o + 0.5}), 0.001, 1e-8);
}

TEST(Lod, ProjectedErrorAndNearClamp) {
  EXPECT_EQ(projectedErrorPx(0.01, 5.0, 0.1, 1000.0), 2.0);
  // Nearer than the near plane nothing is drawn: the distance is clamped.
  EXPECT_EQ(projectedErrorPx(0.01, 0.0, 0.5, 1000.0), 20.0);
  EXPECT_EQ(projectedErrorPx(0.01, 0.25, 0.5, 1000.0), 20.0);
  EXPECT_EQ(projectedErrorPx(0.0, 0.0, 0.5, 1000.0), 0.0);
}

dataset::NodeRecord node(bool leaf) {
  dataset::NodeRecord n;
  n.box = box({0, 0, 0}, {1, 1, 1});
  if (!leaf) {
    n.child_count = 8;
    n.first_child = 1;
  }
  // 1/64, 1/16, 1/4 m: exact in binary, so the boundaries below are exact.
  setLevels(n, {0.015625f, 0.0625f, 0.25f}, {4000, 1000, 250});
  return n;
}

TEST(Lod, CoarsestLevelUnderTheThreshold) {
  const LodParams p{1000.0, 0.1, 1.0, true};
  const dataset::NodeRecord leaf = node(true);
  // Level l qualifies from d >= 1000 e_l: 15.625, 62.5, 250 m.
  EXPECT_EQ(chooseLevel(leaf, 300.0, p).level, 2);
  EXPECT_EQ(chooseLevel(leaf, 250.0, p).level, 2);  // exactly 1 px: allowed
  EXPECT_EQ(chooseLevel(leaf, 249.0, p).level, 1);
  EXPECT_EQ(chooseLevel(leaf, 62.5, p).level, 1);
  EXPECT_EQ(chooseLevel(leaf, 62.0, p).level, 0);
  EXPECT_EQ(chooseLevel(leaf, 20.0, p).action, LodAction::kDraw);
  // Too near for even the finest: a leaf draws its best...
  EXPECT_EQ(chooseLevel(leaf, 10.0, p).action, LodAction::kDraw);
  EXPECT_EQ(chooseLevel(leaf, 10.0, p).level, 0);
  // ...an inner node hands over to its children.
  const dataset::NodeRecord inner = node(false);
  EXPECT_EQ(chooseLevel(inner, 300.0, p).level, 2);
  EXPECT_EQ(chooseLevel(inner, 20.0, p).level, 0);
  EXPECT_EQ(chooseLevel(inner, 10.0, p).action, LodAction::kRefine);
  // A threshold of 2 px halves every distance.
  const LodParams p2{1000.0, 0.1, 2.0, true};
  EXPECT_EQ(chooseLevel(inner, 125.0, p2).level, 2);
  EXPECT_EQ(chooseLevel(inner, 7.8125, p2).level, 0);
  EXPECT_EQ(chooseLevel(inner, 7.8, p2).action, LodAction::kRefine);
}

TEST(Lod, EyeInsideTheBoxGetsTheFinestOrRefines) {
  const LodParams p{1000.0, 0.1, 1.0, true};
  const dataset::NodeRecord leaf = node(true), inner = node(false);
  const double d = distanceToBox(leaf.box, {0.5, 0.5, 0.5});
  ASSERT_EQ(d, 0.0);
  EXPECT_EQ(chooseLevel(leaf, d, p).level, 0);
  EXPECT_EQ(chooseLevel(inner, d, p).action, LodAction::kRefine);
}

TEST(Lod, DisabledOrEmpty) {
  const LodParams off{1000.0, 0.1, 1.0, false};
  EXPECT_EQ(chooseLevel(node(true), 1e6, off).level, 0);
  EXPECT_EQ(chooseLevel(node(false), 1e6, off).action, LodAction::kRefine);
  const LodParams on{1000.0, 0.1, 1.0, true};
  dataset::NodeRecord empty_leaf;
  EXPECT_EQ(chooseLevel(empty_leaf, 1.0, on).action, LodAction::kSkip);
  dataset::NodeRecord empty_inner;
  empty_inner.child_count = 2;
  empty_inner.first_child = 1;
  EXPECT_EQ(chooseLevel(empty_inner, 1e6, on).action, LodAction::kRefine);
}

WallConfig grid(double width_m, double height_m, int columns, int rows, int px_w, int px_h) {
  WallConfig w;
  w.bottom_right_m = {width_m, 0, 0};
  w.top_left_m = {0, height_m, 0};
  w.columns = columns;
  w.rows = rows;
  w.tile_width_px = px_w;
  w.tile_height_px = px_h;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) w.tiles.push_back({c, r, r * columns + c, {}});
  return w;
}

TEST(Lod, WallPixelsPerRadianIsTheWholeWalls) {
  Camera cam;
  cam.fov_y_rad = 2.0 * std::atan(0.5);  // tan(fov/2) = 0.5
  // 2x2 tiles of 1280x1024: the wall is 2048 px high, so f = 2048 / (2 * 0.5).
  const WallConfig w = grid(2.0, 1.6, 2, 2, 1280, 1024);
  EXPECT_NEAR(wallPixelsPerRadian(w, cam), 2048.0, 1e-9);
  // Every tile's view carries the wall's density, not its own 1024 px.
  for (int t = 0; t < 4; ++t) EXPECT_NEAR(tileView(w, cam, t).pixels_per_radian, 2048.0, 1e-9);
  // One tile alone is half as dense.
  EXPECT_NEAR(wallPixelsPerRadian(grid(1.0, 0.8, 1, 1, 1280, 1024), cam), 1024.0, 1e-9);
  // The ray grid: 0.1% of 1280 x 1024 = 1310.72 rays, shaped 5:4 -> 41 x 32.
  const SelectionView v = tileView(w, cam, 0);
  EXPECT_EQ(v.ray_rows, 32);
  EXPECT_EQ(v.ray_columns, 41);
}

}  // namespace
}  // namespace tessera::selection
