// The ray tracer's image against SceneRenderer's (EGL surfaceless,
// llvmpipe) of the same mesh, camera and frustum: the plant inside and
// outside, a mesh of vertex colours, a mesh without normals or colours, the
// plant 1e7 m from the origin, near 1e-3 / far 1e7, near and far planes
// that cut the scene, fields of view of 1 and 170 degrees, every tile of a
// 2x2 and a 16x1 wall, back faces culled and drawn. Tolerance (the
// ray-traced tiles' figure of merit): at most 0.5% of the pixels differ by
// more than 0.05 (13/255 or more). Each comparison prints its figures: the
// pixels over the tolerance, those off by more than one step (at most 1%
// may be), the largest error, and how many of the differing pixels lie on an edge of either
// image (a neighbour 13/255 or more apart): there a pixel centre on or near
// a triangle's edge is covered by GL's rasterization rule and by the ray's
// hit test differently. A negative control in each wall test: the tile
// beside the one traced must fail the comparison.
// Tests that compare with GL skip when no OpenGL 4.5 core context can be
// made; the rest run everywhere.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "common/camera.h"
#include "common/image.h"
#include "common/mesh.h"
#include "common/wall.h"
#include "image_io/image_io.h"
#include "input/plant_generator.h"
#include "raytrace/mesh_tracer.h"
#include "render/back_faces.h"
#include "render/scene_renderer.h"
#include "tests/raytrace/trace_test_util.h"
#include "tests/render/render_test_util.h"

