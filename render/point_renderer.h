// The renderer of point datasets: node levels of splats (dataset::NodePoints)
// drawn for a camera and a tile frustum into the same framebuffer, reversed-Z
// depth and background as the triangle renderers, relative to the eye
// (invariant 7). Two modes:
//   opaque    depth-tested discs: oriented in their normal's plane where the
//             points have normals (each fragment intersects its pixel's ray
//             with the disc and writes that depth), facing the eye where
//             they do not; lit by the headlight as triangles are.
//   additive  scattered data, order-independent cumulative blending (seed
//             003 sec. 4, C = c1 + c2): each splat adds colour x weight x
//             exposure over its disc; one smaller than a pixel adds its
//             area's share to one pixel (seed 003 eq. 3), so a level and the
//             points it stands for give the same light (their flux is equal).
//             The light sums in a float buffer, added to the sky once at
//             finish() with one rounding to 8 bits (the high dynamic range
//             the seed's sec. 10 asks for): summed in 8 bits, light under
//             half a step a splat was lost, and the same points grouped
//             into other levels came out 7% brighter or darker (measured).
//   blended   scattered data seen as semi-transparent matter, the "over"
//             operator (seed 003 sec. 6): each splat a disc of constant
//             opacity 1 - (1 - opacity)^weight (a level's splat as opaque
//             as the input splats it stands for, stacked), a sub-pixel one
//             its area's share of that; drawn back to front: the caller
//             gives the levels in that order (orderBackToFront), and each
//             level's splats are bucket sorted by distance from the eye
//             every frame (backToFrontOrder). Premultiplied colour blends
//             into the float buffer, composited over the sky at finish().
//             Distances from the eye, not depths along a tile's axis, so
//             every tile of a wall sorts alike (invariant 1).
// Every splat is a screen-aligned quad (an instance of a 4-vertex strip)
// around its projected disc, at least a pixel wide: triangles clip at the
// tile's edges where wide GL points vanish with their centre (measured on
// llvmpipe: the seam test fails with them as it does when such splats are
// dropped), so a disc that straddles two tiles is drawn by both (invariant
// 1). Splats that project under a pixel are drawn as one-pixel GL points
// instead: the same pixels, a quarter of the vertices and no triangles, and
// a point that small never straddles a tile's edge. A level's buffer holds
// its splats by radius, smallest first, so those under a pixel at the
// level's nearest depth are a prefix (found to 1/64 of the level from a
// table of radii kept at upload); blended splats keep one back-to-front
// sequence, so only a level wholly under a pixel goes as points.
// Additive splats under 8 pixels and opaque ones under 4 (the prefix of a
// level under that at its nearest depth) are not drawn but go through a
// compute pass, one invocation a splat over the same pixels (the centres its
// disc holds; one pixel under a pixel). Additive: it adds its light (its
// area's share under a pixel) in a buffer of fixed point, integer sums that
// give the same bytes whatever the order. Opaque: a pass keeps each pixel's
// nearest depth (atomicMax of reversed-Z bits; an oriented disc's depth
// where the pixel's ray meets it), a second the largest packed colour at
// that depth (the same colour whatever the order), and a full-screen pass
// merges them into the target through its depth test. On llvmpipe, which
// runs every vertex and primitive set-up in one thread, a GL point costs
// 0.25-0.7 us, the compute pass 0.07-0.27 us a splat under 3 px on every
// thread (tessera-bench-point-draw).
//
// GPU memory: one buffer per resident level, 32 bytes a point, least
// recently drawn levels released first to stay under `gpu_bytes`; the
// framebuffer, the compute pass's buffer (12 bytes a pixel) and, for
// additive and blended splats, a float sum (16 bytes a pixel). Blended splats
// also keep each resident level's positions in host memory for the sort
// (12 bytes a point, hostBytes()) and upload a frame's order (4 bytes a
// drawn point).
//
// All calls must come from the thread whose GL context is current.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/camera.h"
#include "common/color_map.h"
#include "common/image.h"
#include "dataset/dataset_format.h"
#include "dataset/point_payload.h"
#include "render/node_renderer.h"

