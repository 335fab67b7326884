// The out-of-core renderer: node levels of a dataset (NodeGeometry) live in
// one GPU arena, arrive by incremental uploads under a per-frame byte budget,
// and are drawn for a camera and a tile frustum with the same headlight
// shading, framebuffer and reversed-Z depth as SceneRenderer, so the two
// paths give the same image of the same triangles. Rendering is relative to
// the eye (invariant 7): each node's origin - eye is computed in double and
// only that small offset reaches float.
//
// GPU byte accounting: init() allocates one buffer of
// NodeRendererSettings::arena_bytes (rounded down to 20-byte units) and no
// other geometry storage ever; a resident or queued level holds
// ceil((20 * vertices + 4 * indices) / 20) * 20 bytes of it (vertices
// interleaved as 20-byte PackedVertex, then u32 indices) until release().
// Besides the arena the renderer holds the framebuffer (8 bytes a pixel),
// the shader program and one staging vector of at most
// upload_budget_bytes_per_frame on the CPU.
//
// All calls must come from the thread whose GL context is current.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include <glm/vec3.hpp>

#include "common/camera.h"
#include "common/image.h"
#include "dataset/payload_codec.h"
#include "render/back_faces.h"

namespace tessera {

// One level of detail of one node, as the hierarchy numbers them.
struct NodeKey {
  std::uint32_t node = 0;
  std::uint32_t level = 0;
  // One 64-bit value per key, the same as the geometry cache's
  // ooc::LevelKey::packed() of the same node and level.
  std::uint64_t packed() const { return (std::uint64_t{node} << 32) | level; }
  friend bool operator==(const NodeKey&, const NodeKey&) = default;
};

struct NodeRendererSettings {
  // Size of the one geometry buffer; a level that does not fit is refused.
  std::uint64_t arena_bytes = 256ull << 20;
  // Bytes pumpUploads() copies into the arena per call (per frame) at most;
  // a larger level is spread over several frames and is drawable only once
  // complete. 0: no limit.
  std::uint64_t upload_budget_bytes_per_frame = 8ull << 20;
  // Back faces of every level drawn (back_faces.h).
  BackFaces back_faces = BackFaces::kDraw;
};

enum class UploadResult {
  kQueued,          // space reserved, bytes follow in pumpUploads()
  kAlreadyPresent,  // queued or resident already; nothing changed
  kNoSpace,         // no free run in the arena is long enough: release() some levels and retry
  kTooLarge,        // larger than the whole arena
  kEmpty,           // no triangles: nothing to draw, nothing stored
};
const char* uploadResultName(UploadResult result);

struct UploadStats {
  std::uint64_t bytes = 0;             // copied into the arena by this call
  std::uint32_t levels_completed = 0;  // became drawable in this call
  std::uint32_t levels_pending = 0;    // still queued after it
  double upload_ms = 0.0;
};

struct NodeDrawStats {
  std::uint64_t triangles = 0;
  std::uint32_t levels_drawn = 0;
  std::uint32_t levels_not_resident = 0;  // asked for but absent or still uploading
  double draw_ms = 0.0;                   // GL submission, not completion
};

// A framebuffer another GL pass (BoxVisibilityTester) may draw into, with the
// depth buffer the nodes drawn so far left in it.
struct RenderTargetView {
  unsigned framebuffer = 0;
  int width_px = 0, height_px = 0;
};

class NodeRenderer {
 public:
  NodeRenderer();
  ~NodeRenderer();
  NodeRenderer(const NodeRenderer&) = delete;
  NodeRenderer& operator=(const NodeRenderer&) = delete;

  // Needs a current OpenGL 4.5 core context. Creates the framebuffer
  // (RGBA8 + DEPTH_COMPONENT32F), the program and the arena; releases every
  // level held before. Returns false with `error` on failure (bad size, no
  // 4.5 context, arena allocation refused by the driver).
  bool init(int width_px, int height_px, const NodeRendererSettings& settings, std::string& error);

  // Reserves arena space for `key` and queues its bytes. `origin_m` is the
  // node's NodeRecord::origin (world metres, double); `geometry` positions
  // are relative to it. The renderer keeps the shared pointer only until the
  // level is fully uploaded. Levels without colours are drawn grey
  // (gl::kDefaultColor, as SceneRenderer); levels without normals unlit.
  UploadResult upload(NodeKey key, const glm::dvec3& origin_m, std::shared_ptr<const dataset::NodeGeometry> geometry);
  // Copies queued bytes into the arena, oldest level first, up to the budget.
  // Call it between frames (before beginFrame()): a write into the arena
  // while the frame that reads it is still being rasterized makes llvmpipe
  // flush and wait.
  UploadStats pumpUploads();
  UploadStats pumpUploads(std::uint64_t budget_bytes);  // 0: no limit
  // Frees the level's arena space (cancelling its upload if still queued).
  // No-op for an unknown key.
  void release(NodeKey key);
  void releaseAll();

  bool isResident(NodeKey key) const;      // fully uploaded: draw() will draw it
  bool isPresent(NodeKey key) const;       // resident or queued
  std::uint64_t arenaBytes() const;        // the arena's capacity
  std::uint64_t usedBytes() const;         // held by resident and queued levels
  std::uint64_t largestFreeBytes() const;  // largest level that can be queued now
  std::size_t levelCount() const;          // resident and queued
  std::uint64_t pendingUploadBytes() const;

  // Binds the framebuffer, clears it, and fixes the camera and tile frustum
  // (camera space of `camera`) for the draws of this frame.
  void beginFrame(const Camera& camera, const Frustum& frustum);
  // Draws the resident levels among `keys` in the given order (front to back
  // is fastest; the caller chooses); counts the others as not resident. No
  // culling here: the caller has chosen what to draw. May be called several
  // times per frame (cPLP draws, tests boxes, draws again).
  NodeDrawStats draw(std::span<const NodeKey> keys);
  // Levels left out of the main pass because every face of theirs turns
  // away from the eye (normal cones; the main pass would cull them all):
  // with BackFaces::kAuto the next back pass covers the resident ones as it
  // covers drawn levels, so the probe still finds their back faces and, once
  // it has, draws them; otherwise nothing.
  void coverInBackPass(std::span<const NodeKey> keys);
  // With BackFaces::kAuto, draws the back faces of the levels draw() drew
  // (or coverInBackPass() named) since beginFrame() or the last back pass
  // that this frame's pass covers (all, or one slice: back_faces.h);
  // otherwise nothing. After the frame's last draw(): endPass() and finish()
  // call it too.
  NodeDrawStats drawBackPass();
  // The back pass if due, then waits for the GPU (glFinish) without ending
  // the frame: before the arena is rewritten for more levels of the same
  // frame (the depth buffer carries over).
  void endPass();
  // Ends the frame: the back pass if due, then waits for the GPU (glFinish).
  void finish();
  // What the last frame ended by finish() measured of its back faces.
  BackFaceFrame backFaces() const;
  // Replaces NodeRendererSettings::back_faces; starts kAuto's probe schedule
  // again.
  void setBackFaces(BackFaces mode);
  // The framebuffer contents, rows top to bottom (finish() first).
  RgbImage readback();
  // The framebuffer and its size (init()'s), for other passes and for
  // presenting it.
  RenderTargetView target() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
