// Headless rendering (EGL surfaceless, llvmpipe) of small hand-made meshes:
// colours and background, the headlight on a mesh without normals (in memory
// and through a dataset), chunk culling, reversed-Z depth precision,
// relative-to-eye precision far from the origin, and stitching of a 2x2
// wall's tiles against one whole-wall render (invariant 1).
// Each test skips (GTEST_SKIP) when no OpenGL 4.5 core context can be made.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "common/camera.h"
#include "common/image.h"
#include "common/wall.h"
#include "dataset/dataset_reader.h"
#include "image_io/image_io.h"
#include "render/back_faces.h"
#include "render/node_renderer.h"
#include "render/platform.h"
#include "render/scene_renderer.h"
#include "tests/common/test_dir.h"
#include "tests/render/render_test_util.h"

namespace tessera {
namespace {

using namespace test;

struct Rgb {
  int r, g, b;
};

Rgb pixel(const RgbImage& image, int x, int y) {
  const std::uint8_t* p = image.row(y) + 3 * x;
  return {p[0], p[1], p[2]};
}

::testing::AssertionResult near(const Rgb& got, int r, int g, int b, int tolerance = 1) {
  if (std::abs(got.r - r) <= tolerance && std::abs(got.g - g) <= tolerance && std::abs(got.b - b) <= tolerance) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "pixel (" << got.r << "," << got.g << "," << got.b << ") is not (" << r << ","
                                       << g << "," << b << ") +-" << tolerance;
}

bool isSky(const Rgb& p) { return near(p, kSky[0], kSky[1], kSky[2]); }

// Colour checks use a narrow field of view (cameraLookingDownZ's
// fov_y_deg): lighting is per vertex, and a quad seen within +-5 degrees has
// Lambert >= cos(5 deg) everywhere, so its pixels are its colour to within
// one step.
class SceneRendererTest : public GlTest {
 protected:
  // A renderer of the given size, or a fatal failure.
  std::unique_ptr<SceneRenderer> makeRenderer(int width_px, int height_px) {
    auto renderer = std::make_unique<SceneRenderer>();
    std::string error;
    EXPECT_TRUE(renderer->init(width_px, height_px, error)) << error;
    return renderer;
  }
};

TEST_F(SceneRendererTest, QuadInFrontHasItsColourAndCornersAreSky) {
  Mesh mesh;
  addQuadZ(mesh, {0.0, 0.0, -5.0}, 0.25, 0.2, {200, 100, 50, 255});
  auto renderer = makeRenderer(64, 48);
  renderer->setMesh(mesh);
  const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 10.0);
  const RenderStats stats = renderer->draw(camera, symmetricFrustum(camera, 64.0 / 48.0));
  EXPECT_EQ(stats.chunks_total, 1u);
  EXPECT_EQ(stats.chunks_drawn, 1u);
  EXPECT_EQ(stats.triangles, 2u);
  const RgbImage image = renderer->readback();
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 48);
  // Facing the headlight: Lambert 1, so the vertex colour itself.
  EXPECT_TRUE(near(pixel(image, 32, 24), 200, 100, 50));
  EXPECT_TRUE(isSky(pixel(image, 0, 0)));
  EXPECT_TRUE(isSky(pixel(image, 63, 0)));
  EXPECT_TRUE(isSky(pixel(image, 0, 47)));
  EXPECT_TRUE(isSky(pixel(image, 63, 47)));
}

TEST_F(SceneRendererTest, RowsRunTopToBottom) {
  // Red above the view axis, blue below.
  Mesh mesh;
  addQuadZ(mesh, {0.0, 0.25, -5.0}, 1.0, 0.25, {255, 0, 0, 255});
  addQuadZ(mesh, {0.0, -0.25, -5.0}, 1.0, 0.25, {0, 0, 255, 255});
  auto renderer = makeRenderer(32, 32);
  renderer->setMesh(mesh);
  const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 10.0);
  renderer->draw(camera, symmetricFrustum(camera, 1.0));
  const RgbImage image = renderer->readback();
  const Rgb top = pixel(image, 16, 10), bottom = pixel(image, 16, 22);
  EXPECT_GT(top.r, 200);
  EXPECT_LT(top.b, 20);
  EXPECT_GT(bottom.b, 200);
  EXPECT_LT(bottom.r, 20);
}

