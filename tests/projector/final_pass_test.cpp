// The final pass: blended projectors add up in light to the unblended
// picture, the identity warp is exact, a homography and a grid move the
// picture where they must, a mask multiplies.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "image_io/image_io.h"
#include "projector/final_pass.h"
#include "tests/common/test_dir.h"
#include "tests/projector/projector_walls.h"

namespace tessera {
namespace {

RgbImage randomPicture(int width, int height, unsigned seed) {
  RgbImage image(width, height);
  std::mt19937 random(seed);
  for (auto& p : image.pixels) p = static_cast<std::uint8_t>(random() & 255);
  return image;
}

RgbImage crop(const RgbImage& image, int x0, int y0, int width, int height) {
  RgbImage out(width, height);
  for (int y = 0; y < height; ++y) {
    std::copy(image.row(y0 + y) + 3 * x0, image.row(y0 + y) + 3 * (x0 + width), out.row(y));
  }
  return out;
}

// Every tile's projected image summed in light at its place on the wall.
std::vector<double> wallLight(const WallConfig& wall, const RgbImage& picture, double gamma, bool blended) {
  std::vector<double> light(static_cast<std::size_t>(wall.wallWidthPx()) * wall.wallHeightPx() * 3, 0.0);
  for (int t = 0; t < wall.tileCount(); ++t) {
    const int x0 = wall.tileOffsetXPx(t), y0 = wall.tileOffsetYPx(t);
    RgbImage tile = crop(picture, x0, y0, wall.tile_width_px, wall.tile_height_px);
    if (blended) {
      FinalPass pass;
      std::string error;
      EXPECT_TRUE(pass.init(wall, t, error)) << error;
      EXPECT_TRUE(pass.active());
      tile = pass.apply(tile);
    }
    for (int y = 0; y < tile.height; ++y) {
      for (int i = 0; i < tile.width * 3; ++i) {
        light[(static_cast<std::size_t>(y0 + y) * wall.wallWidthPx() + x0) * 3 + i] +=
            std::pow(tile.row(y)[i] / 255.0, gamma);
      }
    }
  }
  return light;
}

TEST(FinalPass, BlendedProjectorsAddUpInLightToTheUnblendedPicture) {
  for (const char* blend : {R"({"curve": 2, "gamma": 2.2})", R"({"curve": 1, "gamma": 1.8})"}) {
    SCOPED_TRACE(blend);
    const WallConfig wall = test::twoProjectors(blend);
    const double gamma = wall.blend.gamma;
    const RgbImage picture = randomPicture(wall.wallWidthPx(), wall.wallHeightPx(), 7);
    const std::vector<double> light = wallLight(wall, picture, gamma, true);
    double worst = 0.0;
    for (std::size_t i = 0; i < light.size(); ++i) {
      // Back to values: within one step of the picture's (each projector
      // rounds its own value to a step).
      worst = std::max(worst, std::abs(255.0 * std::pow(light[i], 1.0 / gamma) - picture.pixels[i]));
    }
    EXPECT_LT(worst, 1.0);
    // Without the blend the overlap (wall pixels 140..199) gets twice the light.
    const std::vector<double> unblended = wallLight(wall, picture, gamma, false);
    double sum = 0.0, expected = 0.0;
    for (int y = 0; y < wall.wallHeightPx(); ++y) {
      for (int x = 140; x < 200; ++x) {
        for (int k = 0; k < 3; ++k) {
          const std::size_t i = (static_cast<std::size_t>(y) * wall.wallWidthPx() + x) * 3 + k;
          sum += unblended[i];
          expected += std::pow(picture.pixels[i] / 255.0, gamma);
        }
      }
    }
    EXPECT_NEAR(sum / expected, 2.0, 1e-9);
  }
}

TEST(FinalPass, BlackLiftRaisesTheSinglyLitPartsToTheOverlapsBlack) {
  const double black = 0.004;
  const WallConfig wall = test::twoProjectors(R"({"black_lift": 0.004})");
  const RgbImage picture(wall.wallWidthPx(), wall.wallHeightPx(), 0);
  const std::vector<double> light = wallLight(wall, picture, wall.blend.gamma, true);
  // Each projector also shows its own black wherever it lights: one black
  // outside the overlap, two inside. With the lift, two everywhere (to the
  // rounding of a dark value: a step near 0.03 is 0.0005 of light).
  for (int x = 0; x < wall.wallWidthPx(); ++x) {
    const bool overlap = x >= 140 && x < 200;
    const double seen = light[(80 * static_cast<std::size_t>(wall.wallWidthPx()) + x) * 3] + (overlap ? 2 : 1) * black;
    EXPECT_NEAR(seen, 2 * black, 3e-4) << x;
  }
}

// Writes a grid file of `columns` x `rows` points, each the source (u(s, t), v(s, t)).
template <typename F>
std::string writeGrid(const std::filesystem::path& dir, int columns, int rows, F source) {
  const std::string path = (dir / "grid.json").string();
  std::ofstream out(path);
  out << "{\"columns\": " << columns << ", \"rows\": " << rows << ", \"uv\": [";
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < columns; ++i) {
      double u = 0, v = 0;
      source(static_cast<double>(i) / (columns - 1), static_cast<double>(j) / (rows - 1), u, v);
      out << (i + j ? ", " : "") << "[" << u << ", " << v << "]";
    }
  }
  out << "]}";
  return path;
}

