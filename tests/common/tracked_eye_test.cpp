// A tracked viewer and stereo eyes: every tile's frustum is the wall's
// rectangle seen from the eye, with exact expected values; the eyes of a
// stereo pair see a point on the screen's plane at one pixel and a point
// behind it apart by the parallax the eye separation gives.
#include <cmath>

#include <gtest/gtest.h>

#include "common/head_path.h"
#include "common/wall.h"

namespace tessera {
namespace {

constexpr double kEps = 1e-12;

// A 2 m x 1 m wall of two 200x200 tiles, its centre at (0, 0.5, 0) in the
// file's frame, facing +z; a camera at the origin looking down -z whose field
// of view puts the nominal eye 2 m before the wall (tan(fov/2) = 0.25).
WallConfig twoTiles() {
  return parseWallConfig(R"({"wall": {"bottom_left_m": [-1, 0, 0], "bottom_right_m": [1, 0, 0],
      "top_left_m": [-1, 1, 0], "columns": 2, "rows": 1, "tile_pixels": [200, 200]}})",
                         "two_tiles.json");
}

Camera viewer() {
  Camera c;
  c.fov_y_rad = 2.0 * std::atan(0.25);
  c.near_m = 1.0;
  c.far_m = 100.0;
  return c;
}

TEST(TrackedEye, UntrackedMonoIsTheViewerItself) {
  const WallConfig wall = twoTiles();
  const Camera v = viewer();
  const Camera e = eyeCamera(wall, v, nullptr, Eye::kMono);
  EXPECT_FALSE(e.off_axis);
  EXPECT_EQ(e.position, v.position);
  EXPECT_NEAR(nominalEye(wall, v).z, 2.0, kEps);
  // The nominal eye as a head gives the untracked frusta.
  HeadPose nominal;
  nominal.position = {0.0, 0.5, 2.0};
  for (int t = 0; t < 2; ++t) {
    const Frustum a = tileFrustum(wall, v, t), b = tileFrustum(wall, eyeCamera(wall, v, &nominal, Eye::kMono), t);
    EXPECT_NEAR(a.left, b.left, kEps);
    EXPECT_NEAR(a.right, b.right, kEps);
    EXPECT_NEAR(a.bottom, b.bottom, kEps);
    EXPECT_NEAR(a.top, b.top, kEps);
  }
}

TEST(TrackedEye, AHeadOffCentreSeesEachTileFromWhereItIs) {
  const WallConfig wall = twoTiles();
  HeadPose head;
  head.position = {0.3, 0.7, 2.0};  // in the wall's frame: (0.3, 0.2, 2.0)
  const Camera e = eyeCamera(wall, viewer(), &head, Eye::kMono);
  EXPECT_TRUE(e.off_axis);
  EXPECT_NEAR(e.eye_wall_m.x, 0.3, kEps);
  EXPECT_NEAR(e.eye_wall_m.y, 0.2, kEps);
  EXPECT_NEAR(e.eye_wall_m.z, 2.0, kEps);
  // The eye moved 0.3 m right and 0.2 m up of the nominal eye, in the world too.
  EXPECT_NEAR(e.position.x, 0.3, kEps);
  EXPECT_NEAR(e.position.y, 0.2, kEps);
  EXPECT_NEAR(e.position.z, 0.0, kEps);
  // At near 1 m and 2 m from the wall: the left tile spans x = -1..0 and
  // y = -0.5..0.5 of the wall's frame, seen from (0.3, 0.2).
  const Frustum left = tileFrustum(wall, e, 0);
  EXPECT_NEAR(left.left, -0.65, kEps);
  EXPECT_NEAR(left.right, -0.15, kEps);
  EXPECT_NEAR(left.bottom, -0.35, kEps);
  EXPECT_NEAR(left.top, 0.15, kEps);
  const Frustum right = tileFrustum(wall, e, 1);
  EXPECT_NEAR(right.left, -0.15, kEps);
  EXPECT_NEAR(right.right, 0.35, kEps);
  // Closer to the wall, the same tile fills a wider angle.
  head.position = {0.3, 0.7, 1.0};
  const Frustum near = tileFrustum(wall, eyeCamera(wall, viewer(), &head, Eye::kMono), 0);
  EXPECT_NEAR(near.left, -1.3, kEps);
  EXPECT_NEAR(near.right, -0.3, kEps);
}