// The headlight of gl_common.cpp's vertex shader for the default grey
// (gl::kDefaultColor, 180): 180 * (0.25 + 0.75 * Lambert), Lambert =
// |n . (eye - p)| / (|n| |eye - p|) in camera space, and 1 for a zero normal
// (as if the vertex faced the eye).
double headlightGrey(const glm::dvec3& normal, const glm::dvec3& position_cam) {
  const double n2 = glm::dot(normal, normal);
  const double lambert =
      n2 > 0.0 ? std::abs(glm::dot(normal, -position_cam)) / std::sqrt(n2 * glm::dot(position_cam, position_cam)) : 1.0;
  return 180.0 * (0.25 + 0.75 * lambert);
}

// A square 10 cm wide 5 m down -Z, tilted 60 degrees about the x axis
// (normal (0, -sin 60, cos 60)): seen with a 1-degree field of view (the
// square crosses the whole image, about 18 of 32 rows), so every vertex is
// within 0.3 degrees of the view axis and its Lambert is cos 60 = 0.5 to
// within 0.005. Positions only: no normals, no colours.
constexpr double kTiltRad = 60.0 * kPi / 180.0;
Mesh tiltedSquareWithoutNormals() {
  Mesh mesh;
  const glm::dvec3 center{0.0, 0.0, -5.0};
  const double corners[4][2] = {{-0.05, -0.05}, {0.05, -0.05}, {0.05, 0.05}, {-0.05, 0.05}};
  for (const auto& [x, y] : corners) {
    mesh.positions.push_back(center + glm::dvec3(x, y * std::cos(kTiltRad), y * std::sin(kTiltRad)));
  }
  mesh.indices = {0, 1, 2, 0, 2, 3};
  return mesh;
}

// What the headlight gives the square's vertices with its plane's normal:
// the smallest and the largest grey (a pixel inside interpolates them).
std::pair<double, double> tiltedSquareGreys(const Mesh& square) {
  const glm::dvec3 normal{0.0, -std::sin(kTiltRad), std::cos(kTiltRad)};
  double lo = 255.0, hi = 0.0;
  for (const glm::dvec3& p : square.positions) {  // the eye is at the origin
    lo = std::min(lo, headlightGrey(normal, p));
    hi = std::max(hi, headlightGrey(normal, p));
  }
  return {lo, hi};
}

::testing::AssertionResult greyWithin(const Rgb& got, double lo, double hi) {
  if (got.r == got.g && got.g == got.b && got.r >= lo && got.r <= hi) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "pixel (" << got.r << "," << got.g << "," << got.b << ") is not a grey in ["
                                       << lo << ", " << hi << "]";
}

// A mesh without normals is lit from its geometry (the renderer computes the
// plane's normal), and without colours it is grey: tilted 60 degrees, the
// headlight gives 180 * (0.25 + 0.75 * 0.5) = 112.5. Drawn unlit (a zero
// normal, Lambert 1) it would be 180; facing the eye it would be 180 too,
// which is why the square is tilted.
TEST_F(SceneRendererTest, MeshWithoutNormalsOrColoursIsLitGrey) {
  const Mesh mesh = tiltedSquareWithoutNormals();
  const auto [lo, hi] = tiltedSquareGreys(mesh);
  ASSERT_LT(hi, 115.0);  // the expected value is far from unlit (180)
  ASSERT_GT(lo, 110.0);
  auto renderer = makeRenderer(32, 32);
  renderer->setMesh(mesh);
  const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 1.0);
  renderer->draw(camera, symmetricFrustum(camera, 1.0));
  const RgbImage image = renderer->readback();
  // One step of rounding and the 10-bit normal packing on either side.
  EXPECT_TRUE(greyWithin(pixel(image, 16, 16), std::floor(lo) - 1, std::ceil(hi) + 1));
  EXPECT_TRUE(greyWithin(pixel(image, 16, 10), std::floor(lo) - 1, std::ceil(hi) + 1));
  EXPECT_TRUE(isSky(pixel(image, 16, 0)));  // the square is about 18 rows tall
  EXPECT_TRUE(isSky(pixel(image, 16, 31)));
}

