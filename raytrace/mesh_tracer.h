// A ray-traced tile renderer of a Mesh in memory (Embree 3), the CPU
// counterpart of SceneRenderer (render/scene_renderer.h): one primary ray
// through the centre of every pixel of a tile's off-axis frustum, shaded
// with the GL renderers' headlight (raytrace/headlight.h), so the image
// equals what SceneRenderer draws of the same mesh, camera and frustum but
// for pixels on triangle edges, where rasterization rules and ray hits
// disagree. A frame's cost follows the pixels and only the logarithm of the
// triangles.
//
// Precision (invariant 7): the mesh is kept as float offsets from its own
// origin, in double; each frame the eye is subtracted from that origin in
// double and only the small difference reaches float, as the rays' origin.
// Depth: a ray's parameter t is the camera-space depth, and its range is
// [near, far] of the frustum, so near and far clip as the GL frustum's
// planes do (not as spheres).
//
// Threads: all calls to one tracer must come from one thread. draw() shares
// the image's blocks out over the tracer's pool (the calling thread and
// threads - 1 more); setMesh() builds the BVH on Embree's threads, held to
// the same count ("threads=N" of the Embree device; with TBB that cap is
// the whole process's, so tracers of one process should ask for the same).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "common/camera.h"
#include "common/image.h"
#include "common/mesh.h"

namespace tessera {

struct MeshTracerOptions {
  // Threads that trace a frame and build the BVH, the caller's included;
  // 0: std::thread::hardware_concurrency().
  int threads = 0;
  // Rays a packet (rtcIntersect4, 8 or 16 over a 2x2, 4x2 or 4x4 block of
  // pixels); 0: the widest the Embree device reports as native on this CPU.
  int packet_width = 0;
};

// What one draw() cost.
struct TraceStats {
  std::uint64_t rays = 0;  // primary rays, one a pixel
  std::uint64_t hits = 0;  // of them, rays that hit a triangle (the rest show the background)
  // Pixels whose nearest surface is a back face (wound clockwise on the
  // screen): what BackFaces::kAuto's probe counts. Counted whether back
  // faces are drawn (the hits on them) or culled (the pixels where a culled
  // back face lay nearer than the surface shown, or in front of nothing).
  std::uint64_t back_face_pixels = 0;
  double frame_ms = 0.0;  // draw() from call to return
  // Thread time, summed over the pool: ray generation and traversal
  // (rtcIntersectN), and the lighting and 8-bit output of the hits.
  double trace_ms = 0.0;
  double shade_ms = 0.0;
};

// What the last setMesh() built.
struct TraceBuildStats {
  std::uint64_t triangles = 0;
  std::uint64_t vertices = 0;
  double build_ms = 0.0;  // rtcCommitScene
  // Embree's own memory (the device's memory monitor): what the scene holds
  // after the build (the BVH), and the most it held during it.
  std::uint64_t bvh_bytes = 0;
  std::uint64_t build_peak_bytes = 0;
  // The tracer's copy of the mesh that the BVH and the shading read: 24
  // bytes a vertex (float position, quantized normal, colour), 12 a triangle.
  std::uint64_t mesh_bytes = 0;
};

class MeshTracer {
 public:
  explicit MeshTracer(const MeshTracerOptions& options = {});
  ~MeshTracer();
  MeshTracer(const MeshTracer&) = delete;
  MeshTracer& operator=(const MeshTracer&) = delete;
  MeshTracer(MeshTracer&&) noexcept;
  MeshTracer& operator=(MeshTracer&&) noexcept;

  // Creates the Embree device, the pool and the image (width x height,
  // allocated once: draw() allocates nothing). Returns false with `error`
  // (Embree's message, or the size or option refused) on failure; the tracer
  // is then unusable. A second call starts over without a mesh.
  bool init(int width_px, int height_px, std::string& error);
  // Copies `mesh` (it may be freed afterwards) and builds its BVH. Missing
  // normals are computed by the crease rule (common/crease_normals.h) on a
  // copy, missing colours drawn grey, as SceneRenderer does. Returns false
  // with `error` when Embree refuses (out of memory); the tracer then draws
  // no mesh. After init().
  bool setMesh(const Mesh& mesh, std::string& error);
  // Back faces culled (true) or drawn, as BackFaces::kCull and kDraw of
  // render/back_faces.h; drawn until set. A culled back face lets the ray
  // go on to the surface behind it, as GL_CULL_FACE does.
  void setCullBackFaces(bool cull);
  // Traces the tile of `frustum` (camera space of `camera`) into image().
  // Only the camera's position and orientation and the frustum count (the
  // frustum's near and far, not the camera's, bound the rays).
  TraceStats draw(const Camera& camera, const Frustum& frustum);
  // The last frame, rows top to bottom (as SceneRenderer::readback());
  // background before the first draw(). Valid until the next draw() or init().
  const RgbImage& image() const;

  const TraceBuildStats& buildStats() const;
  int width() const;
  int height() const;
  int threads() const;
  int packetWidth() const;  // after init()

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
