// A scene in memory as a tile scene: the plant or a mesh file, read whole by
// every rank and drawn with SceneRenderer, chunks culled against the tile's
// own sub-frustum (iWalk's sort-first tiles, seeds/000 ch. 5.3). Cost per
// frame: every chunk's box tested, every chunk inside drawn.
#include <chrono>
#include <cstdio>

#include "common/camera_fit.h"
#include "common/clock.h"
#include "render/platform.h"
#include "render/scene_renderer.h"
#include "server/tile_scene.h"

namespace tessera {
namespace {

class MeshTileScene final : public TileScene {
 public:
  MeshTileScene(const TileSceneOptions& options, int tile) : options_(options), tile_(tile) {}

  bool init(int width_px, int height_px, std::string& error) override {
    if (!renderer_.init(width_px, height_px, error)) {
      error = "renderer: " + error;
      return false;
    }
    renderer_.setBackFaces(options_.dataset.back_faces);
    return true;
  }

  std::string choices() const override { return backFacesChoice(options_.dataset.back_faces) + "\n"; }

  // Each rank reads its own copy of the scene (a shared or local path), so
  // one rank can fail where the others succeed.
  bool load(std::string& error) override {
    const auto t0 = std::chrono::steady_clock::now();
    Mesh mesh;
    std::string description;
    if (!readTileMesh(options_, mesh, description, error)) return false;
    renderer_.setMesh(mesh, options_.chunk_triangles);
    bounds_ = triangleBounds(mesh);
    triangles_ = mesh.triangleCount();
    if (tile_ == 0 && !options_.quiet) {
      std::fprintf(stderr, "[tile 0] scene: %s (loaded and uploaded in %.2f s)\n", description.c_str(),
                   msSince(t0) / 1000.0);
    }
    return true;
  }

  Box3 bounds() const override { return bounds_; }
  std::uint64_t triangleCount() const override { return triangles_; }

  void draw(const TileFrame& frame, proto::FrameStats& stats) override {
    const RenderStats rs = renderer_.draw(frame.camera, tileFrustum(frame.wall, frame.camera, frame.tile));
    stats.triangles = rs.triangles;
    stats.chunks_drawn = rs.chunks_drawn;
    stats.chunks_total = rs.chunks_total;
    stats.cull_ms = static_cast<float>(rs.cull_ms);
    stats.draw_ms = static_cast<float>(rs.draw_ms);
    stats.refine |= proto::kRefineExact;  // every triangle in view, always
  }

  void finish(proto::FrameStats& stats) override {
    renderer_.finish();
    setBackFaceStats(renderer_.backFaces(), stats);
  }

  RgbImage readback() override { return renderer_.readback(); }

  void present(Platform& platform) override {
    platform.present(renderer_.framebuffer(), renderer_.width(), renderer_.height());
  }

 private:
  const TileSceneOptions options_;
  const int tile_;
  SceneRenderer renderer_;
  Box3 bounds_;
  std::uint64_t triangles_ = 0;
};

}  // namespace

// Whatever no other kind took: the scene in memory (the plant, or --mesh).
extern const TileSceneKind kMeshTileScene{
    "mesh",
    [](const TileSceneOptions&) { return true; },
    [](const TileSceneOptions& options, int tile) -> std::unique_ptr<TileScene> {
      return std::make_unique<MeshTileScene>(options, tile);
    },
};

}  // namespace tessera
