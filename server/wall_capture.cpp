// Wall captures (wall_capture.h): one MPI_Igather of the tiles' RGB bytes to
// rank 0, polled (frame_sync.h's waitPolled), then a blit of each tile at its
// place in the wall. Cost: the wall's pixels through rank 0, once a capture.
#include "server/wall_capture.h"

#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "image_io/image_io.h"
#include "server/frame_sync.h"

namespace tessera {

void captureWall(const std::string& dir, const WallConfig& wall, int rank, std::uint64_t seq, const RgbImage& tile,
                 const char* suffix) {
  char name[64];
  std::snprintf(name, sizeof name, "tile%d_seq%06llu%s.png", rank, static_cast<unsigned long long>(seq), suffix);
  std::string error;
  if (!writeImage((std::filesystem::path(dir) / name).string(), tile, error)) {
    std::fprintf(stderr, "[tile %d] capture failed: %s\n", rank, error.c_str());
  }
  const int n = wall.tileCount();
  const std::size_t bytes = tile.pixels.size();
  std::vector<std::uint8_t> all(rank == 0 ? bytes * n : 0);
  MPI_Request request;
  MPI_Igather(tile.pixels.data(), static_cast<int>(bytes), MPI_BYTE, all.data(), static_cast<int>(bytes), MPI_BYTE, 0,
              MPI_COMM_WORLD, &request);
  waitPolled(request);
  if (rank != 0) return;
  RgbImage image(wall.wallWidthPx(), wall.wallHeightPx(), 0);
  for (int t = 0; t < n; ++t) {
    RgbImage part(tile.width, tile.height);
    std::copy(all.begin() + static_cast<std::ptrdiff_t>(bytes * t),
              all.begin() + static_cast<std::ptrdiff_t>(bytes * (t + 1)), part.pixels.begin());
    blit(part, image, wall.tileOffsetXPx(t), wall.tileOffsetYPx(t));
  }
  std::snprintf(name, sizeof name, "wall_seq%06llu%s.png", static_cast<unsigned long long>(seq), suffix);
  if (!writeImage((std::filesystem::path(dir) / name).string(), image, error)) {
    std::fprintf(stderr, "[tile 0] wall capture failed: %s\n", error.c_str());
  }
}

}  // namespace tessera
