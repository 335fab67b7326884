// tessera-bench-raytrace: the ray-traced tile renderers against the GL ones
// on the same views of the generated plant. Figures, never assertions.
//
// - A mesh in memory (raytrace/mesh_tracer.h against render/scene_renderer.h):
//   for each plant size, the BVH's build time and bytes, then for each view
//   and thread count the tracer's median frame (trace and shade thread-ms,
//   Mrays/s) beside SceneRenderer's median frame (draw + glFinish +
//   readback, headless EGL), and how many pixels of the two images differ
//   by more than 0.05.
// - A dataset out of core (raytrace/node_tracer.h against
//   render/node_renderer.h): the plant built by the real builder (or a
//   dataset given), a LevelScene of every level of every node, with its
//   build ms and bytes summed per level index; then for each view and each
//   tile of a 2x2 wall, the levels the selection chooses without occlusion
//   (frustum, the wall's screen-space error) and every leaf at level 0:
//   instances, the top level's build ms, the median frame and GL's.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "builder/dataset_builder.h"
#include "common/camera.h"
#include "common/clock.h"
#include "common/image.h"
#include "common/mesh.h"
#include "common/wall.h"
#include "dataset/dataset_reader.h"
#include "input/plant_generator.h"
#include "input/sources.h"
#include "raytrace/level_scene.h"
#include "raytrace/mesh_tracer.h"
#include "raytrace/node_tracer.h"
#include "raytrace/trace_device.h"
#include "render/back_faces.h"
#include "render/node_renderer.h"
#include "render/platform.h"
#include "render/scene_renderer.h"
#include "selection/selection_view.h"
#include "selection/selector.h"

