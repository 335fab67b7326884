// The wall of the tile-scene tests that run without MPI: one tile of
// 320x256 pixels on a 1.6 x 1.28 m screen.
#pragma once

#include "common/wall.h"

namespace tessera::test {

inline WallConfig oneTileWall() {
  return parseWallConfig(
      R"({"wall": {"bottom_left_m": [-0.8, 0, 0], "bottom_right_m": [0.8, 0, 0], "top_left_m": [-0.8, 1.28, 0],
          "columns": 1, "rows": 1, "tile_pixels": [320, 256]}})",
      "one tile");
}

}  // namespace tessera::test
