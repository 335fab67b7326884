// The ray tracer of a dataset out of core (LevelScene, NodeTracer) against
// the GL one (NodeRenderer, EGL surfaceless, llvmpipe) on datasets the real
// builder makes of the plant: every leaf at level 0 inside and outside the
// site and in a skewed tile of a 2x2 wall, a coarse mix of levels chosen by
// the selection (inner nodes' HLOD and leaves at levels 1 and up), back
// faces culled, and the plant 1e7 m from the origin; the tolerance of
// tests/raytrace/trace_test_util.h. Negative controls: one instance moved by
// its node's width, and one leaf left out, must fail it.
// Without GL: what the level scenes charge (their bytes add up to what
// Embree's monitor holds, under a bound a cache can reserve), builds on
// several threads while frames are traced, and refused geometry.
// Tests that compare with GL skip when no OpenGL 4.5 core context can be
// made; the rest run everywhere.
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "common/camera.h"
#include "common/image.h"
#include "common/wall.h"
#include "dataset/dataset_reader.h"
#include "input/plant_generator.h"
#include "raytrace/level_scene.h"
#include "raytrace/node_tracer.h"
#include "raytrace/trace_device.h"
#include "render/back_faces.h"
#include "render/node_renderer.h"
#include "selection/selection_view.h"
#include "selection/selector.h"
#include "tests/raytrace/trace_test_util.h"
#include "tests/render/render_test_util.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using dataset::NodeGeometry;
using test::compare;
using test::Comparison;
using test::expectSameImage;
using test::kToleranceShare;

constexpr int kWidth = 320, kHeight = 256;

// A dataset of the plant built once a process by the real builder: 60000
// triangles in leaves of at most 1500, with levels of detail and HLOD.
// Removed at exit.
class PlantDataset {
 public:
  explicit PlantDataset(const glm::dvec3& shift) {
    dir_ = fs::temp_directory_path() /
           ("tessera_node_tracer_test_" + std::to_string(::getpid()) + "_" + std::to_string(shift.x));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    PlantOptions plant;
    plant.target_triangles = 60000;
    plant.seed = 7;
    Mesh mesh = generatePlant(plant);
    for (glm::dvec3& p : mesh.positions) p += shift;
    triangles_ = mesh.triangleCount();
    builder::BuildOptions options;
    options.output_dir = (dir_ / "plant.tess").string();
    options.max_triangles_per_leaf = 1500;
    options.memory_bytes = 512u << 20;
    options.visibility = false;
    options.threads = 2;
    builder::MeshTriangleSource source(mesh, "plant");
    builder::BuildSummary summary;
    std::string error;
    built_ = builder::buildDataset(source, options, summary, error) && reader_.open(options.output_dir, error);
    error_ = error;
  }
  ~PlantDataset() {
    reader_.close();
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  bool built() const { return built_; }
  const std::string& error() const { return error_; }
  const dataset::Hierarchy& hierarchy() const { return reader_.hierarchy(); }
  std::uint64_t triangles() const { return triangles_; }

  // Decoded once, then shared; `reversed`: a copy with every triangle
  // wound the other way (its front faces become back faces).
  std::shared_ptr<const NodeGeometry> level(NodeKey key, bool reversed = false) {
    auto& slot = (reversed ? reversed_ : levels_)[{key.node, key.level}];
    if (slot) return slot;
    auto g = std::make_shared<NodeGeometry>();
    if (reversed) {
      *g = *level(key);
      for (std::size_t t = 0; t < g->indices.size(); t += 3) std::swap(g->indices[t + 1], g->indices[t + 2]);
    } else {
      std::string error;
      EXPECT_TRUE(reader_.loadLevel(key.node, key.level, *g, error)) << error;
    }
    slot = g;
    return g;
  }

  // Every leaf at level 0, as tessera-render --dataset draws.
  std::vector<NodeKey> leaves() const {
    std::vector<NodeKey> keys;
    const dataset::Hierarchy& h = hierarchy();
    for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
      if (h.nodes[i].child_count == 0 && h.nodes[i].level_count > 0) keys.push_back({i, 0});
    }
    return keys;
  }

