// Hand-built walls shared by the client's unit tests.
#pragma once

#include "common/wall.h"

namespace tessera::client::test {

// 2x1 wall of 64x32 px tiles, no bezels (the hub and monitor tests; their
// fake tiles announce 16x8 px thumbnails).
inline WallConfig wall2x1() {
  return parseWallConfig(R"({
    "name": "2x1",
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [2, 0, 0], "top_left_m": [0, 0.5, 0],
             "columns": 2, "rows": 1, "tile_pixels": [64, 32]}
  })",
                         "wall2x1.json");
}

// 2x2 wall of 320x256 px tiles, no bezels.
inline WallConfig wall2x2() {
  return parseWallConfig(R"({
    "name": "2x2",
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [1.6, 0, 0], "top_left_m": [0, 1.28, 0],
             "columns": 2, "rows": 2, "tile_pixels": [320, 256]}
  })",
                         "wall2x2.json");
}

// 2x2 wall of 64x32 px tiles, no bezels (tile numbering tests).
inline WallConfig wall2x2Small() {
  return parseWallConfig(R"({
    "name": "2x2",
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [2, 0, 0], "top_left_m": [0, 1, 0],
             "columns": 2, "rows": 2, "tile_pixels": [64, 32]}
  })",
                         "wall2x2_small.json");
}

// 3x1 wall of 100x80 px tiles 0.5 m wide with 0.1 m mullions: 20 px bezels,
// 340 px wall.
inline WallConfig wall3x1Bezels() {
  return parseWallConfig(R"({
    "name": "3x1 bezels",
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [1.7, 0, 0], "top_left_m": [0, 0.4, 0],
             "columns": 3, "rows": 1, "tile_pixels": [100, 80], "bezel_m": [0.1, 0.0]}
  })",
                         "wall3x1.json");
}

}  // namespace tessera::client::test
