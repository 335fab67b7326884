// The in-memory ("draw everything") renderer: a Mesh split into spatial
// chunks, each culled against the tile's own sub-frustum and drawn with
// OpenGL 4.5 core into a framebuffer object. Rendering is relative to the eye
// (invariant 7): chunk origins are double, vertex positions float offsets.
// Depth is reversed-Z into a 32-bit float buffer (glClipControl ZERO_TO_ONE).
//
// All calls must come from the thread whose GL context is current.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/camera.h"
#include "common/image.h"
#include "common/mesh.h"
#include "render/back_faces.h"

namespace tessera {

struct RenderStats {
  std::uint64_t triangles = 0;  // triangles submitted after culling
  std::uint32_t chunks_drawn = 0;
  std::uint32_t chunks_total = 0;
  double cull_ms = 0.0;
  double draw_ms = 0.0;  // GL submission, not completion
};

class SceneRenderer {
 public:
  SceneRenderer();
  ~SceneRenderer();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;

  // Needs a current OpenGL 4.5 core context. Creates the FBO (RGBA8 colour,
  // DEPTH_COMPONENT32F) and shaders. Returns false with `error` on failure.
  bool init(int width_px, int height_px, std::string& error);
  // Splits `mesh` into chunks of at most `max_chunk_triangles` and uploads
  // them; the mesh may be freed afterwards. Missing normals are computed by
  // the crease rule (common/crease_normals.h) on a copy, missing colours
  // drawn grey.
  void setMesh(const Mesh& mesh, std::uint32_t max_chunk_triangles = 65536);
  // Clears and draws every chunk that may intersect `frustum` (camera space
  // of `camera`). Decisions depend only on the camera and the frustum, so a
  // tile and the whole-wall render agree (invariant 1).
  // With BackFaces::kAuto on a probe frame, the back pass follows
  // (back_faces.h).
  RenderStats draw(const Camera& camera, const Frustum& frustum);
  // What draw() does with back faces; kDraw until set. Starts kAuto's probe
  // schedule again. After init(): the probe's threshold is a share of the
  // framebuffer's pixels.
  void setBackFaces(BackFaces mode);
  // Ends the frame: waits for the GPU (glFinish).
  void finish();
  // What the last frame ended by finish() or readback() measured of its
  // back faces.
  BackFaceFrame backFaces() const;
  // The FBO contents, rows top to bottom.
  RgbImage readback();
  unsigned framebuffer() const;
  int width() const;
  int height() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