 private:
  fs::path dir_;
  dataset::DatasetReader reader_;
  bool built_ = false;
  std::string error_;
  std::uint64_t triangles_ = 0;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::shared_ptr<const NodeGeometry>> levels_, reversed_;
};

PlantDataset& plantAtOrigin() {
  static PlantDataset dataset(glm::dvec3(0.0));
  return dataset;
}

const glm::dvec3 kFarShift(1.0e7, -1.0e7, 1.0e7);

PlantDataset& plantFarAway() {
  static PlantDataset dataset(kFarShift);
  return dataset;
}

std::shared_ptr<TraceDevice> makeDevice(int threads = 2) {
  TraceDeviceOptions options;
  options.threads = threads;
  auto device = std::make_shared<TraceDevice>(options);
  std::string error;
  EXPECT_TRUE(device->init(error)) << error;
  return device;
}

// The nodes whose levels are wound the other way in a test (none but in
// the back-face test).
using Reversed = std::set<std::uint32_t>;

// The level scenes of one dataset on one device, built once each.
class LevelScenes {
 public:
  LevelScenes(PlantDataset& dataset, std::shared_ptr<TraceDevice> device, Reversed reversed = {})
      : dataset_(dataset), device_(std::move(device)), reversed_(std::move(reversed)) {}
  const LevelScene* scene(NodeKey key) {
    auto& scene = scenes_[{key.node, key.level}];
    if (!scene) {
      std::string error;
      scene = LevelScene::build(device_, *dataset_.level(key, reversed_.count(key.node) != 0), error);
      EXPECT_TRUE(scene) << error;
    }
    return scene.get();
  }
  // `keys` at their nodes' origins.
  std::vector<TracedLevel> levels(const std::vector<NodeKey>& keys) {
    std::vector<TracedLevel> out;
    for (const NodeKey& k : keys) out.push_back({scene(k), dataset_.hierarchy().nodes[k.node].origin});
    return out;
  }
  TraceDevice& device() { return *device_; }
  std::shared_ptr<TraceDevice> sharedDevice() { return device_; }
  std::size_t size() const { return scenes_.size(); }

 private:
  PlantDataset& dataset_;
  std::shared_ptr<TraceDevice> device_;
  Reversed reversed_;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::shared_ptr<const LevelScene>> scenes_;
};

RgbImage traceLevels(LevelScenes& scenes, const std::vector<TracedLevel>& levels, const Camera& camera,
                     const Frustum& frustum, bool cull = false, NodeTraceStats* out_stats = nullptr) {
  NodeTracer tracer(scenes.sharedDevice());
  std::string error;
  EXPECT_TRUE(tracer.init(kWidth, kHeight, error)) << error;
  tracer.setCullBackFaces(cull);
  NodeTraceStats stats;
  EXPECT_TRUE(tracer.draw(camera, frustum, levels, stats, error)) << error;
  EXPECT_EQ(stats.trace.rays, static_cast<std::uint64_t>(kWidth) * kHeight);
  EXPECT_EQ(stats.instances, levels.size());
  if (out_stats) *out_stats = stats;
  return tracer.image();
}

// NodeRenderer's image of `keys` at their nodes' origins.
RgbImage glLevels(PlantDataset& dataset, const std::vector<NodeKey>& keys, const Camera& camera, const Frustum& frustum,
                  bool cull = false, std::uint64_t* triangles = nullptr, const Reversed& reversed = {}) {
  NodeRenderer renderer;
  std::string error;
  NodeRendererSettings settings;
  settings.arena_bytes = 64ull << 20;
  settings.upload_budget_bytes_per_frame = 0;
  settings.back_faces = cull ? BackFaces::kCull : BackFaces::kDraw;
  EXPECT_TRUE(renderer.init(kWidth, kHeight, settings, error)) << error;
  for (const NodeKey& k : keys) {
    EXPECT_EQ(renderer.upload(k, dataset.hierarchy().nodes[k.node].origin,
                              dataset.level(k, reversed.count(k.node) != 0)),
              UploadResult::kQueued);
  }
  renderer.pumpUploads(0);
  renderer.beginFrame(camera, frustum);
  const NodeDrawStats stats = renderer.draw(keys);
  renderer.finish();
  EXPECT_EQ(stats.levels_not_resident, 0u);
  if (triangles) *triangles = stats.triangles;
  return renderer.readback();
}