namespace tessera {
namespace {

using test::compare;
using test::Comparison;
using test::expectSameImage;
using test::kPi;
using test::kToleranceShare;
using test::kToleranceSteps;
using test::plantExterior;
using test::plantInterior;
using test::wallOf;

RgbImage traceImage(const Mesh& mesh, const Camera& camera, const Frustum& frustum, int w, int h, bool cull = false,
                    int threads = 2) {
  MeshTracerOptions options;
  options.threads = threads;
  MeshTracer tracer(options);
  std::string error;
  EXPECT_TRUE(tracer.init(w, h, error)) << error;
  EXPECT_TRUE(tracer.setMesh(mesh, error)) << error;
  tracer.setCullBackFaces(cull);
  const TraceStats stats = tracer.draw(camera, frustum);
  EXPECT_EQ(stats.rays, static_cast<std::uint64_t>(w) * h);
  return tracer.image();
}

RgbImage glImage(const Mesh& mesh, const Camera& camera, const Frustum& frustum, int w, int h, bool cull = false) {
  SceneRenderer renderer;
  std::string error;
  EXPECT_TRUE(renderer.init(w, h, error)) << error;
  renderer.setMesh(mesh);
  renderer.setBackFaces(cull ? BackFaces::kCull : BackFaces::kDraw);
  renderer.draw(camera, frustum);
  return renderer.readback();
}

const Mesh& plant() {
  static const Mesh mesh = [] {
    PlantOptions options;
    options.target_triangles = 40000;
    options.seed = 3;
    return generatePlant(options);
  }();
  return mesh;
}

Mesh shifted(const Mesh& mesh, glm::dvec3 offset) {
  Mesh out = mesh;
  for (glm::dvec3& p : out.positions) p += offset;
  return out;
}

class MeshTracerTest : public test::GlTest {};

TEST_F(MeshTracerTest, PlantInsideAndOutsideIsTheGlImage) {
  const int w = 320, h = 256;
  std::printf("plant: %zu triangles\n", plant().triangleCount());
  const Camera inside = plantInterior();
  const Frustum inside_frustum = test::symmetricFrustum(inside, double(w) / h);
  const RgbImage traced_inside = traceImage(plant(), inside, inside_frustum, w, h);
  const RgbImage gl_inside = glImage(plant(), inside, inside_frustum, w, h);
  EXPECT_LT(test::skyShare(gl_inside), 0.5);
  expectSameImage("plant inside", traced_inside, gl_inside);

  const Camera outside = plantExterior();
  const Frustum outside_frustum = test::symmetricFrustum(outside, double(w) / h);
  const RgbImage gl_outside = glImage(plant(), outside, outside_frustum, w, h);
  EXPECT_LT(test::skyShare(gl_outside), 0.5);
  expectSameImage("plant outside", traceImage(plant(), outside, outside_frustum, w, h), gl_outside);
  // A negative control: the interior's image against the exterior's.
  EXPECT_GT(compare(traced_inside, gl_outside).overShare(), 10 * kToleranceShare);
}

// A height field whose every vertex has its own colour: the colours of a
// triangle's corners are lit one by one and interpolated across it. Smooth,
// with no coplanar faces, so the images agree to the bit off the edges:
// measured, 18 of 49152 pixels differ at all (by one step); with normals
// not quantized as the GL vertex stores them, 1931 would.
TEST_F(MeshTracerTest, VertexColoursAreInterpolatedAsGlDoes) {
  Mesh mesh;
  const int n = 48;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double x = -4.0 + 8.0 * i / n, y = -4.0 + 8.0 * j / n;
      mesh.positions.push_back({x, y, 0.6 * std::sin(1.3 * x) * std::cos(0.9 * y)});
      const glm::dvec3 normal = glm::normalize(glm::dvec3(-0.6 * 1.3 * std::cos(1.3 * x) * std::cos(0.9 * y),
                                                          0.6 * 0.9 * std::sin(1.3 * x) * std::sin(0.9 * y), 1.0));
      mesh.normals.push_back(glm::vec3(normal));
      const unsigned k = static_cast<unsigned>(i * 7919 + j * 104729);
      mesh.colors.push_back({static_cast<std::uint8_t>(k % 251), static_cast<std::uint8_t>((k / 3) % 241),
                             static_cast<std::uint8_t>((k / 7) % 239), 255});
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      mesh.indices.insert(mesh.indices.end(), {a, b, d, a, d, c});
    }
  }
  const int w = 256, h = 192;
  Camera camera = lookAt({0.5, -7.0, 5.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 50.0 * kPi / 180.0);
  camera.near_m = 0.1;
  camera.far_m = 100.0;
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  const RgbImage gl = glImage(mesh, camera, frustum, w, h);
  EXPECT_LT(test::skyShare(gl), 0.5);
  const Comparison c = expectSameImage("vertex colours", traceImage(mesh, camera, frustum, w, h), gl);
  EXPECT_LE(c.differ, c.total / 200);
}

// No normals and no colours: the crease rule's normals and the grey default.
TEST_F(MeshTracerTest, MeshWithoutNormalsOrColoursIsTheGlImage) {
  Mesh mesh;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 4; ++j) {
      const glm::dvec3 lo(-2.9 + 1.01 * i, -1.7 + 0.93 * j, -3.1 - 0.57 * ((i + 2 * j) % 4));
      test::addBox(mesh, lo, lo + glm::dvec3(0.47 + 0.03 * j, 0.39 + 0.05 * i, 0.61), {});
    }
  }
  test::addQuadZ(mesh, {0.2, 0.1, -6.7}, 5.0, 3.5, {});
  mesh.normals.clear();
  mesh.colors.clear();
  const int w = 160, h = 120;
  Camera camera = lookAt({0.7, 1.2, 1.0}, {0.0, 0.0, -5.0}, {0.0, 1.0, 0.0}, 45.0 * kPi / 180.0);
  camera.near_m = 0.05;
  camera.far_m = 100.0;
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  const RgbImage gl = glImage(mesh, camera, frustum, w, h);
  EXPECT_LT(test::skyShare(gl), 0.2);
  expectSameImage("no normals, no colours", traceImage(mesh, camera, frustum, w, h), gl);
}

// Invariant 7: the plant and the eye moved 1e7 m along every axis trace the
// image of the plant at the origin, and the GL image there.
TEST_F(MeshTracerTest, ThePlantTenThousandKilometresAwayIsTheSameImage) {
  const glm::dvec3 shift(1.0e7, -1.0e7, 1.0e7);
  const Mesh far_plant = shifted(plant(), shift);
  const int w = 320, h = 256;
  const Camera near_camera = plantInterior();
  Camera far_camera = near_camera;
  far_camera.position += shift;
  const Frustum frustum = test::symmetricFrustum(near_camera, double(w) / h);
  const RgbImage at_origin = traceImage(plant(), near_camera, frustum, w, h);
  const RgbImage far_away = traceImage(far_plant, far_camera, frustum, w, h);
  const test::Difference d = test::difference(at_origin, far_away);
  std::printf("plant at 1e7 m against the origin, traced: %lld of %zu pixels differ, %lld by more than 1/255\n",
              d.pixels_over(0), d.errors.size(), d.pixels_over(1));
  EXPECT_LE(d.pixels_over(kToleranceSteps), static_cast<long long>(kToleranceShare * d.errors.size()));
  expectSameImage("plant at 1e7 m", far_away, glImage(far_plant, far_camera, frustum, w, h));
}