namespace tessera {
namespace {

constexpr double kPi = 3.14159265358979323846;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

struct View {
  const char* name;
  Camera camera;
};

// The plant's views of the tests (tests/raytrace): along the west main road
// inside the site, and above its south-west corner looking across it.
std::vector<View> plantViews() {
  Camera inside = lookAt({-92.0, -3.0, 6.0}, {-40.0, 0.0, 5.0}, {0.0, 0.0, 1.0}, 60.0 * kPi / 180.0);
  inside.near_m = 0.05;
  inside.far_m = 1000.0;
  Camera outside = lookAt({-70.0, -130.0, 60.0}, {0.0, -20.0, 0.0}, {0.0, 0.0, 1.0}, 50.0 * kPi / 180.0);
  outside.near_m = 0.1;
  outside.far_m = 2000.0;
  return {{"inside", inside}, {"outside", outside}};
}

// The view's frustum on one screen of the tile's aspect.
Frustum frustumOf(const Camera& camera, double aspect) {
  WallConfig screen;
  screen.bottom_right_m = {aspect, 0.0, 0.0};
  screen.top_left_m = {0.0, 1.0, 0.0};
  return wallFrustum(screen, camera);
}

long long pixelsOver(const RgbImage& a, const RgbImage& b, int steps) {
  long long n = 0;
  for (std::size_t i = 0; i + 2 < a.pixels.size() && i + 2 < b.pixels.size(); i += 3) {
    int worst = 0;
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(int(a.pixels[i + c]) - int(b.pixels[i + c])));
    n += worst > steps;
  }
  return n;
}

// ---- a dataset out of core --------------------------------------------------

struct DatasetOptions {
  std::string dir;                   // an existing dataset, or "": the plant built here
  long long triangles = 1000000;     // the plant's size when built here
  long long leaf_triangles = 32768;  // and its leaves' largest (the builder's default)
  double error_px = 1.0;             // the selection's screen-space error
  int width = 1280, height = 1024, frames = 5, threads = 2, packet_width = 0;
  bool cull = false;
};

// A 2x2 wall of width x height tiles, no bezels.
WallConfig twoByTwo(int width, int height) {
  WallConfig wall;
  wall.name = "2x2";
  wall.columns = wall.rows = 2;
  wall.tile_width_px = width;
  wall.tile_height_px = height;
  wall.bottom_right_m = {2.0 * width / height, 0.0, 0.0};
  wall.top_left_m = {0.0, 2.0, 0.0};
  for (int r = 0; r < 4; ++r) wall.tiles.push_back({r % 2, r / 2, r, {}});
  return wall;
}

// The levels of one frame and their images, traced and drawn by GL.
struct LevelSet {
  std::vector<NodeKey> keys;
  std::vector<TracedLevel> levels;
  std::uint64_t triangles = 0;
  int coarse = 0;  // levels above 0
};

int benchDataset(const DatasetOptions& o, bool gl) {
  namespace fs = std::filesystem;
  std::string error;
  std::string dir = o.dir;
  fs::path built_dir;
  if (dir.empty()) {
    built_dir = fs::temp_directory_path() / ("tessera_bench_raytrace_" + std::to_string(::getpid()));
    fs::remove_all(built_dir);
    fs::create_directories(built_dir);
    dir = (built_dir / "plant.tess").string();
    PlantOptions plant;
    plant.target_triangles = static_cast<std::uint64_t>(o.triangles);
    const std::unique_ptr<TriangleSource> source = plantSource(plant);
    builder::BuildOptions options;
    options.output_dir = dir;
    options.visibility = false;
    options.max_triangles_per_leaf = static_cast<std::uint64_t>(o.leaf_triangles);
    builder::BuildSummary summary;
    const auto start = std::chrono::steady_clock::now();
    if (!builder::buildDataset(*source, options, summary, error)) {
      std::fprintf(stderr, "tessera-bench-raytrace: building the plant dataset: %s\n", error.c_str());
      return 1;
    }
    std::printf("\nplant of %llu triangles built into a dataset in %.1f s (leaves of at most %llu triangles)\n",
                (unsigned long long)summary.triangles_in, msSince(start) / 1e3,
                (unsigned long long)options.max_triangles_per_leaf);
  }
  const auto cleanup = [&] {
    std::error_code ignored;
    if (!built_dir.empty()) fs::remove_all(built_dir, ignored);
  };
  dataset::DatasetReader reader;
  if (!reader.open(dir, error)) {
    std::fprintf(stderr, "tessera-bench-raytrace: %s\n", error.c_str());
    cleanup();
    return 1;
  }
  const dataset::Hierarchy& h = reader.hierarchy();

  // A level scene of every level of every node, on the device the frames
  // trace with; the decoded arrays kept for GL.
  TraceDeviceOptions device_options;
  device_options.threads = o.threads;
  device_options.packet_width = o.packet_width;
  auto device = std::make_shared<TraceDevice>(device_options);
  if (!device->init(error)) {
    std::fprintf(stderr, "tessera-bench-raytrace: %s\n", error.c_str());
    cleanup();
    return 1;
  }
  struct PerLevel {
    int scenes = 0;
    std::uint64_t triangles = 0, bvh = 0, bytes = 0, bound = 0, peak = 0;
    double build_ms = 0.0;
  };
  std::map<std::uint32_t, PerLevel> per_level;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::shared_ptr<const LevelScene>> scenes;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::shared_ptr<const dataset::NodeGeometry>> geometry;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    for (std::uint32_t l = 0; l < h.nodes[n].level_count; ++l) {
      auto g = std::make_shared<dataset::NodeGeometry>();
      if (!reader.loadLevel(n, l, *g, error)) {
        std::fprintf(stderr, "tessera-bench-raytrace: %s\n", error.c_str());
        cleanup();
        return 1;
      }
      auto scene = LevelScene::build(device, *g, error);
      if (!scene) {
        std::fprintf(stderr, "tessera-bench-raytrace: node %u level %u: %s\n", n, l, error.c_str());
        cleanup();
        return 1;
      }
      const LevelSceneStats& st = scene->stats();
      PerLevel& p = per_level[l];
      ++p.scenes;
      p.triangles += st.triangles;
      p.bvh += st.bvh_bytes;
      p.bytes += scene->bytes();
      p.bound += LevelScene::chargeBoundBytes(st.vertices, st.triangles);
      p.peak = std::max(p.peak, st.build_peak_bytes);
      p.build_ms += st.build_ms;
      scenes[{n, l}] = std::move(scene);
      if (gl) geometry[{n, l}] = std::move(g);
    }
  }
  std::printf("level scenes of %zu nodes, %d build threads (BLAS: Embree's BVH of each level, built one at a time)\n",
              h.nodes.size(), device->threads());
  std::printf("%5s %7s %11s %10s %12s %10s %11s %9s %11s\n", "level", "scenes", "triangles", "build ms", "ms/100k tri",
              "BVH B/tri", "bytes B/tri", "of bound", "peak MB");
  for (const auto& [level, p] : per_level) {
    std::printf("%5u %7d %11llu %10.1f %12.2f %10.1f %11.1f %8.0f%% %11.2f\n", level, p.scenes,
                (unsigned long long)p.triangles, p.build_ms, p.build_ms / (p.triangles / 1e5),
                double(p.bvh) / p.triangles, double(p.bytes) / p.triangles, 100.0 * p.bytes / p.bound, p.peak / 1e6);
  }
  std::printf("device holds %.1f MB (Embree's monitor)\n", device->liveBytes() / 1e6);

