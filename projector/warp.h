// A projector's warp (the wall file's tiles[].warp): for each pixel of what
// the projector shows, the point of the tile's picture it shows, sampled
// bilinearly. Coordinates are fractions of the image, (0,0) the top-left
// corner and (1,1) the bottom-right; a pixel is its centre. A homography
// maps the output point (s, t, 1) to (u w, v w, w); a grid file gives the
// source point (u, v) at a lattice of output points, interpolated
// bilinearly between them. Outside the picture: black.
//
// Grid files are JSON, as warp calibration tools can write them:
//   {"columns": C, "rows": R, "uv": [[u, v], ...]}
// C x R >= 2 x 2 points, rows from the top, each row from the left; point
// (i, j) is the source of the output point (i / (C-1), j / (R-1)), so the
// four corners of the lattice are the output image's corners.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/wall.h"

namespace tessera {

struct WarpGrid {
  int columns = 0, rows = 0;
  std::vector<double> uv;  // columns * rows pairs, rows from the top
};

// Reads a grid file. False with `error` naming the file, the entry and the
// reason (not JSON, too few points, a coordinate that is not finite).
bool readWarpGrid(const std::string& path, WarpGrid& grid, std::string& error);

// Where each output pixel samples the picture: a source pixel and the
// bilinear weights of its right and lower neighbours.
struct WarpMap {
  int width = 0, height = 0;
  bool identity = true;               // every pixel samples itself exactly: nothing to do
  std::vector<std::int32_t> x0, y0;   // per output pixel; x0 < 0: outside the picture (black)
  std::vector<std::uint16_t> fx, fy;  // 0..256: the weight of x0 + 1 (y0 + 1) in 256ths
};

// The map of `warp` for an image of width x height. The grid's file is read
// here; false with `error` when it cannot be.
bool makeWarpMap(const WarpConfig& warp, int width, int height, WarpMap& map, std::string& error);

}  // namespace tessera
