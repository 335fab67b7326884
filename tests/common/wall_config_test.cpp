// Wall configuration: the shipped examples parse, and bad configurations are
// refused with a message that names the field and the valid values.
#include <gtest/gtest.h>

#include "common/wall.h"

#ifndef TESSERA_SOURCE_DIR
#error "TESSERA_SOURCE_DIR must point at the repository"
#endif

namespace tessera {
namespace {

const char* kBase = R"({
  "wall": {"bottom_left_m": [0,0,0], "bottom_right_m": [2.02,0,0], "top_left_m": [0,0.8,0],
           "columns": 2, "rows": 1, "tile_pixels": [640, 512], "bezel_m": [0.02, 0]},
  "tiles": [{"column": 0, "row": 0}, {"column": 1, "row": 0, "display": "window", "monitor": 1,
             "position_px": [1920, 0], "fullscreen": true}]
})";

std::string refusal(const std::string& json) {
  try {
    parseWallConfig(json, "test.json");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(accepted)";
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(WallConfig, ParsesEveryField) {
  const WallConfig w = parseWallConfig(kBase, "test.json");
  EXPECT_EQ(w.columns, 2);
  EXPECT_EQ(w.tileCount(), 2);
  EXPECT_DOUBLE_EQ(w.bezel_x_m, 0.02);
  EXPECT_EQ(w.tiles[1].display.mode, DisplayMode::kWindow);
  EXPECT_EQ(w.tiles[1].display.monitor, 1);
  EXPECT_EQ(w.tiles[1].display.position_px[0], 1920);
  EXPECT_TRUE(w.tiles[1].display.fullscreen);
  EXPECT_EQ(w.tiles[0].display.mode, DisplayMode::kHeadless);
}

TEST(WallConfig, ShippedExamplesParse) {
  for (const char* name :
       {"wall_2x2.json", "wall_3x1_bezels.json", "desktop_1x1.json", "wall_2x2_small.json", "wall_1x2_windows.json"}) {
    SCOPED_TRACE(name);
    const WallConfig w = loadWallConfig(std::string(TESSERA_SOURCE_DIR) + "/config/" + name);
    EXPECT_EQ(w.tileCount(), w.columns * w.rows);
  }
  for (const char* name : {"projectors_2.json", "projectors_2_small.json"}) {
    SCOPED_TRACE(name);
    const WallConfig w = loadWallConfig(std::string(TESSERA_SOURCE_DIR) + "/config/" + name);
    EXPECT_EQ(w.layout, WallLayout::kAreas);
    EXPECT_EQ(w.tileCount(), 2);
    EXPECT_TRUE(w.blend.enabled);
  }
}

TEST(WallConfig, RefusesMissingField) {
  const std::string msg = refusal(replaced(kBase, R"("rows": 1,)", ""));
  EXPECT_NE(msg.find("test.json: wall.rows: missing"), std::string::npos) << msg;
}

TEST(WallConfig, RefusesOverlappingTiles) {
  const std::string msg =
      refusal(replaced(kBase, R"({"column": 1, "row": 0, "display")", R"({"column": 0, "row": 0, "display")"));
  EXPECT_NE(msg.find("tiles[1]: overlaps tiles[0]"), std::string::npos) << msg;
}

TEST(WallConfig, RefusesNegativeBezelAsOverlap) {
  const std::string msg = refusal(replaced(kBase, "[0.02, 0]", "[-0.02, 0]"));
  EXPECT_NE(msg.find("wall.bezel_m: must be >= 0"), std::string::npos) << msg;
  EXPECT_NE(msg.find("overlap"), std::string::npos) << msg;
}

TEST(WallConfig, RefusesOutOfRangeCellWithValidRange) {
  const std::string msg =
      refusal(replaced(kBase, R"({"column": 1, "row": 0, "display")", R"({"column": 5, "row": 0, "display")"));
  EXPECT_NE(msg.find("tiles[1].column: 5 is out of range; valid 0..1"), std::string::npos) << msg;
}

TEST(WallConfig, RefusesWrongTileCount) {
  const std::string msg = refusal(replaced(kBase, R"("columns": 2)", R"("columns": 3)"));
  EXPECT_NE(msg.find("tiles: lists 2 tiles; the 3x1 grid needs exactly 3"), std::string::npos) << msg;
}

TEST(WallConfig, RefusesUnknownDisplayNamingValidOnes) {
  const std::string msg = refusal(replaced(kBase, R"("display": "window")", R"("display": "projector")"));
  EXPECT_NE(msg.find("valid: \"headless\", \"window\""), std::string::npos) << msg;
}

TEST(WallConfig, RefusesBadTypesAndSyntax) {
  EXPECT_NE(refusal(replaced(kBase, "[640, 512]", "[640]")).find("wall.tile_pixels: expected [width, height]"),
            std::string::npos);
  EXPECT_NE(refusal(replaced(kBase, "[2.02,0,0]", "[2.02,\"x\",0]")).find("wall.bottom_right_m[1]: expected a number"),
            std::string::npos);
  EXPECT_NE(refusal("{ \"wall\": ").find("not valid JSON"), std::string::npos);
  EXPECT_NE(refusal(replaced(kBase, "[0,0.8,0]", "[1,0.8,0]")).find("perpendicular"), std::string::npos);
}

TEST(WallConfig, RefusesUnknownFieldsNamingValidOnes) {
  std::string msg = refusal(replaced(kBase, R"("bezel_m")", R"("bezels_m")"));
  EXPECT_NE(msg.find("wall.bezels_m: unknown field; valid: bottom_left_m"), std::string::npos) << msg;
  msg = refusal(replaced(kBase, R"("fullscreen")", R"("fulscreen")"));
  EXPECT_NE(msg.find("tiles[1].fulscreen: unknown field"), std::string::npos) << msg;
}

TEST(WallConfig, RefusesStretchedPixels) {
  const std::string msg = refusal(replaced(kBase, "[640, 512]", "[640, 400]"));
  EXPECT_NE(msg.find("must agree within 1%"), std::string::npos) << msg;
}

TEST(WallConfig, HeadlessTilesKeepTheirWindowPlacement) {
  // --display window opens windows where the file says, even for tiles the
  // file shows headless.
  const WallConfig w = parseWallConfig(replaced(kBase, R"({"column": 0, "row": 0})",
                                                R"({"column": 0, "row": 0, "position_px": [10, 20], "monitor": 2})"),
                                       "test.json");
  EXPECT_EQ(w.tiles[0].display.mode, DisplayMode::kHeadless);
  EXPECT_EQ(w.tiles[0].display.position_px[1], 20);
  EXPECT_EQ(w.tiles[0].display.monitor, 2);
}

TEST(WallConfig, DefaultTilesAreHeadlessRowMajor) {
  const WallConfig w = parseWallConfig(R"({"wall": {"bottom_left_m": [0,0,0], "bottom_right_m": [2,0,0],
      "top_left_m": [0,1,0], "columns": 2, "rows": 2, "tile_pixels": [64, 32]}})",
                                       "t.json");
  ASSERT_EQ(w.tileCount(), 4);
  EXPECT_EQ(w.tiles[3].column, 1);
  EXPECT_EQ(w.tiles[3].row, 1);
  EXPECT_EQ(w.tileAt(1, 0), 1);
}

