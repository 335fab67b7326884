// The out-of-core renderer (EGL surfaceless, llvmpipe): a dataset built by
// the builder and drawn leaf by leaf at level 0 gives SceneRenderer's image
// of the same mesh; uploads respect their per-frame budget and the arena its
// capacity; a node 1e7 m from the origin renders as at the origin.
// Each test skips (GTEST_SKIP) when no OpenGL 4.5 core context can be made.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "common/camera.h"
#include "dataset/dataset_reader.h"
#include "dataset/dataset_writer.h"
#include "image_io/image_io.h"
#include "input/plant_generator.h"
#include "render/node_renderer.h"
#include "render/platform.h"
#include "render/scene_renderer.h"
#include "tests/common/test_dir.h"
#include "tests/render/render_test_util.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using dataset::NodeGeometry;

// A fresh directory per test, removed afterwards.
struct TempDir : test::TestDir {
  TempDir() : test::TestDir("tessera_node_renderer_test") {}
};

// Draws every leaf of `dir` at level 0, as tessera-render --dataset does.
RgbImage renderDatasetLeaves(const std::string& dir, const Camera& camera, const Frustum& frustum, int width,
                             int height, std::uint64_t* triangles = nullptr) {
  dataset::DatasetReader reader;
  std::string error;
  EXPECT_TRUE(reader.open(dir, error)) << error;
  NodeRenderer renderer;
  EXPECT_TRUE(renderer.init(width, height, {64ull << 20, 0}, error)) << error;
  std::vector<NodeKey> keys;
  const dataset::Hierarchy& h = reader.hierarchy();
  for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
    if (h.nodes[i].child_count != 0 || h.nodes[i].level_count == 0) continue;
    auto geometry = std::make_shared<NodeGeometry>();
    EXPECT_TRUE(reader.loadLevel(i, 0, *geometry, error)) << error;
    EXPECT_EQ(renderer.upload({i, 0}, h.nodes[i].origin, geometry), UploadResult::kQueued);
    keys.push_back({i, 0});
  }
  renderer.pumpUploads(0);
  renderer.beginFrame(camera, frustum);
  const NodeDrawStats stats = renderer.draw(keys);
  EXPECT_EQ(stats.levels_not_resident, 0u);
  if (triangles != nullptr) *triangles = stats.triangles;
  return renderer.readback();
}

class NodeRendererTest : public test::GlTest {};

// The builder quantizes positions to 16 bits of each node box and normals to
// 8-bit octahedral, and reorders vertices and triangle corners; the in-memory
// path keeps float offsets and 10-bit normals of the input. So edges move by
// a small fraction of a pixel and shades by a step or two. Tolerance on the
// 20k-triangle plant at 320x240: PSNR >= 40 dB, at most 0.5% of pixels off
// by more than 2/255 and at most 0.2% by more than 32/255 (an edge pixel
// that took the other surface). Measured here: 51.7 dB, 14 and 8 of 76800.
TEST_F(NodeRendererTest, DatasetLeavesAtLevelZeroMatchTheInMemoryRenderer) {
  TempDir dir;
  PlantOptions plant;
  plant.target_triangles = 20000;
  plant.seed = 5;
  const Mesh mesh = generatePlant(plant);
  builder::BuildOptions options;
  options.output_dir = (dir.path / "plant.tess").string();
  options.max_triangles_per_leaf = 2000;
  options.memory_bytes = 512u << 20;
  options.visibility = false;
  builder::MeshTriangleSource source(mesh, "plant");
  builder::BuildSummary summary;
  std::string error;
  ASSERT_TRUE(builder::buildDataset(source, options, summary, error)) << error;
  ASSERT_GT(summary.leaves, 4u);

  const int w = 320, h = 240;
  Camera camera = lookAt({-120.0, -90.0, 60.0}, {0.0, 0.0, 10.0}, {0.0, 0.0, 1.0}, 50.0 * test::kPi / 180.0);
  camera.near_m = 0.5;
  camera.far_m = 1000.0;
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);

  std::uint64_t triangles = 0;
  const RgbImage out_of_core = renderDatasetLeaves(options.output_dir, camera, frustum, w, h, &triangles);
  EXPECT_EQ(triangles, mesh.triangleCount());
  SceneRenderer scene;
  ASSERT_TRUE(scene.init(w, h, error)) << error;
  scene.setMesh(mesh);
  scene.draw(camera, frustum);
  const RgbImage in_memory = scene.readback();

  const test::Difference d = test::difference(out_of_core, in_memory);
  const long long total = static_cast<long long>(w) * h;
  std::printf(
      "dataset level 0 vs in-memory: PSNR %.1f dB, %lld of %lld pixels over 2/255, %lld over 32/255, "
      "max %d/255; %d%% of the image is sky\n",
      d.stats.psnr_db, d.pixels_over(2), total, d.pixels_over(32), d.max_error,
      static_cast<int>(100 * test::skyShare(in_memory)));
  if (std::getenv("TESSERA_TEST_DUMP") != nullptr) {
    writeImage("dataset-level0.png", out_of_core, error);
    writeImage("in-memory.png", in_memory, error);
  }
  EXPECT_LT(test::skyShare(in_memory), 0.9);  // the plant is really in view
  EXPECT_GE(d.stats.psnr_db, 40.0);
  EXPECT_LE(d.pixels_over(2), total / 200);
  EXPECT_LE(d.pixels_over(32), total / 500);
}