// The same square written as an OBJ file without normals, built into a
// dataset by the builder's file source (what tessera-build reads) and drawn
// leaf by leaf at level 0 by the tile servers' NodeRenderer: the same grey.
// The dataset stores normals as 8-bit octahedral (under 2 degrees off), so
// one step more either side. A dataset whose normals were dropped draws
// every vertex unlit (180): that was the out-of-core path's flat silhouette.
TEST_F(SceneRendererTest, DatasetOfAMeshWithoutNormalsIsLitGreyToo) {
  test::TestDir dir("tessera_scene_renderer_test");
  const Mesh mesh = tiltedSquareWithoutNormals();
  const std::string obj = (dir.path / "square.obj").string();
  {
    std::FILE* f = std::fopen(obj.c_str(), "w");
    ASSERT_NE(f, nullptr) << obj;
    for (const glm::dvec3& p : mesh.positions) std::fprintf(f, "v %.9f %.9f %.9f\n", p.x, p.y, p.z);
    std::fprintf(f, "f 1 2 3\nf 1 3 4\n");
    std::fclose(f);
  }
  builder::BuildOptions options;
  options.output_dir = (dir.path / "square.tess").string();
  options.memory_bytes = 512u << 20;
  options.threads = 1;
  options.visibility = false;
  builder::BuildSummary summary;
  std::string error;
  {
    std::unique_ptr<TriangleSource> source = builder::openBuilderInput(obj);
    ASSERT_TRUE(builder::buildDataset(*source, options, summary, error)) << error;
  }
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open(options.output_dir, error)) << error;
  const dataset::Hierarchy& h = reader.hierarchy();
  EXPECT_TRUE(h.hasNormals()) << "the dataset of a mesh without normals stores none: it draws unlit";

  NodeRenderer renderer;
  ASSERT_TRUE(renderer.init(32, 32, {16ull << 20, 0}, error)) << error;
  std::vector<NodeKey> keys;
  for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
    if (h.nodes[i].child_count != 0 || h.nodes[i].level_count == 0) continue;
    auto geometry = std::make_shared<dataset::NodeGeometry>();
    ASSERT_TRUE(reader.loadLevel(i, 0, *geometry, error)) << error;
    ASSERT_EQ(renderer.upload({i, 0}, h.nodes[i].origin, geometry), UploadResult::kQueued);
    keys.push_back({i, 0});
  }
  renderer.pumpUploads(0);
  const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 1.0);
  renderer.beginFrame(camera, symmetricFrustum(camera, 1.0));
  EXPECT_EQ(renderer.draw(keys).triangles, 2u);
  const RgbImage image = renderer.readback();
  const auto [lo, hi] = tiltedSquareGreys(mesh);
  EXPECT_TRUE(greyWithin(pixel(image, 16, 16), std::floor(lo) - 2, std::ceil(hi) + 2));
  EXPECT_TRUE(greyWithin(pixel(image, 16, 10), std::floor(lo) - 2, std::ceil(hi) + 2));
  EXPECT_TRUE(isSky(pixel(image, 16, 0)));
}

TEST_F(SceneRendererTest, EmptySceneIsSkyAndMeshesCanBeReplacedAndResized) {
  auto renderer = makeRenderer(32, 32);
  const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 10.0);
  RenderStats stats = renderer->draw(camera, symmetricFrustum(camera, 1.0));
  EXPECT_EQ(stats.chunks_total, 0u);
  EXPECT_TRUE(isSky(pixel(renderer->readback(), 16, 16)));

  Mesh red, blue;
  addQuadZ(red, {0.0, 0.0, -5.0}, 0.3, 0.3, {255, 0, 0, 255});
  addQuadZ(blue, {0.0, 0.0, -5.0}, 0.3, 0.3, {0, 0, 255, 255});
  renderer->setMesh(red);
  renderer->setMesh(blue);
  std::string error;
  ASSERT_TRUE(renderer->init(20, 10, error)) << error;
  EXPECT_EQ(renderer->width(), 20);
  EXPECT_EQ(renderer->height(), 10);
  EXPECT_NE(renderer->framebuffer(), 0u);
  stats = renderer->draw(camera, symmetricFrustum(camera, 2.0));
  EXPECT_EQ(stats.chunks_total, 1u);
  const RgbImage image = renderer->readback();
  ASSERT_EQ(image.width, 20);
  ASSERT_EQ(image.height, 10);
  EXPECT_TRUE(near(pixel(image, 10, 5), 0, 0, 255));
}

