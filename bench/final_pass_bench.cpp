// tessera-bench-final-pass: what a projector's final pass costs a frame on
// the CPU, for a wall file's tile (default: tile 0 of
// config/projectors_2.json, 1280x800 with a 160-pixel blend) and, to see the
// warp's share, the same tile warped by a homography. Prints the median of
// --frames applications in milliseconds; figures, never assertions.
//   tessera-bench-final-pass [--wall FILE] [--tile N] [--frames K]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/wall.h"
#include "projector/final_pass.h"

namespace tessera {
namespace {

double medianMs(const FinalPass& pass, const RgbImage& picture, int frames) {
  std::vector<double> ms;
  for (int i = 0; i < frames; ++i) {
    const auto start = std::chrono::steady_clock::now();
    const RgbImage shown = pass.apply(picture);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    if (shown.pixels.empty()) std::printf("(empty)\n");
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

int run(int argc, char** argv) {
  std::string wall_path = std::string(TESSERA_SOURCE_DIR) + "/config/projectors_2.json";
  int tile = 0, frames = 50;
  CLI::App app("tessera-bench-final-pass: the CPU time of a projector's final pass a frame",
               "tessera-bench-final-pass");
  app.add_option("--wall", wall_path, "wall file (default config/projectors_2.json)");
  app.add_option("--tile", tile, "the tile (default 0)")->check(CLI::NonNegativeNumber);
  app.add_option("--frames", frames, "applications timed (default 50)")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  WallConfig wall = loadWallConfig(wall_path);
  if (tile >= wall.tileCount()) {
    std::fprintf(stderr, "tessera-bench-final-pass: --tile %d: the wall has %d tiles\n", tile, wall.tileCount());
    return 1;
  }
  RgbImage picture(wall.tile_width_px, wall.tile_height_px);
  std::mt19937 random(1);
  for (auto& p : picture.pixels) p = static_cast<std::uint8_t>(random() & 255);
  std::printf("tile %d of %s, %dx%d, median of %d frames\n", tile, wall_path.c_str(), wall.tile_width_px,
              wall.tile_height_px, frames);
  const auto time = [&](const char* what) {
    FinalPass pass;
    std::string error;
    if (!pass.init(wall, tile, error)) {
      std::fprintf(stderr, "tessera-bench-final-pass: %s\n", error.c_str());
      return false;
    }
    std::printf("  %-34s %7.2f ms  (%s)\n", what, medianMs(pass, picture, frames),
                pass.active() ? pass.description().c_str() : "nothing to do: a copy");
    return true;
  };
  if (!time("as the wall file says")) return 1;
  wall.tiles[tile].warp.kind = WarpConfig::Kind::kHomography;
  const double keystone[9] = {1.0, 0.05, -0.02, 0.0, 1.02, -0.01, 0.0, 0.04, 1.0};
  std::copy(keystone, keystone + 9, wall.tiles[tile].warp.homography);
  if (!time("and warped by a homography")) return 1;
  return 0;
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv) { return tessera::run(argc, argv); }