  const WallConfig wall = twoByTwo(o.width, o.height);
  NodeTracer tracer(device);
  if (!tracer.init(o.width, o.height, error)) {
    std::fprintf(stderr, "tessera-bench-raytrace: %s\n", error.c_str());
    cleanup();
    return 1;
  }
  tracer.setCullBackFaces(o.cull);
  std::unique_ptr<NodeRenderer> renderer;
  if (gl) {
    renderer = std::make_unique<NodeRenderer>();
    NodeRendererSettings settings;
    settings.arena_bytes = 1ull << 30;
    settings.upload_budget_bytes_per_frame = 0;
    settings.back_faces = o.cull ? BackFaces::kCull : BackFaces::kDraw;
    if (!renderer->init(o.width, o.height, settings, error)) {
      std::fprintf(stderr, "tessera-bench-raytrace: NodeRenderer::init: %s\n", error.c_str());
      cleanup();
      return 1;
    }
  }
  const auto levelSet = [&](std::vector<NodeKey> keys) {
    LevelSet set;
    set.keys = std::move(keys);
    for (const NodeKey& k : set.keys) {
      const LevelScene* scene = scenes.at({k.node, k.level}).get();
      set.levels.push_back({scene, h.nodes[k.node].origin});
      set.triangles += scene->triangleCount();
      set.coarse += k.level > 0;
    }
    return set;
  };
  std::vector<NodeKey> leaves;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    if (h.nodes[n].child_count == 0 && h.nodes[n].level_count > 0) leaves.push_back({n, 0});
  }
  const LevelSet all_leaves = levelSet(leaves);

  std::printf("\n2x2 wall of %dx%d tiles, %d frames a figure (median), selection at %.1f px without occlusion\n",
              o.width, o.height, o.frames, o.error_px);
  std::printf("%-8s %4s %-10s %9s %6s %10s %8s %8s %9s %8s %8s %9s %9s %9s\n", "view", "tile", "levels", "instances",
              "coarse", "triangles", "TLAS ms", "wait ms", "frame ms", "(trace", "shade)", "Mrays/s", "GL ms",
              "px >0.05");
  for (const View& view : plantViews()) {
    for (int tile = 0; tile < wall.tileCount(); ++tile) {
      selection::Selector selector(h);
      selection::SelectionSettings settings;
      settings.visibility = selection::VisibilityMode::kAll;
      settings.threshold_px = o.error_px;
      const selection::SelectionView sview = selection::tileView(wall, view.camera, tile, 0.0);
      selector.begin(sview, settings);
      std::vector<NodeKey> keys;
      for (const selection::DrawItem& d : selector.draws())
        keys.push_back({d.node, static_cast<std::uint32_t>(d.level)});
      const LevelSet selected = levelSet(std::move(keys));
      RgbImage reference;
      for (const auto& [name, set] : {std::pair<const char*, const LevelSet*>{"selected", &selected},
                                      std::pair<const char*, const LevelSet*>{"leaves", &all_leaves}}) {
        std::vector<double> frame_ms, tlas_ms, wait_ms, trace_ms, shade_ms, gl_ms;
        RgbImage gl_image;
        if (renderer) {
          renderer->releaseAll();
          for (const NodeKey& k : set->keys) {
            renderer->upload(k, h.nodes[k.node].origin, geometry.at({k.node, k.level}));
          }
          renderer->pumpUploads(0);
        }
        for (int f = 0; f < o.frames + 1; ++f) {  // the first frame warms the caches
          if (renderer) {
            const auto start = std::chrono::steady_clock::now();
            renderer->beginFrame(view.camera, sview.frustum);
            renderer->draw(set->keys);
            renderer->finish();
            gl_image = renderer->readback();
            if (f > 0) gl_ms.push_back(msSince(start));
          }
          NodeTraceStats stats;
          if (!tracer.draw(view.camera, sview.frustum, set->levels, stats, error)) {
            std::fprintf(stderr, "tessera-bench-raytrace: %s\n", error.c_str());
            cleanup();
            return 1;
          }
          if (f == 0) continue;
          frame_ms.push_back(stats.trace.frame_ms);
          tlas_ms.push_back(stats.tlas_build_ms);
          wait_ms.push_back(stats.tlas_wait_ms);
          trace_ms.push_back(stats.trace.trace_ms);
          shade_ms.push_back(stats.trace.shade_ms);
        }
        const double ms = median(frame_ms);
        const long long over = renderer ? pixelsOver(tracer.image(), gl_image, 12) : -1;
        std::printf("%-8s %4d %-10s %9zu %6d %10llu %8.2f %8.2f %9.1f %8.1f %8.1f) %8.2f %9.1f %9lld\n", view.name,
                    tile, name, set->levels.size(), set->coarse, (unsigned long long)set->triangles, median(tlas_ms),
                    median(wait_ms), ms, median(trace_ms), median(shade_ms), double(o.width) * o.height / (ms * 1e3),
                    renderer ? median(gl_ms) : 0.0, over);
        if (set == &all_leaves) {
          std::printf("%-8s %4d selected against every leaf at level 0, both traced: %lld px >0.05\n", view.name, tile,
                      pixelsOver(reference, tracer.image(), 12));
        } else {
          reference = tracer.image();
        }
      }
    }
  }
  scenes.clear();
  cleanup();
  return 0;
}

