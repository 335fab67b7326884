// Extreme numbers and frusta (EGL surfaceless, llvmpipe), each checked
// against a reference image or an exact expected value:
//   - a path 1e7 m from the origin draws, frame by frame, what the same path
//     draws at the origin (no jitter: node origins and the eye in double,
//     rendering relative to the eye, DESIGN invariant 7);
//   - near 1e-3 m and far 1e7 m in one view: pairs of surfaces 0.1% of their
//     distance apart, from 1 cm to 5000 km, never swap (reversed Z, float
//     depth, glClipControl);
//   - vertical fields of view of 1 and 170 degrees cover the rows the
//     projection predicts;
//   - a 16x1 wall and its far off-axis end tiles stitch into one image;
//   - a camera exactly on an octree node's face, and one inside the model:
//     frustum culling keeps every node that shows, so the dataset draws what
//     the mesh in memory draws, and the nodes around the eye are finest.
// Each test skips (GTEST_SKIP) when no OpenGL 4.5 core context can be made.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "common/camera.h"
#include "common/wall.h"
#include "dataset/dataset_reader.h"
#include "input/plant_generator.h"
#include "render/node_renderer.h"
#include "render/scene_renderer.h"
#include "selection/lod.h"
#include "selection/selection_view.h"
#include "selection/selector.h"
#include "tests/common/test_dir.h"
#include "tests/render/render_test_util.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using test::kPi;

class ExtremeCasesTest : public test::GlTest {
 protected:
  RgbImage render(const Mesh& mesh, const Camera& camera, const Frustum& frustum, int w, int h) {
    SceneRenderer renderer;
    std::string error;
    EXPECT_TRUE(renderer.init(w, h, error)) << error;
    renderer.setMesh(mesh, 64);
    renderer.draw(camera, frustum);
    return renderer.readback();
  }
};

// Pixels whose red channel beats green and blue by `margin` steps, and the
// same for green.
struct Coverage {
  long long red = 0, green = 0;
};
Coverage coverage(const RgbImage& image, int margin = 40) {
  Coverage c;
  for (std::size_t i = 0; i < image.pixels.size(); i += 3) {
    const int r = image.pixels[i], g = image.pixels[i + 1], b = image.pixels[i + 2];
    c.red += r > g + margin && r > b + margin;
    c.green += g > r + margin && g > b + margin;
  }
  return c;
}

// Rows of `image` in which at least half of the pixels are red.
int redRows(const RgbImage& image) {
  int rows = 0;
  for (int y = 0; y < image.height; ++y) {
    int red = 0;
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.row(y) + 3 * x;
      red += p[0] > p[1] + 40 && p[0] > p[2] + 40;
    }
    rows += 2 * red >= image.width;
  }
  return rows;
}

// A scene of boxes with edges at every angle, shifted by `shift`.
Mesh boxField(glm::dvec3 shift) {
  Mesh mesh;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 4; ++j) {
      const glm::dvec3 lo = shift + glm::dvec3(-2.9 + 1.01 * i, -1.7 + 0.93 * j, -3.1 - 0.57 * ((i + 2 * j) % 4));
      const Rgba8 color{static_cast<std::uint8_t>(60 + 30 * i), static_cast<std::uint8_t>(50 + 40 * j),
                        static_cast<std::uint8_t>(210 - 25 * i), 255};
      test::addBox(mesh, lo, lo + glm::dvec3(0.47 + 0.03 * j, 0.39 + 0.05 * i, 0.61), color);
    }
  }
  test::addQuadZ(mesh, shift + glm::dvec3(0.2, 0.1, -6.7), 5.0, 3.5, {150, 140, 110, 255});
  return mesh;
}

// The eye of frame k of a slow orbit around the box field: steps of about a
// millimetre, well under what a float holds at 1e7 m (1 m spacing).
glm::dvec3 orbitEye(int k) {
  const double a = 0.35 + 0.0004 * k;
  return {2.3 * std::sin(a), 0.41 + 0.0003 * k, 1.2 + 2.3 * (1.0 - std::cos(a))};
}

