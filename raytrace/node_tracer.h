// The ray-traced tile renderer of a dataset out of core, the CPU
// counterpart of NodeRenderer (render/node_renderer.h): per frame, a top-
// level Embree scene of instances of the levels the selection chose (each
// a LevelScene, built when its level arrived), traced with MeshTracer's
// rays, packets, pool and headlight (raytrace/tile_trace.h), so the image
// equals what NodeRenderer draws of the same levels, camera and frustum but
// for pixels on triangle edges.
//
// Precision (invariant 7): as NodeRenderer draws relative to the eye, the
// rays start at the eye (origin 0) and each instance is moved by its node's
// origin minus the eye, computed in double; only that difference reaches
// float. Depth: a ray's t is its camera-space depth within [near, far] of
// the frustum, so near and far clip as GL's planes do.
//
// The top-level scene lives only inside draw(): it is built from `levels`,
// traced and released before draw() returns, so no level is held past the
// call. Its bytes (a few hundred a level) are Embree's for that time only.
//
// Threads: all calls to one tracer must come from one thread (the render
// loop). draw() traces on the tracer's pool (the caller and the device's
// threads - 1 more) and builds the top level on the device's threads under
// its build lock, before any level build that waits for it; level builds
// on other threads (LevelScene::build on the fetch threads) go on while it
// traces.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include <glm/vec3.hpp>

#include "common/camera.h"
#include "common/image.h"
#include "raytrace/level_scene.h"
#include "raytrace/mesh_tracer.h"
#include "raytrace/trace_device.h"

namespace tessera {

// One level to draw: its scene, placed at its node's origin
// (NodeRecord::origin, world metres, double). The scene must stay alive
// until draw() returns (the caller holds it, e.g. through the cache's pin).
struct TracedLevel {
  const LevelScene* scene = nullptr;
  glm::dvec3 origin_m{0.0};
};

// What one draw() cost.
struct NodeTraceStats {
  // Rays, hits, back-face pixels, the frame's ms and the pool's trace and
  // shade thread-ms, as MeshTracer counts them. frame_ms includes the top
  // level's build and release.
  TraceStats trace;
  std::uint32_t instances = 0;   // levels in the top-level scene
  std::uint64_t triangles = 0;   // of those levels
  double tlas_build_ms = 0.0;    // the instances and rtcCommitScene of the top level
  double tlas_wait_ms = 0.0;     // before it, waiting for the device's build lock (a level build in progress)
  std::uint64_t tlas_bytes = 0;  // Embree's memory for the top level, freed before draw() returns
};

class NodeTracer {
 public:
  // `device` must be initialized; the tracer shares it with the level
  // scenes it draws (they must be of the same device).
  explicit NodeTracer(std::shared_ptr<TraceDevice> device);
  ~NodeTracer();
  NodeTracer(const NodeTracer&) = delete;
  NodeTracer& operator=(const NodeTracer&) = delete;

  // The pool (the device's threads) and the image (width x height,
  // allocated once: draw() allocates only the top level's instance list,
  // reused from frame to frame). Returns false with `error` for a size out
  // of range.
  bool init(int width_px, int height_px, std::string& error);
  // Back faces culled (true) or drawn, as BackFaces::kCull and kDraw of
  // render/back_faces.h; drawn until set.
  void setCullBackFaces(bool cull);
  // Traces the tile of `frustum` (camera space of `camera`) through
  // `levels` into image(): only the camera's position and orientation and
  // the frustum count. No culling here: the caller chose what to draw. No
  // levels: the background. Returns false with `error` when Embree refuses
  // the top level (out of memory); the image is then the background.
  bool draw(const Camera& camera, const Frustum& frustum, std::span<const TracedLevel> levels, NodeTraceStats& stats,
            std::string& error);
  // The last frame, rows top to bottom (as NodeRenderer::readback());
  // background before the first draw(). Valid until the next draw() or init().
  const RgbImage& image() const;

  int width() const;
  int height() const;
  int threads() const;      // after init()
  int packetWidth() const;  // after init()

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
