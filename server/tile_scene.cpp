// The table of tile-scene kinds (tile_scene.h): the first that applies to the
// scene options draws the tile. Out of core before in memory, since a
// dataset directory given on the command line replaces the mesh or plant;
// points first among datasets (a dataset says what it holds); ray-traced
// before rasterized, since the GL kinds take any renderer.
#include "server/tile_scene.h"

#include <algorithm>
#include <cassert>
#include <cstdio>
#include <limits>

#include "input/mesh_reader.h"

namespace tessera {

extern const TileSceneKind kPointDatasetTileScene;   // point_dataset_scene.cpp
extern const TileSceneKind kTracedDatasetTileScene;  // traced_dataset_scene.cpp
extern const TileSceneKind kDatasetTileScene;        // dataset_tile_scene.cpp
extern const TileSceneKind kTracedMeshTileScene;     // traced_mesh_scene.cpp
extern const TileSceneKind kMeshTileScene;           // mesh_tile_scene.cpp

namespace {

// Tried in this order; the last applies to anything.
const TileSceneKind* const kKinds[] = {
    &kPointDatasetTileScene, &kTracedDatasetTileScene, &kDatasetTileScene, &kTracedMeshTileScene, &kMeshTileScene,
};

}  // namespace

const char* tileRendererName(TileRenderer renderer) { return renderer == TileRenderer::kEmbree ? "embree" : "gl"; }

std::span<const TileSceneKind* const> tileSceneKinds() { return kKinds; }

const TileSceneKind& chooseTileSceneKind(const TileSceneOptions& options) {
  for (const TileSceneKind* kind : kKinds) {
    if (kind->applies(options)) return *kind;
  }
  assert(false && "the last tile-scene kind applies to any options");
  return *kKinds[std::size(kKinds) - 1];
}

bool readTileMesh(const TileSceneOptions& options, Mesh& mesh, std::string& description, std::string& error) {
  try {
    mesh = loadScene(options.source, &description);
  } catch (const InputError& e) {
    error = e.what();
    return false;
  }
  return true;
}

std::string tracedRendererLine(int threads, const std::string& threads_reason, int packet_width, const char* what) {
  return "renderer embree: tiles ray-traced on the CPU with " + std::to_string(threads) +
         (threads == 1 ? " thread (" : " threads (") + threads_reason + "), packets of " +
         std::to_string(packet_width) + " rays (the widest the CPU runs natively); " + what + "\n";
}

void reportDatasetOpened(int tile, const std::string& dataset_dir, const dataset::Hierarchy& hierarchy, double ms) {
  std::fprintf(stderr, "[tile %d] dataset %s: %llu triangles, %zu nodes, opened in %.2f s\n", tile, dataset_dir.c_str(),
               static_cast<unsigned long long>(hierarchy.total_triangles), hierarchy.nodes.size(), ms / 1000.0);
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