WallConfig oneTile(const std::string& tile_fields) {
  return parseWallConfig(R"({"wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [1.6, 0, 0],
    "top_left_m": [0, 1.0, 0], "columns": 1, "rows": 1, "tile_pixels": [160, 100]},
    "tiles": [{"column": 0, "row": 0, )" +
                             tile_fields + "}]}",
                         "one_tile.json");
}

TEST(FinalPass, TheIdentityWarpIsExact) {
  test::TestDir dir("final_pass");
  const RgbImage picture = randomPicture(160, 100, 3);
  const std::string grid = writeGrid(dir.path, 17, 9, [](double s, double t, double& u, double& v) {
    u = s;
    v = t;
  });
  for (const std::string& warp : {std::string(R"("warp": {"homography": [1, 0, 0, 0, 1, 0, 0, 0, 1]})"),
                                  std::string(R"("warp": {"homography": [2, 0, 0, 0, 2, 0, 0, 0, 2]})"),
                                  R"("warp": {"grid": ")" + grid + "\"}"}) {
    SCOPED_TRACE(warp);
    FinalPass pass;
    std::string error;
    ASSERT_TRUE(pass.init(oneTile(warp), 0, error)) << error;
    EXPECT_EQ(pass.apply(picture).pixels, picture.pixels);
  }
  // Not the identity: a fifth of a pixel to the right changes pixels.
  FinalPass shifted;
  std::string error;
  ASSERT_TRUE(shifted.init(oneTile(R"("warp": {"homography": [1, 0, 0.00125, 0, 1, 0, 0, 0, 1]})"), 0, error));
  EXPECT_TRUE(shifted.active());
  EXPECT_NE(shifted.apply(picture).pixels, picture.pixels);
}

// The homography taking the unit square's corners (0,0), (1,0), (1,1), (0,1)
// to q[0..3] (Heckbert's projective mapping), row-major.
std::array<double, 9> squareToQuad(const double q[4][2]) {
  const double dx1 = q[1][0] - q[2][0], dx2 = q[3][0] - q[2][0], dx3 = q[0][0] - q[1][0] + q[2][0] - q[3][0];
  const double dy1 = q[1][1] - q[2][1], dy2 = q[3][1] - q[2][1], dy3 = q[0][1] - q[1][1] + q[2][1] - q[3][1];
  const double den = dx1 * dy2 - dx2 * dy1;
  const double g = (dx3 * dy2 - dx2 * dy3) / den, h = (dx1 * dy3 - dx3 * dy1) / den;
  return {q[1][0] - q[0][0] + g * q[1][0],
          q[3][0] - q[0][0] + h * q[3][0],
          q[0][0],
          q[1][1] - q[0][1] + g * q[1][1],
          q[3][1] - q[0][1] + h * q[3][1],
          q[0][1],
          g,
          h,
          1.0};
}