int run(int argc, char** argv) {
  std::vector<long long> triangle_counts = {1000000, 4000000};
  std::vector<int> thread_counts = {1, 2};
  int width = 1280, height = 1024, frames = 5, packet_width = 0;
  bool gl = true, cull = false;
  CLI::App app(
      "tessera-bench-raytrace: the ray-traced tile renderers against GL on the plant, views inside and\n"
      "outside the site. In memory (MeshTracer, SceneRenderer): BVH build time and bytes, median ms a frame,\n"
      "Mrays/s, GL's median ms for the same view (draw, glFinish, readback), and the pixels of the two images\n"
      "that differ by more than 0.05. Out of core (NodeTracer, NodeRenderer; the last --threads): a level\n"
      "scene of every level of the dataset (build ms and bytes per level), then for each tile of a 2x2 wall\n"
      "the levels the selection chooses and every leaf at level 0: instances, the top level's build ms, the\n"
      "median frame and GL's.");
  app.add_option("--triangles", triangle_counts, "plant sizes, e.g. 1000000,4000000")
      ->delimiter(',')
      ->check(CLI::Range(1000LL, 500000000LL));
  app.add_option("--threads", thread_counts, "tracer thread counts, e.g. 1,2")
      ->delimiter(',')
      ->check(CLI::Range(1, 1024));
  app.add_option("--width", width, "tile width in pixels")->capture_default_str()->check(CLI::Range(16, 16384));
  app.add_option("--height", height, "tile height in pixels")->capture_default_str()->check(CLI::Range(16, 16384));
  app.add_option("--frames", frames, "frames a measurement (the median is printed)")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--packet", packet_width, "rays a packet: 4, 8, 16, or 0 for the widest native")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 4, 8, 16}));
  app.add_flag("--cull", cull, "cull back faces (both renderers); drawn by default");
  app.add_flag("!--no-gl", gl, "leave out the GL renderer (no EGL context needed)");
  bool in_memory = true;
  DatasetOptions dataset;
  app.add_flag("!--no-mesh", in_memory, "leave out the plant in memory (MeshTracer)");
  app.add_option("--dataset", dataset.dir, "a dataset for the node tracer instead of the plant built here");
  app.add_option("--dataset-triangles", dataset.triangles,
                 "the plant the node tracer's dataset is built of (0: no dataset)")
      ->capture_default_str()
      ->check(CLI::Range(0LL, 500000000LL));
  app.add_option("--leaf-triangles", dataset.leaf_triangles, "the largest leaf of the dataset built here")
      ->capture_default_str()
      ->check(CLI::Range(256LL, 1LL << 24));
  app.add_option("--error-px", dataset.error_px, "the dataset selection's screen-space error in pixels")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  if (!in_memory) triangle_counts.clear();

  std::unique_ptr<Platform> platform;
  if (gl) {
    platform = makeHeadlessPlatform();
    std::string error;
    if (!platform->init(1, 1, error)) {
      std::fprintf(stderr, "tessera-bench-raytrace: no headless GL context (%s); run with --no-gl\n", error.c_str());
      return 1;
    }
  }
  const double aspect = double(width) / height;
  std::printf("%dx%d, %d frames a figure (median), back faces %s; hardware threads: %u\n", width, height, frames,
              cull ? "culled" : "drawn", std::thread::hardware_concurrency());
  std::printf("%-9s %-8s %7s %6s %10s %9s %9s %8s %9s %9s\n", "triangles", "view", "threads", "packet", "frame ms",
              "(trace", "shade)", "Mrays/s", "GL ms", "px >0.05");
  for (const long long target : triangle_counts) {
    PlantOptions options;
    options.target_triangles = static_cast<std::uint64_t>(target);
    const auto generate_start = std::chrono::steady_clock::now();
    const Mesh mesh = generatePlant(options);
    const double generate_ms = msSince(generate_start);

    // Every renderer holds the mesh at once, and each frame of a view is
    // drawn by each in turn, so that a machine whose load changes (other
    // work on its cores) slows them alike.
    std::unique_ptr<SceneRenderer> renderer;
    std::string error;
    if (gl) {
      renderer = std::make_unique<SceneRenderer>();
      if (!renderer->init(width, height, error)) {
        std::fprintf(stderr, "tessera-bench-raytrace: SceneRenderer::init: %s\n", error.c_str());
        return 1;
      }
      renderer->setMesh(mesh);
      renderer->setBackFaces(cull ? BackFaces::kCull : BackFaces::kDraw);
    }
    std::vector<MeshTracer> tracers;
    for (const int threads : thread_counts) {
      MeshTracerOptions tracer_options;
      tracer_options.threads = threads;
      tracer_options.packet_width = packet_width;
      MeshTracer& tracer = tracers.emplace_back(tracer_options);
      if (!tracer.init(width, height, error) || !tracer.setMesh(mesh, error)) {
        std::fprintf(stderr, "tessera-bench-raytrace: %s\n", error.c_str());
        return 1;
      }
      tracer.setCullBackFaces(cull);
      const TraceBuildStats& build = tracer.buildStats();
      std::printf(
          "%-9llu plant generated in %.0f ms; BVH of %d threads built in %.0f ms: %.1f MB (peak %.1f MB), "
          "mesh copy %.1f MB\n",
          (unsigned long long)build.triangles, generate_ms, threads, build.build_ms, build.bvh_bytes / 1e6,
          build.build_peak_bytes / 1e6, build.mesh_bytes / 1e6);
    }
    for (const View& view : plantViews()) {
      const Frustum frustum = frustumOf(view.camera, aspect);
      std::vector<double> gl_ms;
      std::vector<std::vector<double>> frame_ms(tracers.size()), trace_ms(tracers.size()), shade_ms(tracers.size());
      RgbImage gl_image;
      for (int f = 0; f < frames + 1; ++f) {  // the first frame warms the caches
        if (renderer) {
          const auto start = std::chrono::steady_clock::now();
          renderer->draw(view.camera, frustum);
          gl_image = renderer->readback();
          if (f > 0) gl_ms.push_back(msSince(start));
        }
        for (std::size_t t = 0; t < tracers.size(); ++t) {
          const TraceStats stats = tracers[t].draw(view.camera, frustum);
          if (f == 0) continue;
          frame_ms[t].push_back(stats.frame_ms);
          trace_ms[t].push_back(stats.trace_ms);
          shade_ms[t].push_back(stats.shade_ms);
        }
      }
      for (std::size_t t = 0; t < tracers.size(); ++t) {
        const double ms = median(frame_ms[t]);
        const long long over = renderer ? pixelsOver(tracers[t].image(), gl_image, 12) : -1;
        std::printf("%-9llu %-8s %7d %6d %10.1f %9.1f %8.1f) %8.2f %9.1f %9lld\n",
                    (unsigned long long)tracers[t].buildStats().triangles, view.name, tracers[t].threads(),
                    tracers[t].packetWidth(), ms, median(trace_ms[t]), median(shade_ms[t]),
                    double(width) * height / (ms * 1e3), renderer ? median(gl_ms) : 0.0, over);
      }
    }
  }
  if (dataset.dir.empty() && dataset.triangles == 0) return 0;
  dataset.width = width;
  dataset.height = height;
  dataset.frames = frames;
  dataset.threads = thread_counts.back();
  dataset.packet_width = packet_width;
  dataset.cull = cull;
  return benchDataset(dataset, gl);
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv) { return tessera::run(argc, argv); }
