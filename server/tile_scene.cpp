// The table of tile-scene kinds (tile_scene.h): the first that applies to the
// scene options draws the tile. Out of core before in memory, since a
// dataset directory given on the command line replaces the mesh or plant.
#include "server/tile_scene.h"

#include <algorithm>
#include <cassert>
#include <limits>

namespace tessera {

extern const TileSceneKind kDatasetTileScene;  // dataset_tile_scene.cpp
extern const TileSceneKind kMeshTileScene;     // mesh_tile_scene.cpp

namespace {

// Tried in this order; the last applies to anything.
const TileSceneKind* const kKinds[] = {
    &kDatasetTileScene,
    &kMeshTileScene,
};

}  // namespace

std::span<const TileSceneKind* const> tileSceneKinds() { return kKinds; }

const TileSceneKind& chooseTileSceneKind(const TileSceneOptions& options) {
  for (const TileSceneKind* kind : kKinds) {
    if (kind->applies(options)) return *kind;
  }
  assert(false && "the last tile-scene kind applies to any options");
  return *kKinds[std::size(kKinds) - 1];
}

void setBackFaceStats(const BackFaceFrame& f, proto::FrameStats& s) {
  s.back_pixels =
      f.back_pass
          ? static_cast<std::int64_t>(std::min<std::uint64_t>(f.pixels, std::numeric_limits<std::int64_t>::max()))
          : -1;
  s.back_pass = !f.back_pass ? proto::kBackPassNone
                : f.shown    ? proto::kBackPassDrawn
                : f.whole    ? proto::kBackPassCounted
                             : proto::kBackPassSlice;
}

}  // namespace tessera