std::array<double, 9> inverse(const std::array<double, 9>& m) {
  const double a = m[0], b = m[1], c = m[2], d = m[3], e = m[4], f = m[5], g = m[6], h = m[7], i = m[8];
  const double det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
  return {(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det,
          (f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det,
          (d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det};
}

TEST(FinalPass, AHomographyMovesThePicturesCornersWhereTheyMust) {
  // The picture: grey, with a square of its own colour at each corner.
  const std::uint8_t colours[4][3] = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {255, 255, 0}};
  RgbImage picture(160, 100, 128);
  for (int k = 0; k < 4; ++k) {
    const int x0 = (k == 1 || k == 2) ? 160 - 12 : 0, y0 = k >= 2 ? 100 - 12 : 0;
    for (int y = y0; y < y0 + 12; ++y) {
      for (int x = x0; x < x0 + 12; ++x) std::copy(colours[k], colours[k] + 3, picture.row(y) + 3 * x);
    }
  }
  // Where the projector must show the corners (0,0), (1,0), (1,1), (0,1).
  const double quad[4][2] = {{0.10, 0.05}, {0.85, 0.15}, {0.95, 0.90}, {0.05, 0.80}};
  const std::array<double, 9> to_source = inverse(squareToQuad(quad));
  std::string warp = R"("warp": {"homography": [)";
  for (int i = 0; i < 9; ++i) warp += (i ? ", " : "") + std::to_string(to_source[i]);
  warp += "]}";
  FinalPass pass;
  std::string error;
  ASSERT_TRUE(pass.init(oneTile(warp), 0, error)) << error;
  const RgbImage shown = pass.apply(picture);
  const double centre[2] = {0.4875 * 160, 0.475 * 100};
  for (int k = 0; k < 4; ++k) {
    SCOPED_TRACE(k);
    const double cx = quad[k][0] * 160, cy = quad[k][1] * 100;
    // Three pixels from the corner towards the quad's middle: the corner's colour.
    const double dx = centre[0] - cx, dy = centre[1] - cy, len = std::hypot(dx, dy);
    const int ix = static_cast<int>(cx + 3 * dx / len), iy = static_cast<int>(cy + 3 * dy / len);
    const std::uint8_t* p = shown.row(iy) + 3 * ix;
    EXPECT_EQ(p[0], colours[k][0]);
    EXPECT_EQ(p[1], colours[k][1]);
    EXPECT_EQ(p[2], colours[k][2]);
    // Three pixels outside the corner: nothing (black).
    const int ox = static_cast<int>(cx - 3 * dx / len), oy = static_cast<int>(cy - 3 * dy / len);
    const std::uint8_t* q = shown.row(oy) + 3 * ox;
    EXPECT_EQ(q[0] + q[1] + q[2], 0);
  }
  // The middle of the output shows the picture's grey.
  EXPECT_EQ(shown.row(50)[3 * 80], 128);
}

TEST(FinalPass, AGridWarpFollowsItsPoints) {
  test::TestDir dir("final_pass");
  // A mirror: output point s shows source point 1 - s.
  const std::string grid = writeGrid(dir.path, 5, 3, [](double s, double t, double& u, double& v) {
    u = 1.0 - s;
    v = t;
  });
  const RgbImage picture = randomPicture(160, 100, 5);
  FinalPass pass;
  std::string error;
  ASSERT_TRUE(pass.init(oneTile(R"("warp": {"grid": ")" + grid + "\"}"), 0, error)) << error;
  const RgbImage shown = pass.apply(picture);
  for (int y = 0; y < 100; ++y) {
    for (int x = 0; x < 160; ++x) {
      for (int k = 0; k < 3; ++k) ASSERT_EQ(shown.row(y)[3 * x + k], picture.row(y)[3 * (159 - x) + k]);
    }
  }
}

TEST(FinalPass, ABlendMaskMultipliesThePixels) {
  test::TestDir dir("final_pass");
  RgbImage mask(160, 100);
  for (int y = 0; y < 100; ++y) {
    for (int x = 0; x < 160; ++x) std::fill(mask.row(y) + 3 * x, mask.row(y) + 3 * x + 3, static_cast<std::uint8_t>(x));
  }
  const std::string path = (dir.path / "mask.png").string();
  std::string error;
  ASSERT_TRUE(writeImage(path, mask, error)) << error;
  FinalPass pass;
  ASSERT_TRUE(pass.init(oneTile(R"("blend_mask": ")" + path + "\""), 0, error)) << error;
  const RgbImage shown = pass.apply(RgbImage(160, 100, 200));
  EXPECT_EQ(shown.row(10)[0], 0);
  EXPECT_EQ(shown.row(10)[3 * 51], 40);    // 200 * 51 / 255
  EXPECT_EQ(shown.row(10)[3 * 159], 125);  // 200 * 159 / 255 = 124.7

  // Refused: a mask of the wrong size, a missing file; each names the file.
  RgbImage small(80, 50);
  ASSERT_TRUE(writeImage(path, small, error)) << error;
  FinalPass wrong;
  EXPECT_FALSE(wrong.init(oneTile(R"("blend_mask": ")" + path + "\""), 0, error));
  EXPECT_NE(error.find("mask.png: the blend mask is 80x50 pixels; the tile is 160x100"), std::string::npos) << error;
  FinalPass missing;
  EXPECT_FALSE(missing.init(oneTile(R"("warp": {"grid": "/nonexistent/grid.json"})"), 0, error));
  EXPECT_NE(error.find("/nonexistent/grid.json: cannot open"), std::string::npos) << error;
}

}  // namespace
}  // namespace tessera
