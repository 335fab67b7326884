// tessera-bench-raytrace: the ray-traced tile renderer (raytrace/mesh_tracer.h)
// against the GL one (render/scene_renderer.h) on the same view of the
// generated plant, a mesh in memory: for each plant size, the BVH's build
// time and bytes, then for each view and thread count the tracer's median
// frame (trace and shade thread-ms, Mrays/s) beside SceneRenderer's median
// frame (draw + glFinish + readback, headless EGL), and how many pixels of
// the two images differ by more than 0.05. Figures, never assertions.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/camera.h"
#include "common/clock.h"
#include "common/image.h"
#include "common/mesh.h"
#include "common/wall.h"
#include "input/plant_generator.h"
#include "raytrace/mesh_tracer.h"
#include "render/back_faces.h"
#include "render/platform.h"
#include "render/scene_renderer.h"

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

int run(int argc, char** argv) {
  std::vector<long long> triangle_counts = {1000000, 4000000};
  std::vector<int> thread_counts = {1, 2};
  int width = 1280, height = 1024, frames = 5, packet_width = 0;
  bool gl = true, cull = false;
  CLI::App app(
      "tessera-bench-raytrace: the ray-traced tile renderer against SceneRenderer (GL) on the plant in\n"
      "memory, views inside and outside the site: BVH build time and bytes, median ms a frame, Mrays/s,\n"
      "GL's median ms for the same view (draw, glFinish, readback), and the pixels of the two images that\n"
      "differ by more than 0.05.");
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
  CLI11_PARSE(app, argc, argv);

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
  return 0;
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv) { return tessera::run(argc, argv); }