// The tile at column 1, row 0 of a 2x2 wall: a skewed sub-frustum.
Frustum skewedTile(const Camera& camera) { return tileFrustum(test::wallOf(2, 2, kWidth, kHeight), camera, 1); }

class NodeTracerTest : public test::GlTest {
 protected:
  void SetUp() override {
    test::GlTest::SetUp();
    if (IsSkipped()) return;
    ASSERT_TRUE(plantAtOrigin().built()) << plantAtOrigin().error();
  }
};

TEST_F(NodeTracerTest, EveryLeafAtLevelZeroIsTheGlImage) {
  PlantDataset& plant = plantAtOrigin();
  const std::vector<NodeKey> leaves = plant.leaves();
  std::printf("plant dataset: %llu triangles, %zu nodes, %zu leaves\n", (unsigned long long)plant.triangles(),
              plant.hierarchy().nodes.size(), leaves.size());
  ASSERT_GE(leaves.size(), 30u);
  LevelScenes scenes(plant, makeDevice());
  const std::vector<TracedLevel> levels = scenes.levels(leaves);
  struct View {
    const char* name;
    Camera camera;
    Frustum frustum;
  };
  const Camera inside = test::plantInterior(), outside = test::plantExterior();
  const View views[] = {
      {"dataset leaves, plant inside", inside, test::symmetricFrustum(inside, double(kWidth) / kHeight)},
      {"dataset leaves, plant outside", outside, test::symmetricFrustum(outside, double(kWidth) / kHeight)},
      {"dataset leaves, outside, skewed tile", outside, skewedTile(outside)},
  };
  for (const View& view : views) {
    NodeTraceStats stats;
    const RgbImage traced = traceLevels(scenes, levels, view.camera, view.frustum, false, &stats);
    std::uint64_t gl_triangles = 0;
    const RgbImage gl = glLevels(plant, leaves, view.camera, view.frustum, false, &gl_triangles);
    EXPECT_LT(test::skyShare(gl), 0.7) << view.name;
    EXPECT_EQ(stats.triangles, plant.triangles());
    EXPECT_EQ(gl_triangles, plant.triangles());
    std::printf("%-40s %u instances, top level built in %.2f ms (%llu bytes), %.1f ms a frame\n", view.name,
                stats.instances, stats.tlas_build_ms, (unsigned long long)stats.tlas_bytes, stats.trace.frame_ms);
    expectSameImage(view.name, traced, gl);
  }
}

// The selection's own mix for the bottom-left tile of a 2x2 wall: the
// levels of detail of the wall's pixel density at a coarse error (8 px), so
// that distant parts of the site are drawn by inner nodes' HLOD and leaves
// at levels 1 and up.
TEST_F(NodeTracerTest, ACoarseMixOfLevelsIsTheGlImage) {
  PlantDataset& plant = plantAtOrigin();
  const WallConfig wall = test::wallOf(2, 2, kWidth, kHeight);
  LevelScenes scenes(plant, makeDevice());
  for (const Camera& camera : {test::plantExterior(), test::plantInterior()}) {
    selection::Selector selector(plant.hierarchy());
    selection::SelectionSettings settings;
    settings.visibility = selection::VisibilityMode::kAll;
    settings.threshold_px = 8.0;
    const int tile = wall.tileAt(0, 1);
    const selection::SelectionView view = selection::tileView(wall, camera, tile, 0.0);
    selector.begin(view, settings);
    std::vector<NodeKey> keys;
    int coarse = 0, inner = 0;
    for (const selection::DrawItem& d : selector.draws()) {
      keys.push_back({d.node, static_cast<std::uint32_t>(d.level)});
      coarse += d.level > 0;
      inner += plant.hierarchy().nodes[d.node].child_count > 0;
    }
    std::printf("selection at 8 px: %zu levels, %d of them coarser than level 0, %d of inner nodes\n", keys.size(),
                coarse, inner);
    EXPECT_GE(coarse, 3);
    EXPECT_LT(static_cast<std::size_t>(coarse), keys.size());
    const RgbImage traced = traceLevels(scenes, scenes.levels(keys), camera, view.frustum);
    const RgbImage gl = glLevels(plant, keys, camera, view.frustum);
    EXPECT_LT(test::skyShare(gl), 0.7);
    expectSameImage(inner > 0 ? "coarse mix with HLOD, bottom-left tile" : "coarse mix, bottom-left tile", traced, gl);
  }
}