// Two 1280x800 projectors on a 3.75 x 1.25 m wall (640 pixels a metre),
// overlapping by 0.25 m.
const char* kProjectors = R"({
  "wall": {"bottom_left_m": [0,0,0], "bottom_right_m": [3.75,0,0], "top_left_m": [0,1.25,0],
           "tile_pixels": [1280, 800], "blend": {"curve": 3, "gamma": 2.4, "black_lift": 0.002}},
  "tiles": [{"area_m": [1.75, 0, 3.75, 1.25], "rank": 1, "warp": {"homography": [1, 0, 0.01, 0, 1, 0, 0, 0, 1]}},
            {"area_m": [0, 0, 2.0, 1.25], "rank": 0, "blend_mask": "masks/left.png"}]
})";

TEST(WallConfig, ProjectorsArePlacedByTheirAreasOnTheWallsPixels) {
  const WallConfig w = parseWallConfig(kProjectors, "walls/two.json");
  EXPECT_EQ(w.layout, WallLayout::kAreas);
  EXPECT_EQ(w.wallWidthPx(), 2400);
  EXPECT_EQ(w.wallHeightPx(), 800);
  EXPECT_EQ(w.tileOffsetXPx(0), 0);
  EXPECT_EQ(w.tileOffsetXPx(1), 1120);
  EXPECT_EQ(w.tileOffsetYPx(1), 0);
  EXPECT_EQ(w.tileAt(0, 0), -1);
  EXPECT_EQ(w.tileLabel(1), "area 1.75..3.75 x 0.00..1.25 m");
  EXPECT_DOUBLE_EQ(w.blend.curve, 3.0);
  EXPECT_DOUBLE_EQ(w.blend.gamma, 2.4);
  EXPECT_DOUBLE_EQ(w.blend.black_lift, 0.002);
  EXPECT_EQ(w.tiles[0].blend_mask_path, "walls/masks/left.png");  // against the wall file's folder
  EXPECT_EQ(w.tiles[1].warp.kind, WarpConfig::Kind::kHomography);
  EXPECT_DOUBLE_EQ(w.tiles[1].warp.homography[2], 0.01);
  const TileRect r = w.tileRect(1);
  EXPECT_DOUBLE_EQ(r.u0, 1120.0 / 2400.0);
  EXPECT_DOUBLE_EQ(r.u1, 1.0);
  // An area a fraction of a pixel off the pixel grid is rounded to it.
  const WallConfig off =
      parseWallConfig(replaced(kProjectors, "[1.75, 0, 3.75, 1.25]", "[1.7496, 0, 3.7496, 1.25]"), "t.json");
  EXPECT_EQ(off.tileOffsetXPx(1), 1120);
}