// A handmade level: the mesh's positions relative to `origin`.
std::shared_ptr<NodeGeometry> geometryOf(const Mesh& mesh, const glm::dvec3& origin) {
  auto g = std::make_shared<NodeGeometry>();
  for (const glm::dvec3& p : mesh.positions) g->positions.push_back(glm::vec3(p - origin));
  for (const glm::vec3& n : mesh.normals) g->normals.push_back(dataset::packNormal2101010(n));
  g->colors = mesh.colors;
  g->indices = mesh.indices;
  return g;
}

TEST_F(NodeRendererTest, UploadsKeepToTheirBudgetAndTheArenaToItsCapacity) {
  Mesh big, small;
  for (int i = 0; i < 40; ++i) {
    test::addBox(big, {-2.0 + 0.1 * i, -1.0, -8.0}, {-1.95 + 0.1 * i, 1.0, -7.5}, {200, 80, 40, 255});
  }
  test::addQuadZ(small, {0.0, 0.0, -9.0}, 3.0, 3.0, {40, 90, 200, 255});
  const auto big_geometry = geometryOf(big, {0.0, 0.0, -8.0});
  const auto small_geometry = geometryOf(small, {0.0, 0.0, -9.0});
  const std::uint64_t big_bytes = big.positions.size() * 20 + big.indices.size() * 4;  // 960 vertices, 1440 indices
  const std::uint64_t small_bytes = small.positions.size() * 20 + small.indices.size() * 4;
  ASSERT_EQ(big_bytes % 20, 0u);
  ASSERT_EQ(small_bytes, 4 * 20 + 6 * 4);

  NodeRenderer renderer;
  std::string error;
  const std::uint64_t budget = 4096;
  ASSERT_TRUE(renderer.init(64, 48, {big_bytes + 200, budget}, error)) << error;
  EXPECT_EQ(renderer.arenaBytes(), big_bytes + 200);
  EXPECT_EQ(renderer.upload({7, 0}, {0.0, 0.0, -8.0}, big_geometry), UploadResult::kQueued);
  EXPECT_EQ(renderer.upload({7, 0}, {0.0, 0.0, -8.0}, big_geometry), UploadResult::kAlreadyPresent);
  EXPECT_EQ(renderer.usedBytes(), big_bytes);
  EXPECT_EQ(renderer.pendingUploadBytes(), big_bytes);
  // 104 bytes rounded up to 120; 200 are left.
  EXPECT_EQ(renderer.upload({9, 0}, {0.0, 0.0, -9.0}, small_geometry), UploadResult::kQueued);
  EXPECT_EQ(renderer.usedBytes(), big_bytes + 120);
  EXPECT_EQ(renderer.upload({9, 1}, {0.0, 0.0, -9.0}, small_geometry), UploadResult::kNoSpace);
  EXPECT_EQ(renderer.upload({9, 2}, {0.0, 0.0, -9.0}, geometryOf(big, {})), UploadResult::kNoSpace);
  NodeRenderer tiny;
  ASSERT_TRUE(tiny.init(8, 8, {100, 0}, error)) << error;
  EXPECT_EQ(tiny.upload({0, 0}, {}, big_geometry), UploadResult::kTooLarge);
  EXPECT_EQ(tiny.upload({0, 0}, {}, std::make_shared<NodeGeometry>()), UploadResult::kEmpty);

  // The big level takes ceil(big_bytes / budget) pumps and is not drawn before.
  const Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 40.0);
  const Frustum frustum = test::symmetricFrustum(camera, 64.0 / 48.0);
  const NodeKey keys[] = {{7, 0}, {9, 0}};
  std::uint64_t copied = 0;
  int pumps = 0;
  while (!renderer.isResident({7, 0})) {
    const UploadStats stats = renderer.pumpUploads();
    EXPECT_LE(stats.bytes, budget);
    EXPECT_GT(stats.bytes, 0u);
    copied += stats.bytes;
    ++pumps;
    if (!renderer.isResident({7, 0})) {
      renderer.beginFrame(camera, frustum);
      EXPECT_EQ(renderer.draw(keys).levels_not_resident, 2u);
    }
    ASSERT_LT(pumps, 100);
  }
  EXPECT_EQ(pumps, static_cast<int>((big_bytes + budget - 1) / budget));
  renderer.pumpUploads();
  EXPECT_TRUE(renderer.isResident({9, 0}));
  EXPECT_EQ(renderer.pendingUploadBytes(), 0u);
  renderer.beginFrame(camera, frustum);
  const NodeDrawStats drawn = renderer.draw(keys);
  EXPECT_EQ(drawn.levels_drawn, 2u);
  EXPECT_EQ(drawn.triangles, big.triangleCount() + small.triangleCount());
  const RgbImage budgeted = renderer.readback();

  // The same image as one unlimited upload, and the same as SceneRenderer.
  NodeRenderer at_once;
  ASSERT_TRUE(at_once.init(64, 48, {1u << 20, 0}, error)) << error;
  at_once.upload({7, 0}, {0.0, 0.0, -8.0}, big_geometry);
  at_once.upload({9, 0}, {0.0, 0.0, -9.0}, small_geometry);
  EXPECT_EQ(at_once.pumpUploads().levels_completed, 2u);
  at_once.beginFrame(camera, frustum);
  at_once.draw(keys);
  EXPECT_EQ(test::difference(budgeted, at_once.readback()).pixels_over(0), 0);
  Mesh both = big;
  test::append(both, small);
  SceneRenderer scene;
  ASSERT_TRUE(scene.init(64, 48, error)) << error;
  scene.setMesh(both);
  scene.draw(camera, frustum);
  EXPECT_LE(test::difference(budgeted, scene.readback()).pixels_over(1), 0);

  // Releasing gives the bytes back; a cancelled upload copies nothing more.
  renderer.release({7, 0});
  EXPECT_FALSE(renderer.isPresent({7, 0}));
  EXPECT_EQ(renderer.usedBytes(), 120u);
  EXPECT_EQ(renderer.upload({9, 1}, {0.0, 0.0, -9.0}, small_geometry), UploadResult::kQueued);
  renderer.release({9, 1});
  EXPECT_EQ(renderer.pendingUploadBytes(), 0u);
  EXPECT_EQ(renderer.pumpUploads().bytes, 0u);
  renderer.releaseAll();
  EXPECT_EQ(renderer.usedBytes(), 0u);
  EXPECT_EQ(renderer.largestFreeBytes(), renderer.arenaBytes());
}