// Every other leaf wound the other way round, so that its faces are back
// faces: culled, the surfaces behind them show, as GL_CULL_FACE shows them;
// drawn, they are lit as front faces (the headlight is two-sided).
TEST_F(NodeTracerTest, BackFacesCulledAndDrawnAsGlDoes) {
  PlantDataset& plant = plantAtOrigin();
  const std::vector<NodeKey> leaves = plant.leaves();
  Reversed reversed;
  for (std::size_t i = 0; i < leaves.size(); i += 2) reversed.insert(leaves[i].node);
  LevelScenes scenes(plant, makeDevice(), reversed);
  const Camera camera = test::plantExterior();
  const Frustum frustum = test::symmetricFrustum(camera, double(kWidth) / kHeight);
  NodeTraceStats drawn_stats, culled_stats;
  const RgbImage drawn = traceLevels(scenes, scenes.levels(leaves), camera, frustum, false, &drawn_stats);
  const RgbImage culled = traceLevels(scenes, scenes.levels(leaves), camera, frustum, true, &culled_stats);
  std::printf("half the leaves reversed: %llu back-face pixels drawn, %llu with back faces culled\n",
              (unsigned long long)drawn_stats.trace.back_face_pixels,
              (unsigned long long)culled_stats.trace.back_face_pixels);
  EXPECT_GT(drawn_stats.trace.back_face_pixels, drawn_stats.trace.rays / 10);
  // Culling counts the pixels whose nearest surface it culled: those the
  // drawn image shows as back faces.
  EXPECT_EQ(culled_stats.trace.back_face_pixels, drawn_stats.trace.back_face_pixels);
  const RgbImage gl_drawn = glLevels(plant, leaves, camera, frustum, false, nullptr, reversed);
  const RgbImage gl_culled = glLevels(plant, leaves, camera, frustum, true, nullptr, reversed);
  expectSameImage("half the leaves reversed, back faces drawn", drawn, gl_drawn);
  expectSameImage("half the leaves reversed, back faces culled", culled, gl_culled);
  // The control: culling changes this picture.
  EXPECT_GT(compare(culled, gl_drawn).overShare(), 10 * kToleranceShare);
}

// Invariant 7 through the builder: the plant 1e7 m from the origin along
// every axis, with the eye moved alike, traces GL's image there and the
// traced image at the origin (the node boxes move with the plant, so the
// builder's quantization is the same up to double rounding).
TEST_F(NodeTracerTest, ADatasetTenThousandKilometresAwayIsTheSameImage) {
  PlantDataset& far = plantFarAway();
  ASSERT_TRUE(far.built()) << far.error();
  const Camera near_camera = test::plantInterior();
  Camera far_camera = near_camera;
  far_camera.position += kFarShift;
  const Frustum frustum = test::symmetricFrustum(near_camera, double(kWidth) / kHeight);
  LevelScenes far_scenes(far, makeDevice());
  const RgbImage far_traced = traceLevels(far_scenes, far_scenes.levels(far.leaves()), far_camera, frustum);
  expectSameImage("dataset leaves at 1e7 m", far_traced, glLevels(far, far.leaves(), far_camera, frustum));
  LevelScenes near_scenes(plantAtOrigin(), makeDevice());
  const RgbImage near_traced =
      traceLevels(near_scenes, near_scenes.levels(plantAtOrigin().leaves()), near_camera, frustum);
  const test::Difference d = test::difference(near_traced, far_traced);
  std::printf("dataset at 1e7 m against the origin, traced: %lld of %zu pixels differ, %lld by more than 1/255\n",
              d.pixels_over(0), d.errors.size(), d.pixels_over(1));
  EXPECT_LE(d.pixels_over(test::kToleranceSteps), static_cast<long long>(kToleranceShare * d.errors.size()));
}