// Invariant 7 along a path: every frame at 1e7 m equals the same frame at
// the origin (tolerance: one 8-bit step on at most 0.5% of the pixels, as
// the single-frame test of scene_renderer_test.cpp), and the frame-to-frame
// change is the same in both (a jittering eye would move the far images
// by whole metres, or not at all, between frames).
TEST_F(ExtremeCasesTest, APathFarFromTheOriginDrawsEveryFrameAsAtTheOrigin) {
  const glm::dvec3 shift(1.0e7, -1.0e7, 1.0e7);
  const Mesh near_mesh = boxField(glm::dvec3(0.0)), far_mesh = boxField(shift);
  const int w = 96, h = 72;
  const auto frame = [&](const Mesh& mesh, glm::dvec3 offset, int k) {
    Camera camera =
        lookAt(orbitEye(k) + offset, offset + glm::dvec3(0.0, 0.0, -3.5), {0.0, 1.0, 0.0}, 50.0 * kPi / 180.0);
    camera.near_m = 0.01;
    camera.far_m = 1000.0;
    return render(mesh, camera, test::symmetricFrustum(camera, double(w) / h), w, h);
  };
  const long long total = static_cast<long long>(w) * h;
  RgbImage previous_near, previous_far;
  long long worst = 0;
  for (int k = 0; k < 12; ++k) {
    const RgbImage a = frame(near_mesh, glm::dvec3(0.0), 25 * k), b = frame(far_mesh, shift, 25 * k);
    const test::Difference d = test::difference(a, b);
    worst = std::max(worst, d.pixels_over(0));
    EXPECT_LE(d.max_error, 1) << "frame " << k;
    EXPECT_LE(d.pixels_over(0), total / 200) << "frame " << k;
    if (k > 0) {
      const long long moved_near = test::difference(previous_near, a).pixels_over(1);
      const long long moved_far = test::difference(previous_far, b).pixels_over(1);
      EXPECT_GT(moved_near, 0) << "the path must move the image, frame " << k;
      EXPECT_NEAR(double(moved_far), double(moved_near), 0.02 * total + 2) << "frame " << k;
    }
    previous_near = a;
    previous_far = b;
  }
  std::printf("path at 1e7 m: 12 frames, at most %lld of %lld pixels differ from the origin's frame\n", worst, total);
}

// Near 1e-3 m, far 1e7 m. At distance d two quads 0.001 d apart, the nearer
// one red and covering the left half of the view, the farther one green and
// covering all of it: the left half must be red, the right half green, at
// every d. With a conventional [0, 1] depth buffer of 24 bits this view
// would resolve nothing beyond about 4 m; reversed-Z float depth keeps a
// relative precision near 2^-24 everywhere.
TEST_F(ExtremeCasesTest, NearAThousandthAndFarTenThousandKilometresWithoutZFighting) {
  const int w = 64, h = 48;
  Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 1.0e-3, 1.0e7, 60.0);
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  for (double d : {0.01, 1.0, 100.0, 1.0e4, 1.0e6, 5.0e6}) {
    const Mesh mesh = test::quadsAThousandthApart(camera, double(w) / h, d);
    const RgbImage image = render(mesh, camera, frustum, w, h);
    const Coverage c = coverage(image);
    EXPECT_EQ(c.red, static_cast<long long>(w / 2) * h) << "distance " << d;
    EXPECT_EQ(c.green, static_cast<long long>(w / 2) * h) << "distance " << d;
    std::printf("depth range 1e-3..1e7, surfaces 0.1%% apart at %g m: %lld red (nearer), %lld green of %d pixels\n", d,
                c.red, c.green, w * h);
  }
}

// A quad whose half-height is half of what the field of view shows at its
// distance covers the middle half of the rows, at 1 and at 170 degrees.
TEST_F(ExtremeCasesTest, FieldsOfViewOfOneAndHundredSeventyDegreesCoverThePredictedRows) {
  const int w = 80, h = 64;
  for (double fov_deg : {1.0, 170.0}) {
    Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 0.01, 1.0e5, fov_deg);
    const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
    const double d = 50.0;
    const double half_view = d * std::tan(camera.fov_y_rad * 0.5);
    Mesh mesh;
    test::addQuadZ(mesh, {0.0, 0.0, -d}, 2.0 * half_view * w / h, 0.5 * half_view, {220, 40, 40, 255});
    const RgbImage image = render(mesh, camera, frustum, w, h);
    EXPECT_EQ(redRows(image), h / 2) << fov_deg << " degrees";
    std::printf("fov %g deg: a quad of half the view's height at %g m covers %d of %d rows (expected %d)\n", fov_deg, d,
                redRows(image), h, h / 2);
  }
}