// Invariant 7 through the dataset: the same boxes written at the origin and
// 1e7 m away, drawn with the eye moved alike, give the same image. The node
// boxes move with the scene, so quantization is the same up to double
// rounding of the shifted coordinates. Tolerance: as SceneRenderer's own
// test, no pixel off by more than 1/255 and at most 0.5% off at all.
TEST_F(NodeRendererTest, NodeFarFromTheOriginRendersAsAtTheOrigin) {
  TempDir dir;
  const auto write = [&](const std::string& name, const glm::dvec3& shift) {
    dataset::DatasetWriter writer;
    dataset::WriterOptions options;
    options.has_colors = true;
    options.normal_bits = 16;
    std::string error;
    EXPECT_TRUE(writer.open((dir.path / name).string(), options, error)) << error;
    Box3 all;
    Mesh parts[2];
    test::addBox(parts[0], shift + glm::dvec3(-0.73, -0.41, -3.3), shift + glm::dvec3(0.29, 0.37, -2.1),
                 {220, 60, 40, 255});
    test::addBox(parts[0], shift + glm::dvec3(0.13, -0.9, -4.7), shift + glm::dvec3(1.1, 0.7, -3.9),
                 {40, 200, 90, 255});
    test::addQuadZ(parts[1], shift + glm::dvec3(0.1, 0.1, -6.3), 3.3, 2.7, {90, 90, 230, 255});
    for (const Mesh& m : parts) all.extend(bounds(m));
    const dataset::NodeId root = writer.addNode(dataset::kNoNode, all);
    for (const Mesh& m : parts) {
      const dataset::NodeId child = writer.addNode(root, bounds(m));
      EXPECT_TRUE(writer.addLevel(child, dataset::MeshView::of(m), 0.0f, error)) << error;
    }
    EXPECT_TRUE(writer.finish(error)) << error;
    return (dir.path / name).string();
  };
  const glm::dvec3 shift(1e7, 1e7, 0.0);
  const std::string near_dir = write("near.tess", glm::dvec3(0.0));
  const std::string far_dir = write("far.tess", shift);
  const glm::dvec3 eye(0.37, 0.53, 1.1), target(0.05, -0.1, -3.0);
  const auto render = [&](const std::string& d, const glm::dvec3& offset) {
    Camera camera = lookAt(eye + offset, target + offset, {0.0, 1.0, 0.0}, 50.0 * test::kPi / 180.0);
    camera.near_m = 0.01;
    camera.far_m = 1000.0;
    return renderDatasetLeaves(d, camera, test::symmetricFrustum(camera, 96.0 / 72.0), 96, 72);
  };
  const RgbImage at_origin = render(near_dir, glm::dvec3(0.0));
  const RgbImage far_away = render(far_dir, shift);
  const test::Difference d = test::difference(at_origin, far_away);
  const long long total = 96 * 72;
  std::printf("dataset at 1e7 m: %lld of %lld pixels differ, max error %d/255\n", d.pixels_over(0), total, d.max_error);
  EXPECT_LE(d.max_error, 1);
  EXPECT_LE(d.pixels_over(0), total / 200);
  EXPECT_LT(test::skyShare(far_away), 0.5);
}