// The negative controls: the leaf that covers most of the view moved by its
// node's width, or left out, must fail the comparison with GL's image of
// every leaf in place.
TEST_F(NodeTracerTest, AMisplacedOrMissingLeafFailsTheComparison) {
  PlantDataset& plant = plantAtOrigin();
  const std::vector<NodeKey> leaves = plant.leaves();
  LevelScenes scenes(plant, makeDevice());
  const Camera camera = test::plantExterior();
  const Frustum frustum = test::symmetricFrustum(camera, double(kWidth) / kHeight);
  const std::vector<TracedLevel> all = scenes.levels(leaves);
  std::size_t largest = 0;
  std::uint64_t largest_hits = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    NodeTraceStats stats;
    traceLevels(scenes, {all[i]}, camera, frustum, false, &stats);
    if (stats.trace.hits > largest_hits) largest = i, largest_hits = stats.trace.hits;
  }
  const RgbImage gl = glLevels(plant, leaves, camera, frustum);
  expectSameImage("dataset leaves outside, the control's reference", traceLevels(scenes, all, camera, frustum), gl);

  std::vector<TracedLevel> moved = all;
  const Box3& box = plant.hierarchy().nodes[leaves[largest].node].box;
  moved[largest].origin_m.x += box.max.x - box.min.x;
  const Comparison misplaced = compare(traceLevels(scenes, moved, camera, frustum), gl);
  std::vector<TracedLevel> missing = all;
  missing.erase(missing.begin() + static_cast<std::ptrdiff_t>(largest));
  const Comparison left_out = compare(traceLevels(scenes, missing, camera, frustum), gl);
  std::printf(
      "node %u (%llu pixels of its own) moved by its width: %lld over 12/255 (%.2f%%); left out: %lld (%.2f%%): "
      "the controls fail, as they must\n",
      leaves[largest].node, (unsigned long long)largest_hits, misplaced.over, 100.0 * misplaced.overShare(),
      left_out.over, 100.0 * left_out.overShare());
  EXPECT_GT(misplaced.overShare(), 2 * kToleranceShare);
  EXPECT_GT(left_out.overShare(), 2 * kToleranceShare);
}

// ---- without GL ---------------------------------------------------------------

class LevelSceneTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(plantAtOrigin().built()) << plantAtOrigin().error(); }
};

// Every level of every node (leaves and HLOD): bytes() under the bound a
// cache reserves, the BVH bytes adding up to what the device's monitor
// holds, and all of it given back when the scenes go.
TEST_F(LevelSceneTest, LevelScenesChargeWhatTheyHold) {
  PlantDataset& plant = plantAtOrigin();
  const dataset::Hierarchy& h = plant.hierarchy();
  auto device = makeDevice();
  std::vector<std::shared_ptr<const LevelScene>> scenes;
  std::uint64_t bvh_sum = 0, bytes_sum = 0, bound_sum = 0, triangles = 0, peak = 0;
  double worst_share = 0.0, build_ms = 0.0, bvh_per_triangle_max = 0.0;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    for (std::uint32_t l = 0; l < h.nodes[n].level_count; ++l) {
      const auto geometry = plant.level({n, l});
      std::string error;
      auto scene = LevelScene::build(device, *geometry, error);
      ASSERT_TRUE(scene) << error;
      const LevelSceneStats& s = scene->stats();
      EXPECT_EQ(s.vertices, geometry->vertexCount());
      EXPECT_EQ(s.triangles, geometry->triangleCount());
      EXPECT_EQ(s.attribute_bytes, 24 * s.vertices + 12 * s.triangles);
      EXPECT_GT(s.bvh_bytes, 0u);
      EXPECT_GE(s.build_peak_bytes, s.bvh_bytes);
      const std::uint64_t bound = LevelScene::chargeBoundBytes(s.vertices, s.triangles);
      EXPECT_LE(scene->bytes(), bound) << "node " << n << " level " << l << ": " << s.triangles << " triangles";
      worst_share = std::max(worst_share, double(scene->bytes()) / double(bound));
      bvh_per_triangle_max = std::max(bvh_per_triangle_max, double(s.bvh_bytes) / s.triangles);
      bvh_sum += s.bvh_bytes;
      bytes_sum += scene->bytes();
      bound_sum += bound;
      triangles += s.triangles;
      build_ms += s.build_ms;
      peak = std::max(peak, s.build_peak_bytes);
      scenes.push_back(std::move(scene));
    }
  }
  std::printf(
      "%zu level scenes, %llu triangles built in %.0f ms: BVH %.1f bytes a triangle (at most %.1f), bytes() %.1f a "
      "triangle, %.0f%% of the bound (at most %.0f%%); largest build peak %llu bytes\n",
      scenes.size(), (unsigned long long)triangles, build_ms, double(bvh_sum) / triangles, bvh_per_triangle_max,
      double(bytes_sum) / triangles, 100.0 * bytes_sum / bound_sum, 100.0 * worst_share, (unsigned long long)peak);
  EXPECT_EQ(device->liveBytes(), bvh_sum);
  scenes.clear();
  EXPECT_EQ(device->liveBytes(), 0u);
}