TEST_F(SceneRendererTest, BoxBehindTheCameraIsCulled) {
  Mesh mesh;
  addBox(mesh, {-1.0, -1.0, 4.0}, {1.0, 1.0, 6.0}, {255, 255, 0, 255});  // behind: +Z
  auto renderer = makeRenderer(32, 32);
  renderer->setMesh(mesh);
  const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0);
  const RenderStats stats = renderer->draw(camera, symmetricFrustum(camera, 1.0));
  EXPECT_EQ(stats.chunks_total, 1u);
  EXPECT_EQ(stats.chunks_drawn, 0u);
  EXPECT_EQ(stats.triangles, 0u);
  const RgbImage image = renderer->readback();
  EXPECT_TRUE(isSky(pixel(image, 16, 16)));
}

TEST_F(SceneRendererTest, BoxOutsideTheTileFrustumIsCulledAndOthersDrawn) {
  // One box straight ahead, one far to the right; one chunk each.
  Mesh mesh;
  addBox(mesh, {-1.0, -1.0, -12.0}, {1.0, 1.0, -10.0}, {255, 0, 0, 255});
  addBox(mesh, {40.0, -1.0, -12.0}, {42.0, 1.0, -10.0}, {0, 255, 0, 255});
  auto renderer = makeRenderer(32, 32);
  renderer->setMesh(mesh, 12);
  const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0);
  const Frustum whole = symmetricFrustum(camera, 1.0);
  RenderStats stats = renderer->draw(camera, whole);
  EXPECT_EQ(stats.chunks_total, 2u);
  EXPECT_EQ(stats.chunks_drawn, 1u);
  EXPECT_EQ(stats.triangles, 12u);

  // The right half of that frustum as a tile: the centred box (x <= 1 m at
  // 10 m) stays left of it, the other box right of it.
  Frustum right_tile = whole;
  right_tile.left = whole.right * 0.5;
  stats = renderer->draw(camera, right_tile);
  EXPECT_EQ(stats.chunks_drawn, 0u);
  EXPECT_EQ(stats.triangles, 0u);
  EXPECT_TRUE(isSky(pixel(renderer->readback(), 16, 16)));

  // Beyond the far plane.
  Camera short_sight = camera;
  short_sight.far_m = 5.0;
  stats = renderer->draw(short_sight, symmetricFrustum(short_sight, 1.0));
  EXPECT_EQ(stats.chunks_drawn, 0u);
}

// Reversed-Z with a float depth buffer keeps relative depth precision of a
// float everywhere: near 1e-3 m and far 1e7 m still separate two quads 1 mm
// apart at 10 km. (A conventional [-1,1] depth mapping would store both as
// 1 - 2e-7, one float step below 1, and fight.)
TEST_F(SceneRendererTest, ReversedZSeparatesOneMillimetreAtTenKilometres) {
  const double distance_m = 1e4, gap_m = 1e-3;
  for (const bool near_first : {true, false}) {
    SCOPED_TRACE(near_first ? "near quad drawn first" : "far quad drawn first");
    Mesh mesh;
    const Rgba8 green{0, 255, 0, 255}, red{255, 0, 0, 255};
    if (near_first) {
      addQuadZ(mesh, {0.0, 0.0, -distance_m}, 1000.0, 1000.0, green);
      addQuadZ(mesh, {0.0, 0.0, -distance_m - gap_m}, 1000.0, 1000.0, red);
    } else {
      addQuadZ(mesh, {0.0, 0.0, -distance_m - gap_m}, 1000.0, 1000.0, red);
      addQuadZ(mesh, {0.0, 0.0, -distance_m}, 1000.0, 1000.0, green);
    }
    auto renderer = makeRenderer(32, 32);
    renderer->setMesh(mesh);
    const Camera camera = cameraLookingDownZ({0.0, 0.0, 0.0}, 1e-3, 1e7, 10.0);
    renderer->draw(camera, symmetricFrustum(camera, 1.0));
    const RgbImage image = renderer->readback();
    int green_pixels = 0, red_pixels = 0;
    for (int y = 8; y < 24; ++y) {
      for (int x = 8; x < 24; ++x) {
        const Rgb p = pixel(image, x, y);
        green_pixels += p.g > 150 && p.r < 20;
        red_pixels += p.r > 150 && p.g < 20;
      }
    }
    EXPECT_EQ(green_pixels, 256) << red_pixels << " of 256 pixels show the farther quad";
  }
}