// The 2x2 stitching of scene_renderer_test.cpp on a 16x1 wall: the end
// tiles' frusta lie far off the axis (their centre is 7.5 tile widths from
// it). Same tolerance: at most 0.2% of pixels differ, 0.02% by more than
// one step.
TEST_F(ExtremeCasesTest, ASixteenByOneWallStitchesIntoTheWholeImage) {
  const WallConfig wall = parseWallConfig(R"({
    "name": "test 16x1",
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [6.4, 0, 0], "top_left_m": [0, 0.5, 0],
             "columns": 16, "rows": 1, "tile_pixels": [32, 40], "bezel_m": [0, 0]}
  })",
                                          "test-16x1.json");
  ASSERT_EQ(wall.tileCount(), 16);
  const int wall_w = wall.wallWidthPx(), wall_h = wall.wallHeightPx();
  Mesh mesh;
  for (int i = 0; i < 40; ++i) {
    const double x = -30.0 + 1.53 * i, z = -4.0 - 0.37 * (i % 7);
    test::addBox(mesh, {x, -0.4 + 0.05 * (i % 5), z}, {x + 0.9, 0.5 + 0.04 * (i % 3), z + 0.6},
                 {static_cast<std::uint8_t>(40 + 5 * i), static_cast<std::uint8_t>(230 - 5 * i), 120, 255});
  }
  test::addQuadZ(mesh, {0.0, 0.0, -9.0}, 60.0, 3.0, {150, 150, 120, 255});
  Camera camera = lookAt({0.3, 0.2, 1.5}, {0.0, 0.0, -5.0}, {0.0, 1.0, 0.0}, 30.0 * kPi / 180.0);
  camera.near_m = 0.05;
  camera.far_m = 500.0;
  RgbImage stitched(wall_w, wall_h);
  for (int tile = 0; tile < wall.tileCount(); ++tile) {
    const RgbImage part =
        render(mesh, camera, tileFrustum(wall, camera, tile), wall.tile_width_px, wall.tile_height_px);
    for (int y = 0; y < part.height; ++y) {
      std::copy(part.row(y), part.row(y) + 3 * part.width,
                stitched.row(wall.tileOffsetYPx(tile) + y) + 3 * wall.tileOffsetXPx(tile));
    }
    if (tile == 0 || tile == 15) {
      EXPECT_LT(test::skyShare(part), 0.9) << "end tile " << tile << " shows the scene";
    }
  }
  const RgbImage whole = render(mesh, camera, pixelRectFrustum(wall, camera, 0, 0, wall_w, wall_h), wall_w, wall_h);
  const test::Difference d = test::difference(stitched, whole);
  const long long total = static_cast<long long>(wall_w) * wall_h;
  std::printf("16x1 wall of %dx%d tiles: %lld of %lld pixels differ, %lld by more than one step\n", wall.tile_width_px,
              wall.tile_height_px, d.pixels_over(0), total, d.pixels_over(1));
  EXPECT_LE(d.pixels_over(0), total / 500);
  EXPECT_LE(d.pixels_over(1), total / 5000);
}

// A fresh directory per test, removed afterwards.
struct TempDir : test::TestDir {
  TempDir() : test::TestDir("tessera_extreme_cases_test") {}
};