// Near 1e-3 m and far 1e7 m in one view: at distance d, a red quad over the
// left half and a green one 0.1% of d behind it over the whole view.
TEST_F(MeshTracerTest, NearAThousandthAndFarTenThousandKilometres) {
  const int w = 64, h = 48;
  const Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 1.0e-3, 1.0e7, 60.0);
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  for (double d : {0.01, 1.0, 100.0, 1.0e4, 1.0e6, 5.0e6}) {
    const Mesh mesh = test::quadsAThousandthApart(camera, double(w) / h, d);
    const RgbImage traced = traceImage(mesh, camera, frustum, w, h);
    long long red = 0, green = 0;
    for (std::size_t i = 0; i < traced.pixels.size(); i += 3) {
      red += traced.pixels[i] > traced.pixels[i + 1] + 40;
      green += traced.pixels[i + 1] > traced.pixels[i] + 40;
    }
    EXPECT_EQ(red, w / 2 * h) << "distance " << d;
    EXPECT_EQ(green, w / 2 * h) << "distance " << d;
    char name[64];
    std::snprintf(name, sizeof name, "near 1e-3 far 1e7, quads at %g m", d);
    expectSameImage(name, traced, glImage(mesh, camera, frustum, w, h));
  }
}

// The near and far planes cut the plant: a near plane 15 m ahead in a wide
// view, and a far plane 60 m ahead. A ray's t range is the camera depth
// between them, as GL clips, not a distance (which would clip the corners
// of the view at spheres).
TEST_F(MeshTracerTest, NearAndFarPlanesClipAsGlDoes) {
  const int w = 320, h = 256;
  Camera camera = plantInterior(100.0);
  camera.near_m = 15.0;
  camera.far_m = 60.0;
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  const RgbImage gl = glImage(plant(), camera, frustum, w, h);
  const Camera unclipped_camera = plantInterior(100.0);
  const RgbImage unclipped =
      glImage(plant(), unclipped_camera, test::symmetricFrustum(unclipped_camera, double(w) / h), w, h);
  // The control: the planes change the picture.
  EXPECT_GT(compare(gl, unclipped).overShare(), 10 * kToleranceShare);
  expectSameImage("plant, near 15 m, far 60 m, fov 100", traceImage(plant(), camera, frustum, w, h), gl);
}

TEST_F(MeshTracerTest, FieldsOfViewOfOneAndHundredSeventyDegrees) {
  const int w = 256, h = 192;
  for (double fov_deg : {1.0, 170.0}) {
    const Camera camera = plantInterior(fov_deg);
    const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
    const RgbImage gl = glImage(plant(), camera, frustum, w, h);
    EXPECT_LT(test::skyShare(gl), 0.95) << fov_deg;
    char name[64];
    std::snprintf(name, sizeof name, "plant inside, fov %g deg", fov_deg);
    expectSameImage(name, traceImage(plant(), camera, frustum, w, h), gl);
  }
}