// Invariant 7: the same scene and camera moved by (1e7, 1e7, 0) m render the
// same image. Coordinates are not binary fractions, so the translated world
// positions are rounded in double (to ~2e-9 m); the renderer subtracts the
// eye in double before anything reaches float. Tolerance: no pixel may differ
// by more than 1/255 (float rounding of a vertex can move an edge's coverage
// or a shade by one step), and at most 0.5% of pixels may differ at all.
// In practice the images are identical.
TEST_F(SceneRendererTest, FarFromTheOriginRendersTheSameImage) {
  // Float world coordinates could not even hold this scene: at 1e7 m a float
  // has a spacing of 1 m.
  static_assert(static_cast<float>(1e7 + 0.3) == static_cast<float>(1e7));
  const auto scene = [](glm::dvec3 shift) {
    Mesh mesh;
    addBox(mesh, shift + glm::dvec3(-0.73, -0.41, -3.3), shift + glm::dvec3(0.29, 0.37, -2.1), {220, 60, 40, 255});
    addBox(mesh, shift + glm::dvec3(0.13, -0.9, -4.7), shift + glm::dvec3(1.1, 0.7, -3.9), {40, 200, 90, 255});
    addQuadZ(mesh, shift + glm::dvec3(0.1, 0.1, -6.3), 3.3, 2.7, {90, 90, 230, 255});
    return mesh;
  };
  const auto render = [this](const Mesh& mesh, glm::dvec3 eye, glm::dvec3 target) {
    auto renderer = makeRenderer(96, 72);
    renderer->setMesh(mesh);
    Camera camera = lookAt(eye, target, {0.0, 1.0, 0.0}, 50.0 * kPi / 180.0);
    camera.near_m = 0.01;
    camera.far_m = 1000.0;
    renderer->draw(camera, symmetricFrustum(camera, 96.0 / 72.0));
    return renderer->readback();
  };
  const glm::dvec3 shift(1e7, 1e7, 0.0);
  const glm::dvec3 eye(0.37, 0.53, 1.1), target(0.05, -0.1, -3.0);
  const RgbImage at_origin = render(scene(glm::dvec3(0.0)), eye, target);
  const RgbImage far_away = render(scene(shift), eye + shift, target + shift);

  const Difference diff = difference(at_origin, far_away);
  EXPECT_EQ(diff.stats.pixels_over, diff.pixels_over(0)) << "compareImages counts the pixels that differ";
  const long long total = static_cast<long long>(at_origin.width) * at_origin.height;
  std::printf("relative-to-eye at 1e7 m: %lld of %lld pixels differ, max error %d/255, PSNR %.1f dB\n",
              diff.pixels_over(0), total, diff.max_error, diff.stats.psnr_db);
  RecordProperty("pixels_differing", std::to_string(diff.pixels_over(0)));
  EXPECT_LE(diff.max_error, 1);
  EXPECT_LE(diff.pixels_over(0), total / 200);
  // And the scene is really there: most of the image is not sky.
  int sky = 0;
  for (int y = 0; y < far_away.height; ++y) {
    for (int x = 0; x < far_away.width; ++x) sky += isSky(pixel(far_away, x, y));
  }
  EXPECT_LT(sky, far_away.width * far_away.height / 2);
}