// kLevelSceneOverheadBytes: what the heap holds for a scene beside its
// arrays and its BVH (Embree's scene and geometry records, this class),
// over many scenes of one small level.
TEST_F(LevelSceneTest, TheOverheadOfAScene) {
  PlantDataset& plant = plantAtOrigin();
  const auto geometry = plant.level(plant.leaves().front());
  auto device = makeDevice();
  std::string error;
  // One first: Embree's and TBB's one-time allocations are not a scene's.
  auto first = LevelScene::build(device, *geometry, error);
  ASSERT_TRUE(first) << error;
  const auto heap = [] {
    const struct mallinfo2 m = mallinfo2();
    return static_cast<std::int64_t>(m.uordblks + m.hblkhd);
  };
  constexpr int kScenes = 200;
  std::vector<std::shared_ptr<const LevelScene>> scenes;
  const std::int64_t before = heap();
  const std::uint64_t bytes_before = device->liveBytes();
  for (int i = 0; i < kScenes; ++i) scenes.push_back(LevelScene::build(device, *geometry, error));
  const std::int64_t held = heap() - before;
  const std::int64_t counted = static_cast<std::int64_t>(device->liveBytes() - bytes_before) +
                               static_cast<std::int64_t>(kScenes * first->stats().attribute_bytes);
  const double overhead = double(held - counted) / kScenes;
  std::
      printf("%d scenes of %u triangles: the heap holds %.0f bytes a scene beyond its BVH and arrays (charged: %llu)\n",
             kScenes, first->stats().triangles, overhead, (unsigned long long)kLevelSceneOverheadBytes);
  EXPECT_LE(overhead, double(kLevelSceneOverheadBytes));
}