// kAuto's back pass covers every level drawn since beginFrame(), over
// several draw() calls, and those coverInBackPass() names without drawing
// them (a leaf that faces away by its normal cone): the first frame's probe
// counts the back faces, and the next frame draws them, so its image is
// kDraw's.
TEST_F(NodeRendererTest, BackPassCoversEveryDrawOfTheFrame) {
  Mesh box, quad;
  test::addBox(box, {-1.2, -0.5, -7.0}, {-0.2, 0.5, -6.0}, {200, 80, 40, 255});
  test::addQuadZ(quad, {0.6, 0.0, -6.5}, 0.6, 0.6, {40, 90, 200, 255});
  for (std::size_t t = 0; t < quad.indices.size(); t += 3) std::swap(quad.indices[t + 1], quad.indices[t + 2]);
  const Camera camera = test::cameraLookingDownZ({0.0, 0.2, 0.0}, 0.1, 100.0, 40.0);
  const Frustum frustum = test::symmetricFrustum(camera, 64.0 / 48.0);
  const NodeKey box_key{1, 0}, quad_key{2, 0};
  const auto render = [&](BackFaces mode, int frames, BackFaceFrame* measured, bool quad_in_back_pass_only = false) {
    NodeRenderer renderer;
    std::string error;
    NodeRendererSettings settings;
    settings.back_faces = mode;
    EXPECT_TRUE(renderer.init(64, 48, settings, error)) << error;
    renderer.upload(box_key, {-0.7, 0.0, -6.5}, geometryOf(box, {-0.7, 0.0, -6.5}));
    renderer.upload(quad_key, {0.6, 0.0, -6.5}, geometryOf(quad, {0.6, 0.0, -6.5}));
    renderer.pumpUploads(0);
    RgbImage image;
    for (int f = 0; f < frames; ++f) {
      renderer.beginFrame(camera, frustum);
      renderer.draw(std::span<const NodeKey>(&box_key, 1));
      if (quad_in_back_pass_only) {
        renderer.coverInBackPass(std::span<const NodeKey>(&quad_key, 1));
      } else {
        renderer.draw(std::span<const NodeKey>(&quad_key, 1));
      }
      renderer.finish();
      if (measured) measured[f] = renderer.backFaces();
      image = renderer.readback();
    }
    return image;
  };
  const RgbImage both = render(BackFaces::kDraw, 1, nullptr);
  const RgbImage culled = render(BackFaces::kCull, 1, nullptr);
  BackFaceFrame measured[2];
  const RgbImage automatic = render(BackFaces::kAuto, 2, measured);
  const long long quad_pixels = test::difference(culled, both).pixels_over(0);
  EXPECT_GT(quad_pixels, 100) << "the reversed quad is drawn with kDraw only";
  EXPECT_EQ(test::difference(automatic, both).pixels_over(0), 0);
  for (const BackFaceFrame& m : measured) {
    EXPECT_TRUE(m.back_pass);
    EXPECT_TRUE(m.found);
    EXPECT_EQ(m.pixels, static_cast<std::uint64_t>(quad_pixels));
  }
  EXPECT_FALSE(measured[0].shown);
  EXPECT_TRUE(measured[1].shown);

  // The quad only in the back pass: found and drawn alike under kAuto;
  // under kCull and kDraw there is no back pass and nothing of it is drawn.
  const RgbImage covered = render(BackFaces::kAuto, 2, measured, true);
  EXPECT_EQ(test::difference(covered, both).pixels_over(0), 0);
  EXPECT_EQ(measured[0].pixels, static_cast<std::uint64_t>(quad_pixels));
  EXPECT_TRUE(measured[1].shown);
  EXPECT_EQ(test::difference(render(BackFaces::kCull, 1, nullptr, true), culled).pixels_over(0), 0);
  EXPECT_EQ(test::difference(render(BackFaces::kDraw, 1, nullptr, true), culled).pixels_over(0), 0);
}

}  // namespace
}  // namespace tessera