// The eye exactly on the face of a leaf's box (the plane x = box.min.x,
// looking along +x into the leaf), then at the centre of the largest leaf,
// inside the plant. Selection with frustum culling and no budget, LOD off,
// drawn by the node renderer, against the in-memory renderer of the same
// mesh; tolerance as for any dataset image against the mesh (16-bit
// positions, 8-bit normals; node_renderer_test.cpp): PSNR >= 40 dB, <= 0.5%
// of pixels off by more than 2/255, <= 0.2% by more than 32/255. With LOD
// on at 1 px, every leaf whose box holds the eye is drawn at level 0.
TEST_F(ExtremeCasesTest, ACameraOnANodeFaceOrInsideTheModelDrawsWhatTheMeshDraws) {
  TempDir dir;
  PlantOptions plant;
  plant.target_triangles = 30000;
  plant.seed = 7;
  const Mesh mesh = generatePlant(plant);
  builder::BuildOptions options;
  options.output_dir = (dir.path / "plant.tess").string();
  options.max_triangles_per_leaf = 1500;
  options.memory_bytes = 512u << 20;
  options.visibility = false;
  builder::MeshTriangleSource source(mesh, "plant");
  builder::BuildSummary summary;
  std::string error;
  ASSERT_TRUE(builder::buildDataset(source, options, summary, error)) << error;
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open(options.output_dir, error)) << error;
  const dataset::Hierarchy& hier = reader.hierarchy();

  const int w = 160, h = 120;
  const WallConfig wall = parseWallConfig(R"({
    "name": "test 1x1",
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [1.6, 0, 0], "top_left_m": [0, 1.2, 0],
             "columns": 1, "rows": 1, "tile_pixels": [160, 120], "bezel_m": [0, 0]}
  })",
                                          "test-1x1.json");
  // The largest leaf, and an eye on its -x face and one at its centre.
  std::uint32_t leaf = 0;
  for (std::uint32_t i = 0; i < hier.nodes.size(); ++i) {
    const auto& n = hier.nodes[i];
    if (n.child_count == 0 && n.level_count > 0 &&
        (hier.nodes[leaf].child_count != 0 || n.levels[0].triangle_count > hier.nodes[leaf].levels[0].triangle_count)) {
      leaf = i;
    }
  }
  ASSERT_EQ(hier.nodes[leaf].child_count, 0);
  const Box3 box = hier.nodes[leaf].box;
  const glm::dvec3 centre = box.center();
  const glm::dvec3 on_face(box.min.x, centre.y, centre.z);

  NodeRenderer nodes;
  ASSERT_TRUE(nodes.init(w, h, {128ull << 20, 0}, error)) << error;
  selection::Selector selector(hier);
  struct Case {
    const char* name;
    glm::dvec3 eye, target;
  };
  for (const Case& c : {Case{"on the -x face of a leaf", on_face, on_face + glm::dvec3(10.0, 0.3, -0.2)},
                        Case{"inside the largest leaf", centre, centre + glm::dvec3(-4.0, 7.0, -1.0)}}) {
    SCOPED_TRACE(c.name);
    Camera camera = lookAt(c.eye, c.target, {0.0, 0.0, 1.0}, 70.0 * kPi / 180.0);
    camera.near_m = 0.05;
    camera.far_m = 2000.0;
    const selection::SelectionView view = selection::tileView(wall, camera, 0);
    selection::SelectionSettings settings;
    settings.visibility = selection::VisibilityMode::kApproximate;
    settings.lod = false;
    selector.begin(view, settings);
    std::vector<NodeKey> keys;
    for (const selection::DrawItem& d : selector.draws()) {
      auto geometry = std::make_shared<dataset::NodeGeometry>();
      ASSERT_TRUE(reader.loadLevel(d.node, d.level, *geometry, error)) << error;
      const NodeKey key{d.node, static_cast<std::uint32_t>(d.level)};
      const UploadResult put = nodes.upload(key, hier.nodes[d.node].origin, geometry);
      EXPECT_TRUE(put == UploadResult::kQueued || put == UploadResult::kAlreadyPresent) << uploadResultName(put);
      keys.push_back(key);
    }
    nodes.pumpUploads(0);
    nodes.beginFrame(camera, tileFrustum(wall, camera, 0));
    const NodeDrawStats stats = nodes.draw(keys);
    EXPECT_EQ(stats.levels_not_resident, 0u);
    const RgbImage from_dataset = nodes.readback();
    const RgbImage from_mesh = render(mesh, camera, tileFrustum(wall, camera, 0), w, h);
    const test::Difference d = test::difference(from_dataset, from_mesh);
    const long long total = static_cast<long long>(w) * h;
    std::printf(
        "eye %s: %zu of %zu nodes drawn, PSNR %.1f dB, %lld over 2/255, %lld over 32/255 of %lld pixels; "
        "%d%% sky\n",
        c.name, keys.size(), hier.nodes.size(), d.stats.psnr_db, d.pixels_over(2), d.pixels_over(32), total,
        static_cast<int>(100 * test::skyShare(from_mesh)));
    EXPECT_LT(test::skyShare(from_mesh), 0.95) << "the view must show some of the plant";
    EXPECT_GE(d.stats.psnr_db, 40.0);
    EXPECT_LE(d.pixels_over(2), total / 200);
    EXPECT_LE(d.pixels_over(32), total / 500);

    // LOD on: leaves whose boxes hold the eye (the face counts) at level 0.
    settings.lod = true;
    settings.threshold_px = 1.0;
    selector.begin(view, settings);
    int around_eye = 0;
    for (const selection::DrawItem& item : selector.draws()) {
      const Box3& b = hier.nodes[item.node].box;
      if (selection::distanceToBox(b, c.eye) == 0.0) {
        ++around_eye;
        EXPECT_EQ(item.level, 0) << "node " << item.node << " holds the eye";
      }
    }
    EXPECT_GE(around_eye, 1);
  }
}

}  // namespace
}  // namespace tessera