namespace tessera {

enum class SplatMode { kOpaque = 0, kAdditive = 1, kBlended = 2 };  // the shader's u_mode
const char* splatModeName(SplatMode mode);                          // "opaque", "additive", "blended"

struct PointStyle {
  SplatMode mode = SplatMode::kOpaque;
  // Colour from the scalar through `color_map` over [scalar_min, scalar_max]
  // (when the points have scalars), else the points' colours, else grey.
  bool color_by_scalar = false;
  ColorMap color_map;
  float scalar_min = 0.0f, scalar_max = 1.0f;
  float exposure = 0.25f;   // additive: light of one input point's splat
  float opacity = 0.2f;     // blended: opacity of one input point's splat, (0, 1]
  float size_scale = 1.0f;  // every radius times this
  // Small additive and opaque splats through the compute pass; false: every
  // splat drawn by GL (the other half of the compute pass's tests).
  bool compute_pass = true;
};

// A point dataset's splats as a command line asks for them (tessera-server
// and tessera-render take the same options): `splats` "opaque", "additive",
// "blended" or "auto" (the dataset's kind: additive for scattered data,
// opaque for surfaces); the colour map of its scalar, over `scalar_range`
// ("MIN,MAX"; empty: the dataset's range).
struct PointStyleOptions {
  std::string splats = "auto";
  std::string color_map = "viridis";
  std::string scalar_range;
  float exposure = 0.25f;
  float opacity = 0.2f;
  float splat_scale = 1.0f;
};

// "MIN,MAX" with MIN < MAX; false for anything else.
bool parseScalarRange(const std::string& text, float& min, float& max);

// The style of the splats of `hierarchy` (a point dataset) under `options`.
// False with `error` naming the option that is wrong.
bool pointStyleFor(const dataset::Hierarchy& hierarchy, const PointStyleOptions& options, PointStyle& style,
                   std::string& error);

// The order in which blended splats are drawn: `keys` sorted by the
// distance from `eye_m` to the centre of their node's box, farthest first
// (ties by node, then level). Sorting the clusters' centres is how seed 003
// sec. 6 orders them; it equals the octree's back-to-front order between
// cells of one size, and may misorder a small cell beside a large one.
void orderBackToFront(const dataset::Hierarchy& hierarchy, const glm::dvec3& eye_m, std::vector<NodeKey>& keys);

// The back-to-front order of splats at `distances` from the eye (metres):
// indices, farthest first, by a stable bucket sort (O(n + buckets), seed
// 003 sec. 6) over max(4n, 1024) buckets between the nearest and the
// farthest; splats in one bucket keep their index order. Appends to
// `order`; `counts` is scratch.
void backToFrontOrder(std::span<const float> distances, std::vector<std::uint32_t>& counts,
                      std::vector<std::uint32_t>& order);

struct PointDrawStats {
  std::uint64_t points = 0;
  std::uint32_t levels_drawn = 0;
  std::uint32_t levels_not_resident = 0;
  std::uint32_t levels_as_points = 0;  // every splat under a pixel: drawn as one-pixel GL points
  std::uint64_t points_as_pixels = 0;  // splats drawn as one-pixel GL points (those under a pixel)
  std::uint64_t splats_computed = 0;   // splats through the compute pass (additive under 8 px, opaque under 4)
};

class PointRenderer {
 public:
  PointRenderer();
  ~PointRenderer();
  PointRenderer(const PointRenderer&) = delete;
  PointRenderer& operator=(const PointRenderer&) = delete;

  // The framebuffer and programs; needs a current OpenGL 4.5 context.
  bool init(int width_px, int height_px, const PointStyle& style, std::uint64_t gpu_bytes, std::string& error);
  void setStyle(const PointStyle& style);
  const PointStyle& style() const;

  // Makes `points` of `key` (whose node origin is `origin_m`) resident, if
  // it is not, releasing least recently used levels to stay under the
  // budget, but none used since beginFrame(). False when the level does
  // not fit without those (or alone exceeds the budget).
  bool upload(NodeKey key, const glm::dvec3& origin_m, const dataset::NodePoints& points);
  bool isResident(NodeKey key) const;
  // Marks a resident level as used this frame (so no upload evicts it before
  // it is drawn); false when it is not resident.
  bool keep(NodeKey key);
  void release(NodeKey key);
  void releaseAll();
  std::uint64_t residentBytes() const;
  std::uint64_t budgetBytes() const;
  static std::uint64_t levelBytes(std::size_t points) { return 32ull * points; }

  std::uint64_t hostBytes() const;  // blended: the resident levels' positions kept for the sort

  // Clears the frame (call it before the frame's uploads and keep()s);
  // draw() may be called several times before finish(). Levels are drawn
  // in the order given (blended splats: back to front, orderBackToFront).
  void beginFrame(const Camera& camera, const Frustum& frustum);
  PointDrawStats draw(std::span<const NodeKey> keys);
  void finish();
  // Returns once every draw so far has finished (glFinish): for timing.
  void waitForDrawing();
  RgbImage readback();
  unsigned framebuffer() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
