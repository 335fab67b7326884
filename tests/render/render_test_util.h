// Shared pieces of the headless GL tests of render/: a fixture that
// makes a context (or skips), small hand-made meshes, cameras, and image
// differences counted per pixel.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/camera.h"
#include "common/image.h"
#include "common/mesh.h"
#include "image_io/image_io.h"
#include "render/platform.h"

namespace tessera::test {

constexpr double kPi = 3.14159265358979323846;
// The renderers' sky, 0.10/0.12/0.15 in RGBA8.
constexpr int kSky[3] = {26, 31, 38};

class GlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    platform_ = makeHeadlessPlatform();
    std::string error;
    if (!platform_->init(1, 1, error)) {
      GTEST_SKIP() << "no headless OpenGL 4.5 core context (" << error << "); GL tests skipped";
    }
  }
  std::unique_ptr<Platform> platform_;
};

// How two images of equal size differ, per pixel (largest channel error).
struct Difference {
  std::vector<int> errors;  // per pixel, in 1/255 steps
  int max_error = 0;
  ImageDifference stats;  // compareImages: PSNR, RMS
  long long pixels_over(int steps) const {
    return std::count_if(errors.begin(), errors.end(), [steps](int e) { return e > steps; });
  }
};

inline Difference difference(const RgbImage& a, const RgbImage& b) {
  Difference d;
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  if (a.width != b.width || a.height != b.height) return d;
  for (std::size_t i = 0; i < a.pixels.size(); i += 3) {
    int worst = 0;
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(int(a.pixels[i + c]) - int(b.pixels[i + c])));
    d.errors.push_back(worst);
    d.max_error = std::max(d.max_error, worst);
  }
  std::string error;
  EXPECT_TRUE(compareImages(a, b, 0.5 / 255.0, d.stats, error)) << error;
  return d;
}

inline double skyShare(const RgbImage& image) {
  long long sky = 0;
  for (std::size_t i = 0; i < image.pixels.size(); i += 3) {
    sky += std::abs(image.pixels[i] - kSky[0]) <= 1 && std::abs(image.pixels[i + 1] - kSky[1]) <= 1 &&
           std::abs(image.pixels[i + 2] - kSky[2]) <= 1;
  }
  return image.pixels.empty() ? 1.0 : double(sky) / (image.pixels.size() / 3);
}

// An axis-aligned rectangle facing +Z at height z.
inline void addQuadZ(Mesh& mesh, glm::dvec3 center, double half_w, double half_h, Rgba8 color) {
  const std::uint32_t base = static_cast<std::uint32_t>(mesh.positions.size());
  mesh.positions.push_back(center + glm::dvec3(-half_w, -half_h, 0.0));
  mesh.positions.push_back(center + glm::dvec3(half_w, -half_h, 0.0));
  mesh.positions.push_back(center + glm::dvec3(half_w, half_h, 0.0));
  mesh.positions.push_back(center + glm::dvec3(-half_w, half_h, 0.0));
  for (int i = 0; i < 4; ++i) {
    mesh.normals.push_back(glm::vec3(0.0f, 0.0f, 1.0f));
    mesh.colors.push_back(color);
  }
  mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

// Two quads facing the eye of `camera` (at the origin, looking down -Z) at
// distance d: a red one over the left half of a view of `aspect`, and a
// green one 0.1% of d behind it over the whole view, listed first so that
// the draw order alone would show it on top.
inline Mesh quadsAThousandthApart(const Camera& camera, double aspect, double d) {
  const double half_h = d * std::tan(camera.fov_y_rad * 0.5), half_w = half_h * aspect;
  Mesh mesh;
  addQuadZ(mesh, {0.0, 0.0, -1.001 * d}, 2.0 * half_w * 1.001, 2.0 * half_h * 1.001, {40, 220, 40, 255});
  addQuadZ(mesh, {-half_w, 0.0, -d}, half_w, 2.0 * half_h, {220, 40, 40, 255});
  return mesh;
}

// A closed box: 12 triangles, per-face normals and colour.
inline void addBox(Mesh& mesh, glm::dvec3 lo, glm::dvec3 hi, Rgba8 color) {
  const glm::dvec3 c[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                           {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
  const int faces[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};
  const glm::vec3 normals[6] = {{0, 0, -1}, {0, 0, 1}, {0, -1, 0}, {0, 1, 0}, {1, 0, 0}, {-1, 0, 0}};
  for (int f = 0; f < 6; ++f) {
    const std::uint32_t base = static_cast<std::uint32_t>(mesh.positions.size());
    for (int k = 0; k < 4; ++k) {
      mesh.positions.push_back(c[faces[f][k]]);
      mesh.normals.push_back(normals[f]);
      mesh.colors.push_back(color);
    }
    mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }
}

inline void append(Mesh& to, const Mesh& from) {
  const std::uint32_t base = static_cast<std::uint32_t>(to.positions.size());
  to.positions.insert(to.positions.end(), from.positions.begin(), from.positions.end());
  to.normals.insert(to.normals.end(), from.normals.begin(), from.normals.end());
  to.colors.insert(to.colors.end(), from.colors.begin(), from.colors.end());
  for (std::uint32_t i : from.indices) to.indices.push_back(base + i);
}

// A camera at `eye` looking down -Z (orientation identity), world +Y up.
inline Camera cameraLookingDownZ(glm::dvec3 eye, double near_m, double far_m, double fov_y_deg = 50.0) {
  Camera camera;
  camera.position = eye;
  camera.fov_y_rad = fov_y_deg * kPi / 180.0;
  camera.near_m = near_m;
  camera.far_m = far_m;
  return camera;
}

inline Frustum symmetricFrustum(const Camera& camera, double aspect) {
  Frustum f;
  f.near_m = camera.near_m;
  f.far_m = camera.far_m;
  f.top = camera.near_m * std::tan(camera.fov_y_rad * 0.5);
  f.bottom = -f.top;
  f.right = f.top * aspect;
  f.left = -f.right;
  return f;
}

}  // namespace tessera::test