TEST(WallConfig, RefusesProjectorWallsThatCannotBeDrawn) {
  const std::string grid_field = refusal(replaced(kProjectors, R"("tile_pixels")", R"("columns": 2, "tile_pixels")"));
  EXPECT_NE(grid_field.find("wall.columns: a wall whose tiles give their area_m has no grid"), std::string::npos)
      << grid_field;
  const std::string outside = refusal(replaced(kProjectors, "[1.75, 0, 3.75, 1.25]", "[1.8, 0, 3.8, 1.25]"));
  EXPECT_NE(outside.find("tiles[0].area_m: [1.8,0,3.8,1.25] is not a rectangle inside the wall"), std::string::npos)
      << outside;
  const std::string aspect = refusal(replaced(kProjectors, "[1.75, 0, 3.75, 1.25]", "[1.75, 0, 3.75, 1.0]"));
  EXPECT_NE(aspect.find("tiles[0].area_m: is 2.000000 m x 1.000000 m but its pixels are 1280x800"), std::string::npos)
      << aspect;
  const std::string density = refusal(replaced(kProjectors, "[1.75, 0, 3.75, 1.25]", "[2.15, 0, 3.75, 1.0]"));
  EXPECT_NE(density.find("tiles[0].area_m: has 800.000000 pixels a metre"), std::string::npos) << density;
  EXPECT_NE(density.find("the same pixel density within 1%"), std::string::npos) << density;
  const std::string mixed = refusal(replaced(kBase, R"({"column": 1, "row": 0, "display")",
                                             R"({"column": 1, "row": 0, "area_m": [0, 0, 1, 1], "display")"));
  EXPECT_NE(mixed.find("tiles[1].area_m: tiles[0] has none"), std::string::npos) << mixed;
  const std::string gamma = refusal(replaced(kProjectors, R"("gamma": 2.4)", R"("gamma": 0.5)"));
  EXPECT_NE(gamma.find("wall.blend.gamma: 0.5 is out of range; valid 1.0..4.0"), std::string::npos) << gamma;
  const std::string singular =
      refusal(replaced(kProjectors, "[1, 0, 0.01, 0, 1, 0, 0, 0, 1]", "[1, 0, 0, 2, 0, 0, 0, 0, 1]"));
  EXPECT_NE(singular.find("tiles[0].warp.homography: is singular"), std::string::npos) << singular;
  const std::string two_warps = refusal(replaced(kProjectors, R"("warp": {)", R"("warp": {"grid": "g.json", )"));
  EXPECT_NE(two_warps.find("tiles[0].warp: expected {\"homography\": [9 numbers]} or {\"grid\": \"file\"}"),
            std::string::npos)
      << two_warps;
}

}  // namespace
}  // namespace tessera
