// tessera-bench-point-draw: what the point renderer (render/point_renderer.h)
// costs a splat on this machine's GL, by splat mode and projected size: N
// splats in levels of 32768 (each in a small cube, as a node's), the cubes
// at random in a slab that fills the view, every splat the same size in
// pixels (its radius scaled by its depth), then drawn again and again to
// glFinish, through the compute pass and drawn by GL alone (compute_pass
// off). The upload
// is timed apart. Prints a table of the median draw (ms a frame, ns a splat,
// M splats/s). Figures, never assertions.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/camera.h"
#include "render/platform.h"
#include "render/point_renderer.h"

namespace tessera {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::size_t kLevelPoints = 32768;

struct Lcg {
  std::uint64_t state;
  double next() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  }
};

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Levels of splats in a slab 5..15 m before a camera at the origin looking
// down -z, each level in a cube of its own as a node's are (a twentieth of
// its depth across), the cubes spread over the view; each splat
// `diameter_px` across at its depth (pixel_scale pixels per unit of size
// over depth).
std::vector<dataset::NodePoints> makeLevels(std::size_t count, double diameter_px, double pixel_scale,
                                            double half_width, double half_height, bool normals) {
  Lcg rng{12345};
  std::vector<dataset::NodePoints> levels;
  for (std::size_t done = 0; done < count;) {
    dataset::NodePoints level;
    const std::size_t n = std::min(kLevelPoints, count - done);
    const double cell_depth = 5.0 + 10.0 * rng.next(), side = 0.05 * cell_depth;
    const double cell_x = (2.0 * rng.next() - 1.0) * half_width * cell_depth;
    const double cell_y = (2.0 * rng.next() - 1.0) * half_height * cell_depth;
    for (std::size_t i = 0; i < n; ++i) {
      const double depth = cell_depth + (rng.next() - 0.5) * side;
      const double x = cell_x + (rng.next() - 0.5) * side, y = cell_y + (rng.next() - 0.5) * side;
      level.positions.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(-depth));
      level.radii.push_back(static_cast<float>(0.5 * diameter_px * depth / pixel_scale));
      level.weights.push_back(1.0f);
      level.colors.push_back({static_cast<std::uint8_t>(64 + (i & 127)), 160, 200, 255});
      if (normals) level.normals.push_back(0x1ffu << 20);  // +z (2_10_10_10: z = 511)
    }
    done += n;
    levels.push_back(std::move(level));
  }
  return levels;
}

int run(int argc, char** argv) {
  CLI::App app{
      "tessera-bench-point-draw: the point renderer's cost a splat on this machine's GL, by splat mode and\n"
      "projected size (splats at random over the view, each the given pixels across; levels of 32768 as the\n"
      "tile servers upload them), with the compute pass and without it. Prints the median frame of --repeats\n"
      "draws to glFinish; the upload is timed apart."};
  std::size_t points = 4'000'000;
  std::string size = "2560x2048", sizes_px = "0.5,1.5,3,6", modes = "opaque,additive,blended";
  int repeats = 5;
  app.add_option("--points", points, "splats a frame")->check(CLI::PositiveNumber);
  app.add_option("--size", size, "framebuffer WIDTHxHEIGHT");
  app.add_option("--splat-px", sizes_px, "projected diameters to measure, comma-separated");
  app.add_option("--modes", modes, "splat modes to measure, comma-separated: opaque, additive, blended");
  app.add_option("--repeats", repeats, "frames drawn per measurement (the median is printed)")
      ->check(CLI::Range(1, 1000));
  CLI11_PARSE(app, argc, argv);
  int width = 0, height = 0;
  if (std::sscanf(size.c_str(), "%dx%d", &width, &height) != 2 || width <= 0 || height <= 0) {
    std::fprintf(stderr, "tessera-bench-point-draw: --size %s: expected WIDTHxHEIGHT\n", size.c_str());
    return 1;
  }
  const auto split = [](const std::string& text) {
    std::vector<std::string> parts;
    std::stringstream stream(text);
    for (std::string part; std::getline(stream, part, ',');) parts.push_back(part);
    return parts;
  };

  std::unique_ptr<Platform> platform = makeHeadlessPlatform();
  std::string error;
  if (!platform->init(width, height, error)) {
    std::fprintf(stderr, "tessera-bench-point-draw: %s\n", error.c_str());
    return 1;
  }
  const Camera camera = lookAt({0.0, 0.0, 0.0}, {0.0, 0.0, -1.0}, {0.0, 1.0, 0.0}, 50.0 * kPi / 180.0);
  Frustum frustum;
  frustum.near_m = 0.1;
  frustum.far_m = 100.0;
  frustum.top = frustum.near_m * std::tan(0.5 * camera.fov_y_rad);
  frustum.bottom = -frustum.top;
  frustum.right = frustum.top * width / height;
  frustum.left = -frustum.right;
  const double pixel_scale = 0.5 * height / std::tan(0.5 * camera.fov_y_rad);
  const double half_height = std::tan(0.5 * camera.fov_y_rad), half_width = half_height * width / height;

  std::printf(
      "%zu splats a frame, %dx%d, median of %d frames; drawn: the compute pass off, every splat a GL\n"
      "point or quad (PointStyle::compute_pass)\n",
      points, width, height, repeats);
  std::printf("%-9s %8s %-9s %10s %10s %11s %10s\n", "mode", "size px", "path", "upload ms", "frame ms", "ns a splat",
              "M splats/s");
  for (const std::string& mode_name : split(modes)) {
    PointStyle style;
    style.mode = mode_name == "additive"  ? SplatMode::kAdditive
                 : mode_name == "blended" ? SplatMode::kBlended
                                          : SplatMode::kOpaque;
    for (const std::string& px_text : split(sizes_px)) {
      for (const bool compute : {true, false}) {
        if (!compute && style.mode == SplatMode::kBlended) continue;  // blended splats are always drawn
        style.compute_pass = compute;
        const double px = std::stod(px_text);
        const std::vector<dataset::NodePoints> levels =
            makeLevels(points, px, pixel_scale, half_width, half_height, style.mode == SplatMode::kOpaque);
        PointRenderer renderer;
        if (!renderer.init(width, height, style, 64ull * points + (64u << 20), error)) {
          std::fprintf(stderr, "tessera-bench-point-draw: %s\n", error.c_str());
          return 1;
        }
        std::vector<NodeKey> keys;
        const auto upload_start = std::chrono::steady_clock::now();
        renderer.beginFrame(camera, frustum);
        for (std::uint32_t i = 0; i < levels.size(); ++i) {
          keys.push_back({i, 0});
          renderer.upload(keys.back(), glm::dvec3(0.0), levels[i]);
        }
        renderer.waitForDrawing();
        const double upload_ms = msSince(upload_start);
        std::vector<double> frames;
        for (int r = 0; r < repeats; ++r) {
          const auto start = std::chrono::steady_clock::now();
          renderer.beginFrame(camera, frustum);
          renderer.draw(keys);
          renderer.finish();
          renderer.waitForDrawing();
          frames.push_back(msSince(start));
        }
        const double frame_ms = median(frames);
        std::printf("%-9s %8.2f %-9s %10.1f %10.1f %11.1f %10.1f\n", mode_name.c_str(), px,
                    compute && style.mode != SplatMode::kBlended ? "computed" : "drawn", upload_ms, frame_ms,
                    frame_ms * 1e6 / static_cast<double>(points), static_cast<double>(points) / frame_ms * 1e-3);
        std::fflush(stdout);
      }
    }
  }
  return 0;
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv) { return tessera::run(argc, argv); }
