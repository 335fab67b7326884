// Shared pieces of the ray tracers' tests: the plant's views, a wall of
// tiles, and how a ray-traced image agrees with the GL renderer's of the
// same scene, camera and frustum (the ray-traced tiles' figure of merit): at most 0.5%
// of the pixels differ by more than 0.05 (13/255 or more), and at most 1% by
// more than one step. Each comparison prints its figures: the pixels over
// the tolerance, those off by more than one step, the largest error, and
// how many of the differing pixels lie on an edge of either image (a
// neighbour 13/255 or more apart): there a pixel centre on or near a
// triangle's edge is covered by GL's rasterization rule and by the ray's
// hit test differently. With TESSERA_TEST_DUMP set, both images of every
// comparison are written into the working directory.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "common/camera.h"
#include "common/image.h"
#include "common/wall.h"
#include "image_io/image_io.h"
#include "tests/render/render_test_util.h"

namespace tessera::test {

// More than 0.05 of full scale: 13/255 or more.
constexpr int kToleranceSteps = 12;
// At most this share of a tile's pixels may exceed it.
constexpr double kToleranceShare = 0.005;
// Sharper, so that a shading error under the tolerance fails too (an
// ambient of 0.3 for 0.25 changes no pixel by more than 0.05): off the
// edges the images agree to the step (measured: at most 0.3% of the pixels
// of these scenes differ by more than 1/255, nearly all of them on edges).
constexpr double kOneStepShare = 0.01;

// Whether pixel (x, y) of `image` has a neighbour (of eight) more than
// kToleranceSteps apart in some channel.
inline bool onEdge(const RgbImage& image, int x, int y) {
  const std::uint8_t* p = image.row(y) + 3 * x;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= image.width || ny >= image.height) continue;
      const std::uint8_t* q = image.row(ny) + 3 * nx;
      for (int c = 0; c < 3; ++c) {
        if (std::abs(int(p[c]) - int(q[c])) > kToleranceSteps) return true;
      }
    }
  }
  return false;
}

struct Comparison {
  long long total = 0, differ = 0, over = 0, over_one = 0, over_on_edges = 0;
  int max_error = 0;
  double overShare() const { return total ? double(over) / double(total) : 0.0; }
  double overOneShare() const { return total ? double(over_one) / double(total) : 0.0; }
};

inline Comparison compare(const RgbImage& traced, const RgbImage& gl) {
  Comparison c;
  const test::Difference d = test::difference(traced, gl);
  c.total = static_cast<long long>(d.errors.size());
  c.differ = d.pixels_over(0);
  c.over = d.pixels_over(kToleranceSteps);
  c.over_one = d.pixels_over(1);
  c.max_error = d.max_error;
  for (int y = 0; y < gl.height && !d.errors.empty(); ++y) {
    for (int x = 0; x < gl.width; ++x) {
      if (d.errors[static_cast<std::size_t>(y) * gl.width + x] > kToleranceSteps) {
        c.over_on_edges += onEdge(gl, x, y) || onEdge(traced, x, y);
      }
    }
  }
  return c;
}

inline void dump(const std::string& name, const RgbImage& traced, const RgbImage& gl) {
  if (std::getenv("TESSERA_TEST_DUMP") == nullptr) return;
  std::string ignored;
  writeImage(name + "-traced.png", traced, ignored);
  writeImage(name + "-gl.png", gl, ignored);
}

// The comparison of one scene, printed and checked against the tolerance.
inline Comparison expectSameImage(const std::string& scene, const RgbImage& traced, const RgbImage& gl) {
  const Comparison c = compare(traced, gl);
  std::printf(
      "%-40s %6lld px: %4lld over 12/255 (%.3f%%, %lld on edges), %4lld over 1/255, %5lld differ, "
      "max %3d/255\n",
      scene.c_str(), c.total, c.over, 100.0 * c.overShare(), c.over_on_edges, c.over_one, c.differ, c.max_error);
  dump(scene, traced, gl);
  EXPECT_LE(c.overShare(), kToleranceShare)
      << scene << ": " << c.over << " of " << c.total << " pixels differ by more than 12/255";
  EXPECT_LE(c.overOneShare(), kOneStepShare)
      << scene << ": " << c.over_one << " of " << c.total << " pixels differ by more than 1/255";
  return c;
}

// On the plant's west main road, looking east at the pipe racks: a view
// full of near and far surfaces, the ground below the horizon.
inline Camera plantInterior(double fov_y_deg = 60.0) {
  Camera camera = lookAt({-92.0, -3.0, 6.0}, {-40.0, 0.0, 5.0}, {0.0, 0.0, 1.0}, fov_y_deg * kPi / 180.0);
  camera.near_m = 0.05;
  camera.far_m = 1000.0;
  return camera;
}

// Above the south-west corner of the site, looking across it.
inline Camera plantExterior() {
  Camera camera = lookAt({-70.0, -130.0, 60.0}, {0.0, -20.0, 0.0}, {0.0, 0.0, 1.0}, 50.0 * kPi / 180.0);
  camera.near_m = 0.1;
  camera.far_m = 2000.0;
  return camera;
}

inline WallConfig wallOf(int columns, int rows, int tile_w, int tile_h) {
  const std::string json = R"({"name": "test", "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [)" +
                           std::to_string(0.4 * columns) + R"(, 0, 0], "top_left_m": [0, )" +
                           std::to_string(0.4 * rows * tile_h / tile_w) + R"(, 0], "columns": )" +
                           std::to_string(columns) + R"(, "rows": )" + std::to_string(rows) + R"(, "tile_pixels": [)" +
                           std::to_string(tile_w) + ", " + std::to_string(tile_h) + R"(], "bezel_m": [0, 0]}})";
  return parseWallConfig(json, "test-wall.json");
}

}  // namespace tessera::test
