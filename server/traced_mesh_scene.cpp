// A scene in memory ray-traced as a tile scene (--renderer embree): the plant
// or a mesh file, read whole by every rank and traced by MeshTracer (Embree
// 3), one primary ray a pixel centre of the tile's own off-axis sub-frustum
// (iWalk's sort-first tiles, seeds/000 ch. 5.3). Nothing is culled: a ray
// stops at the nearest surface, so hidden and off-screen triangles cost only
// their share of the BVH. Cost per frame: O(pixels x log triangles) on the
// rank's threads; a frame shown in a window adds one texture upload.
#include <chrono>
#include <cstdio>

#include "common/camera_fit.h"
#include "common/clock.h"
#include "raytrace/mesh_tracer.h"
#include "server/image_presenter.h"
#include "server/tile_scene.h"

namespace tessera {
namespace {

class TracedMeshScene final : public TileScene {
 public:
  TracedMeshScene(const TileSceneOptions& options, int tile)
      : options_(options), tile_(tile), tracer_(MeshTracerOptions{options.render_threads, 0}) {}

  bool init(int width_px, int height_px, std::string& error) override {
    if (!tracer_.init(width_px, height_px, error)) {
      error = "ray tracer: " + error;
      return false;
    }
    back_faces_.set(options_.dataset.back_faces,
                    static_cast<std::uint64_t>(width_px) * static_cast<std::uint64_t>(height_px));
    return true;
  }

  std::string choices() const override {
    const std::string line =
        tracedRendererLine(tracer_.threads(), options_.render_threads_reason, tracer_.packetWidth(),
                           "no occlusion culling or chunks: each ray stops at its nearest surface, so hidden triangles "
                           "cost nothing to "
                           "cull");
    return line + wholeTileBackFacesChoice(options_.dataset.back_faces) + "\n";
  }

  // Each rank reads its own copy of the scene (a shared or local path), so
  // one rank can fail where the others succeed.
  bool load(std::string& error) override {
    const auto t0 = std::chrono::steady_clock::now();
    Mesh mesh;
    std::string description;
    if (!readTileMesh(options_, mesh, description, error)) return false;
    const double load_s = msSince(t0) / 1000.0;
    if (!tracer_.setMesh(mesh, error)) {
      error = "ray tracer: " + error;
      return false;
    }
    bounds_ = triangleBounds(mesh);
    if (tile_ == 0 && !options_.quiet) {
      const TraceBuildStats& b = tracer_.buildStats();
      std::fprintf(stderr, "[tile 0] scene: %s (loaded in %.2f s; BVH built in %.2f s, %.1f MiB)\n",
                   description.c_str(), load_s, b.build_ms / 1000.0, static_cast<double>(b.bvh_bytes) / (1 << 20));
    }
    return true;
  }

  Box3 bounds() const override { return bounds_; }
  std::uint64_t triangleCount() const override { return tracer_.buildStats().triangles; }

  // triangles: every triangle of the scene, all of which the rays may hit
  // (the BVH holds them all; none is culled before tracing); no chunks.
  void draw(const TileFrame& frame, proto::FrameStats& stats) override {
    const Frustum frustum = tileFrustum(frame.wall, frame.camera, frame.tile);
    double trace_ms = 0.0;
    back_ = back_faces_.drawFrame([&](bool cull) {
      tracer_.setCullBackFaces(cull);
      const TraceStats traced = tracer_.draw(frame.camera, frustum);
      trace_ms += traced.frame_ms;
      return traced.back_face_pixels;
    });
    stats.triangles = tracer_.buildStats().triangles;
    stats.chunks_drawn = 0;
    stats.chunks_total = 0;
    stats.cull_ms = 0.0f;
    stats.draw_ms = static_cast<float>(trace_ms);
    stats.refine |= proto::kRefineExact;  // every triangle in the BVH, always
  }

  // The image is complete when draw() returns.
  void finish(proto::FrameStats& stats) override { setBackFaceStats(back_, stats); }

  RgbImage readback() override { return tracer_.image(); }

  void present(Platform& platform) override { presenter_.present(platform, tracer_.image(), tile_); }

 private:
  const TileSceneOptions options_;
  const int tile_;
  MeshTracer tracer_;
  WholeTileBackFaces back_faces_;
  BackFaceFrame back_;
  ImagePresenter presenter_;
  Box3 bounds_;
};

}  // namespace

// A scene in memory under --renderer embree (a dataset under it is the
// traced-dataset kind's, tried first).
extern const TileSceneKind kTracedMeshTileScene{
    "traced-mesh",
    [](const TileSceneOptions& options) { return options.renderer == TileRenderer::kEmbree; },
    [](const TileSceneOptions& options, int tile) -> std::unique_ptr<TileScene> {
      return std::make_unique<TracedMeshScene>(options, tile);
    },
};

}  // namespace tessera
