// Edge blending where projectors overlap (the wall file's "blend"): for each
// pixel of a tile, the share of the light at that point of the wall that the
// tile's projector gives. Computed from the wall file alone, so every rank
// computes its own tile's, and the shares of the projectors over any point
// add up to one.
//
// A tile's weight falls off towards each of its edges that another tile
// reaches across (an inner edge), over the depth of that overlap:
//   r(p) = product over inner edges e of min(1, d_e(p) / depth_e)^curve,
// and its share is r(p) over the sum of r(p) of every tile covering p. Two
// projectors side by side thus blend as x^c / (x^c + (1 - x)^c) across
// their overlap (x from 1 at one projector's inner edge to 0 at the other's);
// edges on the wall's border never fall off. Only tiles of the same eye
// (TileConfig::eye) blend together. Everything is in the whole
// wall's pixels, at pixel centres, which never lie on an edge: every covered
// pixel has some r > 0.
#pragma once

#include <cstdint>
#include <vector>

#include "common/wall.h"

namespace tessera {

struct BlendMap {
  int width = 0, height = 0;           // the tile's pixels
  std::vector<float> share;            // per pixel, rows top to bottom: 0..1
  std::vector<std::uint8_t> covering;  // per pixel: how many tiles cover it (1 where none overlaps)
  int most_covering = 1;               // the most tiles over any point of the wall
};

// The blend of `tile` (an index into wall.tiles). Any wall: on one whose tiles
// do not overlap every share is 1.
BlendMap blendMap(const WallConfig& wall, int tile);

// The most tiles of the wall showing `eye` that cover one point: the
// overlaps' black level that wall.blend.black_lift raises the rest of the
// wall to. Tiles of different eyes (a stereo pair) never blend together.
int mostCoveringTiles(const WallConfig& wall, Eye eye = Eye::kMono);

}  // namespace tessera
