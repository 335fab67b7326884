// Projector walls for the final pass's tests, written as a user writes them.
#pragma once

#include <string>

#include "common/wall.h"

namespace tessera::test {

// Two 200x160 projectors side by side on a wall of 3.4 m x 1.6 m at 100
// pixels a metre (the whole wall 340x160 pixels), overlapping by 60 pixels,
// with `blend` as the wall's "blend" object ("" for none) and `tile_extra`
// more fields of the first tile.
inline WallConfig twoProjectors(const std::string& blend, const std::string& tile_extra = "") {
  const std::string text = R"({
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [3.4, 0, 0], "top_left_m": [0, 1.6, 0],
             "tile_pixels": [200, 160])" +
                           (blend.empty() ? std::string() : ", \"blend\": " + blend) + R"(},
    "tiles": [{"area_m": [0, 0, 2.0, 1.6])" +
                           tile_extra + R"(}, {"area_m": [1.4, 0, 3.4, 1.6]}]
  })";
  return parseWallConfig(text, "two_projectors.json");
}

// Four 120x100 projectors in a 2x2 arrangement on a 2.0 x 1.7 m wall at 100
// pixels a metre, overlapping by 40 pixels across and 30 down: the middle is
// lit by all four.
inline WallConfig fourProjectors(const std::string& blend) {
  const std::string text = R"({
    "wall": {"bottom_left_m": [0, 0, 0], "bottom_right_m": [2.0, 0, 0], "top_left_m": [0, 1.7, 0],
             "tile_pixels": [120, 100], "blend": )" +
                           blend + R"(},
    "tiles": [{"area_m": [0, 0.7, 1.2, 1.7]}, {"area_m": [0.8, 0.7, 2.0, 1.7]},
              {"area_m": [0, 0, 1.2, 1.0]}, {"area_m": [0.8, 0, 2.0, 1.0]}]
  })";
  return parseWallConfig(text, "four_projectors.json");
}

}  // namespace tessera::test
