// What one tile server draws, behind one interface: a scene in memory (a
// mesh, drawn whole with SceneRenderer or ray-traced with MeshTracer), a
// dataset out of core (DatasetTile on GL, NodeTracer's levels ray-traced),
// or a point dataset (splats, point_dataset_scene.cpp), and later other
// kinds of scene (volumes). The frame loop (tile_server.h) only talks to a TileScene; which
// kind it gets is decided by the table of kinds below, from the command
// line's scene options and the dataset, never by branches in the loop.
//
// A new kind is one file that defines its TileScene and its TileSceneKind
// constant, plus one entry in the table (tile_scene.cpp).
//
// Thread: every call from the thread whose Platform context is current (the
// frame loop's); a kind's own threads are internal to it.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "common/camera.h"
#include "common/image.h"
#include "common/mesh.h"
#include "common/protocol.h"
#include "common/wall.h"
#include "input/scene_source.h"
#include "render/back_faces.h"
#include "render/point_renderer.h"
#include "server/dataset_tile.h"

namespace tessera {

class Platform;

// Which renderer makes a tile's pixels: OpenGL (rasterized through the
// platform's context) or Embree (ray-traced on the CPU, raytrace/).
enum class TileRenderer { kGl, kEmbree };
const char* tileRendererName(TileRenderer renderer);  // "gl", "embree"

// What a tile's scene is made from: the command line's scene options.
struct TileSceneOptions {
  SceneSource source;                     // a scene in memory: the plant generator or a mesh file
  std::uint32_t chunk_triangles = 65536;  // in memory: triangles per culling chunk
  TileRenderer renderer = TileRenderer::kGl;
  // The threads a CPU renderer (kEmbree) traces with, the caller's included,
  // at least 1; and why that many, for the choices line (e.g. "auto: 2 cores
  // / 2 ranks on this host"). The tile server resolves --render-threads.
  int render_threads = 1;
  std::string render_threads_reason = "as asked";
  // Out of core when dataset.dataset_dir is set. dataset.back_faces is the
  // back-face mode of every kind.
  DatasetTileSettings dataset;
  PointStyleOptions points;  // a point dataset's splats (render/point_renderer.h)
  bool quiet = false;        // print errors only
};

// One frame of one tile: the camera all ranks agreed on, on `tile` of `wall`.
struct TileFrame {
  const WallConfig& wall;
  const Camera& camera;
  int tile = 0;
  // When the frame will be shown (seconds of steady_clock since its epoch),
  // for kinds that predict the camera.
  double shown_s = 0.0;
  // Time a frame-rate cap leaves this frame, which a kind may spend waiting
  // for geometry (0: none).
  double slack_ms = 0.0;
  // Whether the camera rests (the frame refines the last image), and what
  // ends its waits early.
  FrameRest rest;
  // > 0: the screen-space error threshold of this frame's levels of detail
  // (a frame-rate target chose it, the same on every tile); 0: the tile's
  // own. Ignored at rest.
  double error_px = 0.0;
};

class TileScene {
 public:
  virtual ~TileScene() = default;

  // Sets up the drawing for a tile of width_px x height_px (GL objects, or a
  // dataset opened and its caches sized). Returns false with `error`, which
  // the caller prints after "[tile N] ".
  virtual bool init(int width_px, int height_px, std::string& error) = 0;
  // The lines (each ending in a newline) that say what the tile decided for
  // the settings left to it, and why; after init(). Tile 0 prints them.
  virtual std::string choices() const = 0;
  // Reads what the tile draws where init() did not (a mesh, read whole and
  // uploaded). Returns false with `error` as init() does.
  virtual bool load(std::string& error) {
    (void)error;
    return true;
  }
  // What tile 0 tells the client of the scene, after load(): the box of its
  // triangles (world metres) and how many there are.
  virtual Box3 bounds() const = 0;
  virtual std::uint64_t triangleCount() const = 0;

  // Draws one frame and fills the statistics of its drawing: triangles,
  // chunks drawn and total, cull_ms, draw_ms and the out-of-core fields (0 or
  // untouched where the kind has none), lod_px, and refine's kRefineExact
  // when the image is exact (the finest geometry, everything visible drawn:
  // always for a scene in memory). The frame is ended by finish().
  virtual void draw(const TileFrame& frame, proto::FrameStats& stats) = 0;
  // Whether a frame may be less than exact, so that the camera resting is
  // worth frames drawn again (false: every frame is exact, as a scene in
  // memory is; the frame loop then never draws a rest frame).
  virtual bool refines() const { return false; }
  // Whether drawing the last camera again, at rest, would change nothing:
  // the last image was exact, or the rest has stopped making progress
  // (RestProgress). The frame loop draws the resting camera again while
  // some tile is not settled.
  virtual bool settled() const { return true; }
  // Ends the frame (waits for it to be complete) and fills the back-face
  // statistics (back_pixels, back_pass).
  virtual void finish(proto::FrameStats& stats) = 0;
  // The finished frame, rows top to bottom.
  virtual RgbImage readback() = 0;
  // Shows the last finished frame on `platform` (for a window: a blit and a
  // swap).
  virtual void present(Platform& platform) = 0;
};

// Reads the scene in memory that `options` name (the plant, or a mesh file,
// as loadScene() does) into `mesh`, with loadScene's `description`. Returns
// false with `error` naming the file and what is wrong with it.
bool readTileMesh(const TileSceneOptions& options, Mesh& mesh, std::string& description, std::string& error);

// The first choices line of a ray-traced tile: its threads and why that
// many, its packet width, then `what` (how it draws).
std::string tracedRendererLine(int threads, const std::string& threads_reason, int packet_width, const char* what);

// The line a dataset tile prints once it opened its dataset in `ms`.
void reportDatasetOpened(int tile, const std::string& dataset_dir, const dataset::Hierarchy& hierarchy, double ms);

// The statistics' back_pixels and back_pass of one frame's back faces.
void setBackFaceStats(const BackFaceFrame& frame, proto::FrameStats& stats);

// One kind of tile scene: its name, when it applies, how to make it.
// `applies` may look at what the options name (a dataset says what it
// holds); it prints nothing and fails for nothing: init() reports errors.
struct TileSceneKind {
  const char* name;
  bool (*applies)(const TileSceneOptions& options);
  // `tile` is the rank's tile, for what the scene prints ("[tile N] ...").
  std::unique_ptr<TileScene> (*make)(const TileSceneOptions& options, int tile);
};

// Every kind, in the order they are tried.
std::span<const TileSceneKind* const> tileSceneKinds();
// The first kind of tileSceneKinds() that applies to `options`; the last one
// (a mesh in memory) applies to anything.
const TileSceneKind& chooseTileSceneKind(const TileSceneOptions& options);

}  // namespace tessera