// Invariant 1 at the renderer: on a bezel-free 2x2 wall, the four tiles drawn
// with tileFrustum and pasted side by side equal one render of the whole wall
// with pixelRectFrustum of the full image, up to rounding. The tile's matrices
// are computed apart from the whole wall's, and the rasterizer evaluates depth
// and colour plane equations from its own framebuffer origin, so the float
// rounding differs: a colour can land one step off, and where an edge or two
// surfaces' depths pass within rounding of a pixel centre the pixel can take
// the other surface. (Drawing a tile with the whole wall's projection and a
// shifted viewport still differs, on 0.05% of the 2M-triangle plant's pixels:
// the rasterizer's share cannot be removed from outside.)
// Tolerance: at most 0.2% of pixels differ, at most 0.02% by more than one
// step. Measured here: 1-2 pixels of 46080, by one step.
TEST_F(SceneRendererTest, TilesStitchIntoTheWholeWallImage) {
  const WallConfig wall = parseWallConfig(R"({
    "name": "test 2x2",
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [2.0, 0, 0], "top_left_m": [0, 1.6, 0],
             "columns": 2, "rows": 2, "tile_pixels": [120, 96], "bezel_m": [0, 0]}
  })",
                                          "test-wall.json");
  ASSERT_EQ(wall.tileCount(), 4);
  const int wall_w = wall.wallWidthPx(), wall_h = wall.wallHeightPx();
  ASSERT_EQ(wall_w, 240);
  ASSERT_EQ(wall_h, 192);

  // Many oblique edges cross the seams: a field of boxes at varied depths
  // and a tilted, many-coloured ground.
  Mesh mesh;
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 5; ++j) {
      const double x = -3.1 + i * 0.93, y = -1.9 + j * 0.87, z = -4.0 - 0.61 * ((i * 3 + j) % 5);
      const Rgba8 color{static_cast<std::uint8_t>(40 + 30 * i), static_cast<std::uint8_t>(60 + 35 * j),
                        static_cast<std::uint8_t>(200 - 20 * i), 255};
      addBox(mesh, {x, y, z}, {x + 0.41 + 0.05 * j, y + 0.37 + 0.04 * i, z + 0.5}, color);
    }
  }
  addQuadZ(mesh, {0.0, 0.0, -8.0}, 6.0, 4.0, {150, 150, 120, 255});

  Camera camera = lookAt({0.71, 0.43, 2.0}, {0.0, 0.0, -5.0}, {0.1, 1.0, 0.0}, 55.0 * kPi / 180.0);
  camera.near_m = 0.05;
  camera.far_m = 500.0;

  RgbImage stitched(wall_w, wall_h);
  for (int tile = 0; tile < wall.tileCount(); ++tile) {
    auto renderer = makeRenderer(wall.tile_width_px, wall.tile_height_px);
    renderer->setMesh(mesh, 24);
    renderer->draw(camera, tileFrustum(wall, camera, tile));
    blit(renderer->readback(), stitched, wall.tileOffsetXPx(tile), wall.tileOffsetYPx(tile));
  }
  auto whole_renderer = makeRenderer(wall_w, wall_h);
  whole_renderer->setMesh(mesh, 24);
  whole_renderer->draw(camera, pixelRectFrustum(wall, camera, 0, 0, wall_w, wall_h));
  const RgbImage whole = whole_renderer->readback();

  const Difference diff = difference(stitched, whole);
  EXPECT_EQ(diff.stats.pixels_over, diff.pixels_over(0)) << "compareImages counts the pixels that differ";
  const long long total = static_cast<long long>(wall_w) * wall_h;
  std::printf(
      "stitching 2x2 of %dx%d: %lld of %lld pixels differ (%lld by more than 1/255), "
      "max error %d/255, PSNR %.1f dB\n",
      wall.tile_width_px, wall.tile_height_px, diff.pixels_over(0), total, diff.pixels_over(1), diff.max_error,
      diff.stats.psnr_db);
  RecordProperty("pixels_differing", std::to_string(diff.pixels_over(0)));
  if (std::getenv("TESSERA_TEST_DUMP") != nullptr) {
    std::string ignored;
    writeImage("stitch-tiles.png", stitched, ignored);
    writeImage("stitch-whole.png", whole, ignored);
  }
  EXPECT_LE(diff.pixels_over(0), total / 500);
  EXPECT_LE(diff.pixels_over(1), total / 5000);
}

// Back faces (back_faces.h). The boxes of addBox are wound counter-clockwise
// seen from outside; a quad whose corners run clockwise seen from the camera
// is a back face.
Mesh backFacingQuad(glm::dvec3 center, double half_size, Rgba8 color) {
  Mesh mesh;
  addQuadZ(mesh, center, half_size, half_size, color);
  for (std::size_t t = 0; t < mesh.indices.size(); t += 3) std::swap(mesh.indices[t + 1], mesh.indices[t + 2]);
  return mesh;
}

long long pixelsNotSky(const RgbImage& image) {
  long long n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) n += !isSky(pixel(image, x, y));
  }
  return n;
}