TEST(TrackedEye, AHeadAtOrBehindTheScreenIsHeldBeforeIt) {
  const WallConfig wall = twoTiles();
  HeadPose head;
  head.position = {0.0, 0.5, -3.0};
  const Camera e = eyeCamera(wall, viewer(), &head, Eye::kMono);
  EXPECT_NEAR(e.eye_wall_m.z, kMinEyeDistance * 1.0, kEps);
  const Frustum f = tileFrustum(wall, e, 0);
  EXPECT_TRUE(std::isfinite(f.left) && f.left < f.right);
}

// Where a world point appears in the whole wall's 400x200 image seen by `eye`.
glm::dvec2 wallPixel(const WallConfig& wall, const Camera& eye, const glm::dvec3& world) {
  const Frustum f = pixelRectFrustum(wall, eye, 0, 0, wall.wallWidthPx(), wall.wallHeightPx());
  const glm::dvec3 p = glm::inverse(eye.orientation) * (world - eye.position);
  const double x = p.x * f.near_m / -p.z, y = p.y * f.near_m / -p.z;
  return {(x - f.left) / (f.right - f.left) * wall.wallWidthPx(),
          (f.top - y) / (f.top - f.bottom) * wall.wallHeightPx()};
}

TEST(TrackedEye, StereoEyesMeetOnTheScreenAndPartByTheParallaxBehindIt) {
  WallConfig wall = twoTiles();
  wall.eye_separation_m = 0.064;
  const Camera v = viewer();
  const Camera left = eyeCamera(wall, v, nullptr, Eye::kLeft), right = eyeCamera(wall, v, nullptr, Eye::kRight);
  EXPECT_NEAR(right.position.x - left.position.x, 0.064, kEps);
  // A point on the screen's plane (2 m ahead): the same pixel for both eyes.
  const glm::dvec3 on_screen{0.1, 0.05, -2.0};
  const glm::dvec2 a = wallPixel(wall, left, on_screen), b = wallPixel(wall, right, on_screen);
  EXPECT_NEAR(a.x, b.x, 1e-9);
  EXPECT_NEAR(a.y, b.y, 1e-9);
  // 2 m behind the screen: apart by 0.064 * 2 / 4 = 0.032 m on it, 6.4 pixels at 200 a metre,
  // the right eye's to the right (uncrossed).
  const glm::dvec3 behind{0.1, 0.05, -4.0};
  const glm::dvec2 c = wallPixel(wall, left, behind), d = wallPixel(wall, right, behind);
  EXPECT_NEAR(d.x - c.x, 6.4, 1e-9);
  EXPECT_NEAR(d.y, c.y, 1e-9);
  // 1 m before the screen: crossed, 0.064 * -1 / 1 = -0.064 m, -12.8 pixels.
  const glm::dvec3 before{0.1, 0.05, -1.0};
  EXPECT_NEAR(wallPixel(wall, right, before).x - wallPixel(wall, left, before).x, -12.8, 1e-9);
}

TEST(TrackedEye, ATurnedHeadPutsItsEyesAlongItsOwnRight) {
  WallConfig wall = twoTiles();
  wall.eye_separation_m = 0.064;
  HeadPose head;
  head.position = {0.0, 0.5, 2.0};
  // Rolled 90 degrees about the view axis: the right eye is above the left.
  head.orientation = glm::angleAxis(glm::radians(90.0), glm::dvec3(0.0, 0.0, 1.0));
  const Camera l = eyeCamera(wall, viewer(), &head, Eye::kLeft), r = eyeCamera(wall, viewer(), &head, Eye::kRight);
  EXPECT_NEAR(r.eye_wall_m.y - l.eye_wall_m.y, 0.064, 1e-12);
  EXPECT_NEAR(r.eye_wall_m.x - l.eye_wall_m.x, 0.0, 1e-12);
}

