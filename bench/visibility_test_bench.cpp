// tessera-bench-visibility-test: the per-box cost of cPLP's image-space
// visibility tests (render/box_visibility.h) on this machine's GL,
// occlusion queries against one flag-writing instanced draw, for batches of
// 1, 16, 256 and 4096 boxes over a depth buffer that hides about half of
// them. Prints a table of medians; the two methods alternate batch by batch
// so that machine noise hits both alike. Figures, never assertions.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <GL/gl.h>
#include <CLI/CLI.hpp>

#include "common/camera.h"
#include "render/box_visibility.h"
#include "render/node_renderer.h"
#include "render/platform.h"

namespace tessera {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Lcg {
  std::uint64_t state;
  double next() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  }
  double in(double lo, double hi) { return lo + (hi - lo) * next(); }
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// The occluder: a wall of 16x16 quads, 2 half_x by 2 half_y metres, as one node.
std::shared_ptr<dataset::NodeGeometry> occluder(float half_x, float half_y) {
  auto g = std::make_shared<dataset::NodeGeometry>();
  const int cells = 16;
  for (int j = 0; j <= cells; ++j) {
    for (int i = 0; i <= cells; ++i) {
      g->positions.push_back({-half_x + 2 * half_x * i / cells, -half_y + 2 * half_y * j / cells, 0.0f});
      g->normals.push_back(dataset::packNormal2101010({0.0f, 0.0f, 1.0f}));
    }
  }
  for (std::uint32_t j = 0; j < cells; ++j) {
    for (std::uint32_t i = 0; i < cells; ++i) {
      const std::uint32_t a = j * (cells + 1) + i, b = a + 1, c = a + cells + 1, d = c + 1;
      g->indices.insert(g->indices.end(), {a, b, d, a, d, c});
    }
  }
  return g;
}

int run(int argc, char** argv) {
  int width = 1280, height = 1024;
  double box_m = 0.6;
  int min_reps = 5;
  double boxes_per_size = 16384;
  std::vector<int> batches = {1, 16, 256, 4096};
  CLI::App app(
      "tessera-bench-visibility-test: per-box cost of occlusion queries against one flag-writing\n"
      "draw (cPLP's box tests) for batches of 1, 16, 256 and 4096 boxes at the given resolution.\n"
      "Boxes lie 10-40 m ahead, half in front of a wall at 20 m, half behind it (and 80% of those\n"
      "hidden); their size sets\n"
      "their footprint (0.6 m: about 15-60 pixels a side at 1280x1024).");
  app.add_option("--width", width, "framebuffer width in pixels")->capture_default_str()->check(CLI::Range(16, 8192));
  app.add_option("--height", height, "framebuffer height in pixels")
      ->capture_default_str()
      ->check(CLI::Range(16, 8192));
  app.add_option("--box-size", box_m, "box edge in metres")->capture_default_str()->check(CLI::Range(1e-3, 10.0));
  app.add_option("--boxes", boxes_per_size, "boxes tested per batch size and method (sets the repetitions)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e7));
  app.add_option("--batches", batches, "batch sizes to measure, e.g. 1,16,256,4096")
      ->delimiter(',')
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--min-reps", min_reps, "least batches per size and method")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;
  }

  std::unique_ptr<Platform> platform = makeHeadlessPlatform();
  std::string error;
  if (!platform->init(width, height, error)) {
    std::fprintf(stderr, "tessera-bench-visibility-test: %s platform: %s\n", platform->name(), error.c_str());
    return 1;
  }
  NodeRenderer renderer;
  BoxVisibilityTester tester;
  if (!renderer.init(width, height, {16u << 20, 0}, error) || !tester.init(error)) {
    std::fprintf(stderr, "tessera-bench-visibility-test: %s\n", error.c_str());
    return 1;
  }
  Camera camera;  // at the origin, looking down -Z
  camera.fov_y_rad = 50.0 * kPi / 180.0;
  camera.near_m = 0.1;
  camera.far_m = 200.0;
  Frustum frustum;
  frustum.near_m = camera.near_m;
  frustum.far_m = camera.far_m;
  frustum.top = camera.near_m * std::tan(camera.fov_y_rad * 0.5);
  frustum.bottom = -frustum.top;
  frustum.right = frustum.top * width / height;
  frustum.left = -frustum.right;
  // The wall at 20 m covers 90% of the view's width and height.
  const double wall_m = 20.0;
  renderer.upload({0, 0}, {0.0, 0.0, -wall_m},
                  occluder(static_cast<float>(0.9 * wall_m * frustum.right / frustum.near_m),
                           static_cast<float>(0.9 * wall_m * frustum.top / frustum.near_m)));
  renderer.pumpUploads(0);
  renderer.beginFrame(camera, frustum);
  const NodeKey wall{0, 0};
  renderer.draw({&wall, 1});
  renderer.finish();

  const unsigned char* gl_renderer = glGetString(GL_RENDERER);
  std::printf("tessera-bench-visibility-test: %dx%d on %s, boxes of %.2f m, 10-40 m ahead, wall at 20 m\n", width,
              height, gl_renderer ? reinterpret_cast<const char*>(gl_renderer) : "?", box_m);
  std::printf("per box, median over batches: submit = CPU time of submit(); total = submit to results collected\n");
  std::printf("%6s %6s | %12s %12s | %12s %12s | %10s | %8s %10s %9s\n", "batch", "reps", "query submit", "query total",
              "flag submit", "flag total", "query/flag", "visible", "query-only", "flag-only");

  Lcg rng{2024};
  const double tan_x = frustum.right / frustum.near_m, tan_y = frustum.top / frustum.near_m;
  for (const int batch : batches) {
    const int reps = std::max(min_reps, static_cast<int>(boxes_per_size / batch));
    std::vector<double> submit[2], total[2];
    long long visible = 0, tested = 0, query_only = 0, flag_only = 0;
    std::vector<Box3> boxes(batch);
    std::vector<std::uint8_t> results[2];
    for (int rep = 0; rep < reps; ++rep) {
      for (Box3& b : boxes) {
        const double z = rng.next() < 0.5 ? rng.in(-19.0, -10.0) : rng.in(-40.0, -21.0);
        const double d = -z;
        const glm::dvec3 center(rng.in(-0.9, 0.9) * tan_x * d, rng.in(-0.9, 0.9) * tan_y * d, z);
        b.min = center - glm::dvec3(box_m * 0.5);
        b.max = center + glm::dvec3(box_m * 0.5);
      }
      for (int k = 0; k < 2; ++k) {
        // Alternate which method goes first.
        const int m = (rep + k) % 2;
        const BoxTestMethod method = m == 0 ? BoxTestMethod::kOcclusionQueries : BoxTestMethod::kFlagDraw;
        const auto start = std::chrono::steady_clock::now();
        BoxTestStats stats;
        const auto ticket = tester.submit(method, renderer.target(), camera, frustum, boxes, &stats);
        tester.wait(ticket, results[m]);
        const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
        submit[m].push_back(stats.submit_ms * 1e3 / batch);
        total[m].push_back(us / batch);
      }
      for (int i = 0; i < batch; ++i) {
        visible += results[1][i];
        query_only += results[0][i] && !results[1][i];
        flag_only += !results[0][i] && results[1][i];
      }
      tested += batch;
    }
    const double query_total = median(total[0]), flag_total = median(total[1]);
    std::printf("%6d %6d | %9.2f us %9.2f us | %9.2f us %9.2f us | %9.2fx | %7.1f%% %10lld %9lld\n", batch, reps,
                median(submit[0]), query_total, median(submit[1]), flag_total,
                flag_total > 0 ? query_total / flag_total : 0.0, 100.0 * visible / std::max<long long>(tested, 1),
                query_only, flag_only);
  }
  return 0;
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv) {
  try {
    return tessera::run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tessera-bench-visibility-test: %s\n", e.what());
  }
  return 1;
}