TEST_F(SceneRendererTest, BackFacesCulledOrNotGiveOneImageOfClosedBoxes) {
  Mesh mesh;
  addBox(mesh, {-1.0, -0.8, -7.0}, {0.2, 0.4, -5.5}, {200, 120, 60, 255});
  addBox(mesh, {0.1, -0.3, -9.0}, {1.5, 1.2, -6.0}, {60, 160, 90, 255});
  Camera camera = cameraLookingDownZ({0.6, 1.1, 0.0}, 0.1, 100.0, 40.0);
  camera.orientation = glm::angleAxis(-0.25, glm::dvec3(1.0, 0.0, 0.0));  // looking down a little: tops show too
  const Frustum frustum = symmetricFrustum(camera, 4.0 / 3.0);
  RgbImage images[3];
  const BackFaces modes[3] = {BackFaces::kDraw, BackFaces::kCull, BackFaces::kAuto};
  for (int m = 0; m < 3; ++m) {
    auto renderer = makeRenderer(96, 72);
    renderer->setMesh(mesh);
    renderer->setBackFaces(modes[m]);
    renderer->draw(camera, frustum);
    images[m] = renderer->readback();
  }
  ASSERT_GT(pixelsNotSky(images[0]), 96 * 72 / 10);
  EXPECT_EQ(difference(images[1], images[0]).pixels_over(0), 0) << "culling changed a closed box";
  EXPECT_EQ(difference(images[2], images[0]).pixels_over(0), 0);
}

TEST_F(SceneRendererTest, BackFacesAutoProbesClosedBoxesASliceAFrameAndNeverDrawsThem) {
  Mesh mesh;
  for (int i = 0; i < 6; ++i)
    addBox(mesh, {-1.5 + 0.5 * i, -0.5, -7.0}, {-1.1 + 0.5 * i, 0.5, -6.0}, {200, 120, 60, 255});
  auto renderer = makeRenderer(64, 48), reference = makeRenderer(64, 48);
  renderer->setMesh(mesh, 24);  // a few chunks, so the slices differ
  reference->setMesh(mesh, 24);
  renderer->setBackFaces(BackFaces::kAuto);
  const Camera camera = cameraLookingDownZ({0.3, 0.6, 0.0}, 0.1, 100.0, 40.0);
  const Frustum frustum = symmetricFrustum(camera, 64.0 / 48.0);
  const RenderStats all = reference->draw(camera, frustum);
  ASSERT_GE(all.chunks_drawn, 3u);
  const RgbImage both = reference->readback();
  for (int frame = 0; frame < 3 * kBackFaceProbeSlices; ++frame) {
    renderer->draw(camera, frustum);
    const RgbImage image = renderer->readback();
    const BackFaceFrame measured = renderer->backFaces();
    EXPECT_TRUE(measured.back_pass) << "frame " << frame;
    EXPECT_EQ(measured.whole, frame == 0) << "frame " << frame;
    EXPECT_FALSE(measured.shown) << "frame " << frame;
    EXPECT_EQ(measured.pixels, 0u) << "closed boxes show no back face, frame " << frame;
    EXPECT_EQ(difference(image, both).pixels_over(0), 0) << "frame " << frame;
  }
}

