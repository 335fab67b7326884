// Wall captures (wall_capture.h): one MPI_Igather of the tiles' RGB bytes to
// rank 0, polled (frame_sync.h's waitPolled), then a blit of each tile at its
// place in the wall (and of what each projector shows, on a wall with final
// passes). Cost: the wall's pixels through rank 0, once a capture.
#include "server/wall_capture.h"

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "image_io/image_io.h"
#include "server/frame_sync.h"

namespace tessera {

namespace {

void writeTile(const std::string& dir, int rank, std::uint64_t seq, const std::string& suffix, const RgbImage& image) {
  char name[96];
  std::snprintf(name, sizeof name, "tile%d_seq%06llu%s.png", rank, static_cast<unsigned long long>(seq),
                suffix.c_str());
  std::string error;
  if (!writeImage((std::filesystem::path(dir) / name).string(), image, error)) {
    std::fprintf(stderr, "[tile %d] capture failed: %s\n", rank, error.c_str());
  }
}

// Every rank's `tile` on rank 0, in rank order; empty elsewhere.
std::vector<RgbImage> gatherTiles(const WallConfig& wall, int rank, const RgbImage& tile) {
  const int n = wall.tileCount();
  const std::size_t bytes = tile.pixels.size();
  std::vector<std::uint8_t> all(rank == 0 ? bytes * n : 0);
  MPI_Request request;
  MPI_Igather(tile.pixels.data(), static_cast<int>(bytes), MPI_BYTE, all.data(), static_cast<int>(bytes), MPI_BYTE, 0,
              MPI_COMM_WORLD, &request);
  waitPolled(request);
  std::vector<RgbImage> parts;
  for (int t = 0; rank == 0 && t < n; ++t) {
    RgbImage part(tile.width, tile.height);
    std::copy(all.begin() + static_cast<std::ptrdiff_t>(bytes * t),
              all.begin() + static_cast<std::ptrdiff_t>(bytes * (t + 1)), part.pixels.begin());
    parts.push_back(std::move(part));
  }
  return parts;
}

void writeWall(const std::string& dir, std::uint64_t seq, const std::string& suffix, const RgbImage& image) {
  char name[96];
  std::snprintf(name, sizeof name, "wall_seq%06llu%s.png", static_cast<unsigned long long>(seq), suffix.c_str());
  std::string error;
  if (!writeImage((std::filesystem::path(dir) / name).string(), image, error)) {
    std::fprintf(stderr, "[tile 0] wall capture failed: %s\n", error.c_str());
  }
}

// The projected tiles summed in light at their places.
RgbImage litWall(const WallConfig& wall, const std::vector<RgbImage>& projected, double gamma) {
  const int width = wall.wallWidthPx(), height = wall.wallHeightPx();
  std::vector<float> light(static_cast<std::size_t>(width) * height * 3, 0.0f);
  float to_light[256];
  for (int c = 0; c < 256; ++c) to_light[c] = static_cast<float>(std::pow(c / 255.0, gamma));
  for (int t = 0; t < static_cast<int>(projected.size()); ++t) {
    const RgbImage& part = projected[t];
    const int x0 = wall.tileOffsetXPx(t), y0 = wall.tileOffsetYPx(t);
    const int w = std::min(part.width, width - x0);
    for (int y = 0; y < part.height && y0 + y < height; ++y) {
      const std::uint8_t* src = part.row(y);
      float* dst = light.data() + (static_cast<std::size_t>(y0 + y) * width + x0) * 3;
      for (int i = 0; i < w * 3; ++i) dst[i] += to_light[src[i]];
    }
  }
  RgbImage image(width, height, 0);
  for (std::size_t i = 0; i < light.size(); ++i) {
    const double value = std::pow(std::min(1.0f, light[i]), 1.0 / gamma);
    image.pixels[i] = static_cast<std::uint8_t>(std::lround(255.0 * value));
  }
  return image;
}

}  // namespace

void captureWall(const std::string& dir, const WallConfig& wall, int rank, std::uint64_t seq, const RgbImage& tile,
                 const char* suffix, const RgbImage* projected, double gamma) {
  writeTile(dir, rank, seq, suffix, tile);
  if (projected) writeTile(dir, rank, seq, std::string(suffix) + "_projected", *projected);
  const std::vector<RgbImage> parts = gatherTiles(wall, rank, tile);
  std::vector<RgbImage> projected_parts;
  if (projected) projected_parts = gatherTiles(wall, rank, *projected);
  if (rank != 0) return;
  // A stereo wall: the left eye's tiles (and any of both eyes) in one image,
  // the right eye's in another.
  RgbImage image(wall.wallWidthPx(), wall.wallHeightPx(), 0), right_eye = image;
  bool stereo = false;
  for (int t = 0; t < static_cast<int>(parts.size()); ++t) {
    const Eye eye = wall.tiles[t].eye;
    stereo = stereo || eye == Eye::kRight;
    if (eye != Eye::kRight) blit(parts[t], image, wall.tileOffsetXPx(t), wall.tileOffsetYPx(t));
    if (eye != Eye::kLeft) blit(parts[t], right_eye, wall.tileOffsetXPx(t), wall.tileOffsetYPx(t));
  }
  writeWall(dir, seq, suffix, image);
  if (stereo) writeWall(dir, seq, std::string(suffix) + "_right", right_eye);
  if (projected) writeWall(dir, seq, std::string(suffix) + "_lit", litWall(wall, projected_parts, gamma));
}

}  // namespace tessera