// Every tile of `wall` traced with its off-axis frustum against GL's tile,
// and the traced tiles stitched against one traced whole-wall image.
void expectWallTilesMatch(const WallConfig& wall, const Camera& camera, const std::string& name) {
  const int tw = wall.tile_width_px, th = wall.tile_height_px;
  RgbImage stitched(wall.wallWidthPx(), wall.wallHeightPx());
  RgbImage first_gl;
  for (int tile = 0; tile < wall.tileCount(); ++tile) {
    const Frustum frustum = tileFrustum(wall, camera, tile);
    const RgbImage traced = traceImage(plant(), camera, frustum, tw, th);
    const RgbImage gl = glImage(plant(), camera, frustum, tw, th);
    expectSameImage(name + " tile " + std::to_string(tile), traced, gl);
    blit(traced, stitched, wall.tileOffsetXPx(tile), wall.tileOffsetYPx(tile));
    if (tile == 0) first_gl = gl;
    if (tile == 1) {
      // The negative control: tile 1's rays against tile 0's GL image.
      const Comparison shifted_tile = compare(traced, first_gl);
      std::printf("%-40s %6lld px: %4lld over 12/255 (%.3f%%): the control fails, as it must\n",
                  (name + " tile 1 against tile 0").c_str(), shifted_tile.total, shifted_tile.over,
                  100.0 * shifted_tile.overShare());
      EXPECT_GT(shifted_tile.overShare(), 10 * kToleranceShare);
    }
  }
  const int ww = wall.wallWidthPx(), wh = wall.wallHeightPx();
  const RgbImage whole = traceImage(plant(), camera, pixelRectFrustum(wall, camera, 0, 0, ww, wh), ww, wh);
  const test::Difference d = test::difference(stitched, whole);
  std::printf("%-40s %6zu px: %4lld differ, %lld by more than 1/255\n", (name + " traced tiles vs traced wall").c_str(),
              d.errors.size(), d.pixels_over(0), d.pixels_over(1));
  EXPECT_LE(d.pixels_over(0), static_cast<long long>(d.errors.size() / 1000));
}

TEST_F(MeshTracerTest, TheTilesOfATwoByTwoWallAreTheGlTiles) {
  const WallConfig wall = wallOf(2, 2, 160, 128);
  expectWallTilesMatch(wall, plantExterior(), "2x2 wall, plant outside,");
}

TEST_F(MeshTracerTest, TheTilesOfASixteenByOneWallAreTheGlTiles) {
  const WallConfig wall = wallOf(16, 1, 48, 96);
  Camera camera = plantInterior(30.0);
  expectWallTilesMatch(wall, camera, "16x1 wall, plant inside,");
}

// An open box (no lid toward the camera) and quads wound both ways: with
// back faces culled the inside walls and the clockwise quads vanish, as
// with GL_CULL_FACE; drawn, they show.
TEST_F(MeshTracerTest, BackFacesCulledAndDrawnAsGlDoes) {
  Mesh mesh;
  // Five faces of a box: all but the one facing +Z (the camera).
  Mesh box;
  test::addBox(box, {-1.0, -0.8, -7.0}, {0.6, 0.7, -5.0}, {200, 120, 60, 255});
  for (int face = 0; face < 6; ++face) {
    if (face == 1) continue;  // addBox's face 1 is the +Z one
    for (int k = 0; k < 6; ++k) mesh.indices.push_back(box.indices[6 * face + k]);
  }
  mesh.positions = box.positions;
  mesh.normals = box.normals;
  mesh.colors = box.colors;
  Mesh clockwise;
  test::addQuadZ(clockwise, {1.4, 0.2, -6.0}, 0.5, 0.6, {60, 160, 220, 255});
  for (std::size_t t = 0; t < clockwise.indices.size(); t += 3) {
    std::swap(clockwise.indices[t + 1], clockwise.indices[t + 2]);
  }
  test::append(mesh, clockwise);
  test::addQuadZ(mesh, {0.0, 0.0, -9.0}, 4.0, 3.0, {150, 150, 120, 255});

  const int w = 160, h = 120;
  Camera camera = test::cameraLookingDownZ({0.1, 0.5, 0.0}, 0.1, 100.0, 50.0);
  camera.orientation = glm::angleAxis(-0.2, glm::dvec3(1.0, 0.0, 0.0));
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  RgbImage traced[2], gl[2];
  for (int cull = 0; cull < 2; ++cull) {
    traced[cull] = traceImage(mesh, camera, frustum, w, h, cull == 1);
    gl[cull] = glImage(mesh, camera, frustum, w, h, cull == 1);
    expectSameImage(cull ? "back faces culled" : "back faces drawn", traced[cull], gl[cull]);
  }
  // The control: culling changes this picture.
  EXPECT_GT(compare(traced[0], traced[1]).overShare(), 0.05);
  EXPECT_GT(compare(gl[0], gl[1]).overShare(), 0.05);
}

TEST_F(MeshTracerTest, ThePlantWithBackFacesCulledIsTheGlImage) {
  const int w = 320, h = 256;
  const Camera camera = plantInterior();
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  expectSameImage("plant inside, back faces culled", traceImage(plant(), camera, frustum, w, h, true),
                  glImage(plant(), camera, frustum, w, h, true));
}

}  // namespace
}  // namespace tessera