TEST_F(SceneRendererTest, BackFacesAutoDrawsWhatItFindsUntilItIsGone) {
  const Rgba8 color{220, 90, 40, 255};
  Mesh mesh = backFacingQuad({0.0, 0.0, -5.0}, 0.5, color);  // one chunk: index 0
  auto culled = makeRenderer(64, 48), both = makeRenderer(64, 48), automatic = makeRenderer(64, 48);
  for (auto* r : {culled.get(), both.get(), automatic.get()}) r->setMesh(mesh);
  culled->setBackFaces(BackFaces::kCull);
  both->setBackFaces(BackFaces::kDraw);
  automatic->setBackFaces(BackFaces::kAuto);
  const Camera facing = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 40.0);
  const Camera past = cameraLookingDownZ({0.0, 0.0, -6.0}, 0.1, 100.0, 40.0);  // the quad is behind it
  const Frustum frustum = symmetricFrustum(facing, 64.0 / 48.0);

  culled->draw(facing, frustum);
  EXPECT_EQ(pixelsNotSky(culled->readback()), 0) << "a back face was drawn with kCull";
  both->draw(facing, frustum);
  const RgbImage reference = both->readback();
  const long long quad_pixels = pixelsNotSky(reference);
  ASSERT_GT(quad_pixels, 100);
  EXPECT_TRUE(near(pixel(reference, 32, 24), color.r, color.g, color.b, 3));  // Lambert near 1 at the centre

  // Frames 0-3 look past the quad: nothing found. From frame 4 the camera
  // faces it, but the slices of frames 4-7 do not hold chunk 0, so the image
  // is the culled one; frame 8's probe finds it (counting only), and from
  // frame 9 every frame draws it: kDraw's image.
  const int facing_from = 4, found_at = kBackFaceProbeSlices, seen_until = 3 * kBackFaceProbeSlices + 3;
  for (int frame = 0; frame < seen_until; ++frame) {
    automatic->draw(frame < facing_from ? past : facing, frustum);
    const RgbImage image = automatic->readback();
    const BackFaceFrame measured = automatic->backFaces();
    ASSERT_TRUE(measured.back_pass) << "frame " << frame;
    const bool counted = frame >= found_at;
    EXPECT_EQ(measured.found, counted) << "frame " << frame;
    EXPECT_EQ(measured.shown, frame > found_at) << "frame " << frame;
    EXPECT_EQ(measured.whole, frame == 0 || frame > found_at) << "frame " << frame;
    EXPECT_EQ(measured.pixels, counted ? static_cast<std::uint64_t>(quad_pixels) : 0u) << "frame " << frame;
    EXPECT_EQ(pixelsNotSky(image), frame > found_at ? quad_pixels : 0) << "frame " << frame;
    if (frame > found_at) {
      EXPECT_EQ(difference(image, reference).pixels_over(0), 0) << "frame " << frame;
    }
  }
  // After it left the view: drawn whole kBackFaceCalmFrames more frames,
  // then back to one slice a frame.
  for (int frame = seen_until; frame < seen_until + 2 * kBackFaceProbeSlices; ++frame) {
    automatic->draw(past, frustum);
    automatic->finish();
    const bool calm = frame < seen_until + kBackFaceCalmFrames;
    EXPECT_TRUE(automatic->backFaces().back_pass) << "frame " << frame;
    EXPECT_EQ(automatic->backFaces().whole, calm) << "frame " << frame;
    EXPECT_EQ(automatic->backFaces().shown, calm) << "frame " << frame;
    EXPECT_EQ(automatic->backFaces().pixels, 0u) << "frame " << frame;
  }
}

TEST_F(SceneRendererTest, BackFacesAutoAddsUpTheSlicesOfARound) {
  // Two back-facing quads in two chunks, each under the threshold alone,
  // over it together: found when the second one's slice comes round.
  const int w = 200, h = 100;
  const double threshold = kBackFaceVisibleShare * w * h;  // 20 pixels
  Mesh mesh = backFacingQuad({-0.6, 0.0, -5.0}, 0.035, {220, 90, 40, 255});
  append(mesh, backFacingQuad({0.6, 0.0, -5.0}, 0.035, {40, 90, 220, 255}));
  auto automatic = makeRenderer(w, h), both = makeRenderer(w, h);
  automatic->setMesh(mesh, 2);  // one quad a chunk
  both->setMesh(mesh, 2);
  automatic->setBackFaces(BackFaces::kAuto);
  both->setBackFaces(BackFaces::kDraw);
  const Camera facing = cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 20.0);
  const Camera away = cameraLookingDownZ({0.0, 0.0, -6.0}, 0.1, 100.0, 20.0);
  const Frustum frustum = symmetricFrustum(facing, double(w) / h);
  ASSERT_EQ(both->draw(facing, frustum).chunks_drawn, 2u);
  const long long both_pixels = pixelsNotSky(both->readback());
  ASSERT_GT(both_pixels, threshold) << "the two quads together must be over the threshold";
  ASSERT_LT(both_pixels, 2 * threshold) << "each quad alone must be under it";
  std::uint64_t first = 0;
  for (int frame = 0; frame < kBackFaceProbeSlices + 2; ++frame) {
    automatic->draw(frame < 2 ? away : facing, frustum);
    automatic->finish();
    const BackFaceFrame m = automatic->backFaces();
    if (frame < kBackFaceProbeSlices) {
      EXPECT_EQ(m.pixels, 0u) << "frame " << frame << ": chunks 0 and 1 are in the slices of frames 8 and 9";
      EXPECT_FALSE(m.found) << "frame " << frame;
    } else if (frame == kBackFaceProbeSlices) {
      first = m.pixels;
      EXPECT_GT(first, 0u);
      EXPECT_LE(first, static_cast<std::uint64_t>(threshold));
      EXPECT_FALSE(m.found) << "one quad is under the threshold";
    } else {
      EXPECT_EQ(first + m.pixels, static_cast<std::uint64_t>(both_pixels));
      EXPECT_TRUE(m.found) << "the round of slices adds up both quads";
    }
  }
}

}  // namespace
}  // namespace tessera