// Level builds on three threads (the fetch threads) while the render
// thread traces frames of the levels built so far: every level charges
// what the same level charges built alone (the build lock keeps each
// monitor window to one scene), and the last frame is the image of the
// levels built one after the other.
TEST_F(LevelSceneTest, BuildsOnSeveralThreadsWhileFramesAreTraced) {
  PlantDataset& plant = plantAtOrigin();
  const dataset::Hierarchy& h = plant.hierarchy();
  std::vector<NodeKey> keys;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    for (std::uint32_t l = 0; l < h.nodes[n].level_count; ++l) keys.push_back({n, l});
  }
  for (const NodeKey& k : keys) plant.level(k);  // decoded before the threads start

  auto device = makeDevice();
  std::vector<std::uint64_t> alone(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    std::string error;
    auto scene = LevelScene::build(device, *plant.level(keys[i]), error);
    ASSERT_TRUE(scene) << error;
    alone[i] = scene->stats().bvh_bytes;
  }
  ASSERT_EQ(device->liveBytes(), 0u);

  std::vector<std::shared_ptr<const LevelScene>> built(keys.size());
  std::mutex ready_mutex;
  std::vector<std::size_t> ready;  // indices into keys of the levels built so far
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> fetchers;
  for (int t = 0; t < 3; ++t) {
    fetchers.emplace_back([&] {
      for (std::size_t i; (i = next.fetch_add(1)) < keys.size();) {
        std::string error;
        auto scene = LevelScene::build(device, *plant.level(keys[i]), error);
        EXPECT_TRUE(scene) << error;
        std::lock_guard<std::mutex> lock(ready_mutex);
        built[i] = std::move(scene);
        ready.push_back(i);
      }
    });
  }
  const Camera camera = test::plantExterior();
  const Frustum frustum = test::symmetricFrustum(camera, double(kWidth) / kHeight);
  const auto leavesOf = [&](const std::vector<std::size_t>& indices) {
    std::vector<TracedLevel> levels;
    for (std::size_t i : indices) {
      if (built[i] && h.nodes[keys[i].node].child_count == 0 && keys[i].level == 0) {
        levels.push_back({built[i].get(), h.nodes[keys[i].node].origin});
      }
    }
    return levels;
  };
  NodeTracer tracer(device);
  std::string error;
  ASSERT_TRUE(tracer.init(kWidth / 2, kHeight / 2, error)) << error;
  int frames = 0;
  double wait_ms = 0.0;
  std::uint32_t most_instances = 0;
  for (bool last = false; !last;) {
    std::vector<TracedLevel> levels;
    {
      std::lock_guard<std::mutex> lock(ready_mutex);
      last = ready.size() == keys.size();
      levels = leavesOf(ready);
    }
    NodeTraceStats stats;
    ASSERT_TRUE(tracer.draw(camera, frustum, levels, stats, error)) << error;
    ++frames;
    wait_ms += stats.tlas_wait_ms;
    most_instances = std::max(most_instances, stats.instances);
  }
  for (std::thread& t : fetchers) t.join();
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    ASSERT_TRUE(built[i]);
    EXPECT_EQ(built[i]->stats().bvh_bytes, alone[i]) << "node " << keys[i].node << " level " << keys[i].level;
    sum += built[i]->stats().bvh_bytes;
  }
  EXPECT_EQ(device->liveBytes(), sum);
  std::printf(
      "%zu levels built on 3 threads during %d frames of up to %u leaves (the top level waited %.1f ms in all)\n",
      keys.size(), frames, most_instances, wait_ms);
  EXPECT_EQ(most_instances, plant.leaves().size());

  // The last frame, every leaf, against the leaves built one after the other on a device of their own.
  LevelScenes serial(plant, makeDevice());
  NodeTracer serial_tracer(serial.sharedDevice());
  ASSERT_TRUE(serial_tracer.init(kWidth / 2, kHeight / 2, error)) << error;
  NodeTraceStats stats;
  ASSERT_TRUE(serial_tracer.draw(camera, frustum, serial.levels(plant.leaves()), stats, error)) << error;
  const test::Difference d = test::difference(tracer.image(), serial_tracer.image());
  EXPECT_EQ(d.pixels_over(0), 0);
}

TEST_F(LevelSceneTest, GeometryThatIsNotATriangleListIsRefused) {
  auto device = makeDevice(1);
  NodeGeometry g;
  g.positions = {{0.0f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}};
  g.indices = {0, 1, 3};
  std::string error;
  EXPECT_FALSE(LevelScene::build(device, g, error));
  EXPECT_NE(error.find("index 2 is 3, not below the 3 vertices"), std::string::npos) << error;
  g.indices = {0, 1};
  EXPECT_FALSE(LevelScene::build(device, g, error));
  EXPECT_NE(error.find("2 indices"), std::string::npos) << error;
  g.indices = {0, 1, 2};
  g.normals = {0u, 0u};
  EXPECT_FALSE(LevelScene::build(device, g, error));
  EXPECT_NE(error.find("2 normals for 3 vertices"), std::string::npos) << error;
  g.normals.clear();
  g.colors = {Rgba8{}};
  EXPECT_FALSE(LevelScene::build(device, g, error));
  EXPECT_NE(error.find("1 colours for 3 vertices"), std::string::npos) << error;
  g.colors.clear();
  EXPECT_TRUE(LevelScene::build(device, g, error)) << error;
  EXPECT_EQ(device->liveBytes(), 0u);
}

}  // namespace
}  // namespace tessera