TEST(TrackedEye, StereoPairsShareAGridCellAndNothingElseDoes) {
  const char* pair = R"({"wall": {"bottom_left_m": [0,0,0], "bottom_right_m": [1.25,0,0], "top_left_m": [0,1,0],
      "columns": 1, "rows": 1, "tile_pixels": [320, 256], "stereo": {"eye_separation_m": 0.07}},
      "tiles": [{"column": 0, "row": 0, "eye": "left"}, {"column": 0, "row": 0, "eye": "right"}]})";
  const WallConfig w = parseWallConfig(pair, "pair.json");
  EXPECT_EQ(w.tileCount(), 2);
  EXPECT_EQ(w.tiles[0].eye, Eye::kLeft);
  EXPECT_EQ(w.tiles[1].eye, Eye::kRight);
  EXPECT_DOUBLE_EQ(w.eye_separation_m, 0.07);
  const auto refusal = [](std::string text) {
    try {
      parseWallConfig(text, "pair.json");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  std::string same(pair);
  same.replace(same.rfind("\"right\""), 7, "\"left\"");
  EXPECT_NE(refusal(same).find("tiles[1]: overlaps tiles[0]"), std::string::npos) << refusal(same);
  std::string alone(pair);
  const std::string second = R"(, {"column": 0, "row": 0, "eye": "right"})";
  alone.replace(alone.find(second), second.size(), "");
  EXPECT_NE(refusal(alone).find("tiles[0].eye: is the only tile at column 0, row 0"), std::string::npos)
      << refusal(alone);
  std::string bad(pair);
  bad.replace(bad.find("\"left\""), 6, "\"middle\"");
  EXPECT_NE(refusal(bad).find("tiles[0].eye: \"middle\" is not an eye"), std::string::npos) << refusal(bad);
}

TEST(TrackedEye, StereoLayoutsAreRefusedWhereTheyCannotWork) {
  const auto refusal = [](const std::string& tile) {
    try {
      parseWallConfig(R"({"wall": {"bottom_left_m": [0,0,0], "bottom_right_m": [1.25,0,0], "top_left_m": [0,1,0],
          "columns": 1, "rows": 1, "tile_pixels": [320, 256]}, "tiles": [{"column": 0, "row": 0, )" +
                          tile + "}]}",
                      "layout.json");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(refusal(R"("stereo_layout": "side_by_side")"), "(accepted)");
  EXPECT_EQ(refusal(R"("stereo_layout": "quad_buffer", "warp": {"homography": [1,0,0,0,1,0,0,0,1]})"), "(accepted)");
  EXPECT_NE(refusal(R"("eye": "left", "stereo_layout": "top_bottom")").find("shows both eyes; drop its \"eye\""),
            std::string::npos);
  EXPECT_NE(refusal(R"("warp": {"homography": [1,0,0,0,1,0,0,0,1]}, "stereo_layout": "side_by_side")")
                .find("has no final pass"),
            std::string::npos);
  EXPECT_NE(refusal(R"("stereo_layout": "anaglyph")").find("\"anaglyph\" is not a stereo layout"), std::string::npos);

  // A tile for both eyes over one eye of a stereo pair of projectors.
  const std::string overlapping = R"({"wall": {"bottom_left_m": [0,0,0], "bottom_right_m": [3,0,0],
      "top_left_m": [0,1,0], "tile_pixels": [200, 100]}, "tiles": [{"area_m": [0, 0, 2, 1], "eye": "left"},
      {"area_m": [0, 0, 2, 1], "eye": "right"}, {"area_m": [1, 0, 3, 1]}]})";
  std::string why;
  try {
    parseWallConfig(overlapping, "mixed.json");
  } catch (const ConfigError& e) {
    why = e.what();
  }
  EXPECT_NE(why.find("tiles[2].area_m: overlaps tiles[0], one eye of a stereo pair"), std::string::npos) << why;
}

TEST(HeadPath, SamplesBetweenKeysAndHoldsBeyondThem) {
  const HeadPath p =
      HeadPath::parse("# t x y z [qw qx qy qz]\n0 0 1.5 2\n2 1 1.5 1  0.7071067811865476 0 0.7071067811865476 0\n",
                      "h.path");
  ASSERT_EQ(p.samples().size(), 2u);
  EXPECT_NEAR(p.sample(1.0).position.x, 0.5, kEps);
  EXPECT_NEAR(p.sample(1.0).position.z, 1.5, kEps);
  EXPECT_EQ(p.sample(-5).position, p.samples().front().pose.position);
  EXPECT_EQ(p.sample(9).position, p.samples().back().pose.position);
  // Half way, half the 90-degree turn about +y.
  const glm::dvec3 r = p.sample(1.0).orientation * glm::dvec3(1, 0, 0);
  EXPECT_NEAR(r.x, std::cos(glm::radians(45.0)), 1e-9);
  EXPECT_NEAR(r.z, -std::sin(glm::radians(45.0)), 1e-9);
  const auto refusal = [](const std::string& text) {
    try {
      HeadPath::parse(text, "h.path");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(refusal("0 0 0 0\n0 1 1 1\n").find("h.path:2: time 0.000000 is not after"), std::string::npos);
  EXPECT_NE(refusal("0 0 0\n").find("h.path:1: expected x y z"), std::string::npos);
  EXPECT_NE(refusal("0 0 0 2e4\n").find("beyond +-1e4 m"), std::string::npos);
  EXPECT_NE(refusal("0 a 0 0\n").find("h.path:1: not a number"), std::string::npos);
  EXPECT_NE(refusal("# nothing\n").find("no head samples"), std::string::npos);
}

}  // namespace
}  // namespace tessera
