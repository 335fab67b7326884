// Per-leaf visibility coefficients and normal cones (iWalk, 000 ch. 3.2):
// coverage of the geometry over its box from the 20 sample directions, drawn
// at 64x64 in the headless GL context of render/ (its EGL platform)
// by a coverage pass of its own: one channel, no depth or lighting, one
// view of each of the 10 opposite pairs of directions (the other is its
// mirror image) in one instanced draw into an atlas and one readback per
// leaf. Measured on the 4M plant's 544 leaves against drawing all 20: 97.3%
// of the coefficients equal, the rest off by at most 4 of 255 (pixel
// centres on an edge, rounded the other way), the GL thread's time 1.97 ->
// 1.16 s.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "common/mesh.h"
#include "dataset/dataset_format.h"

namespace tessera::builder {

using VisibilityCoefficients = std::array<std::uint8_t, dataset::kVisibilitySamples>;

// Normal cone of a mesh's faces (face normals from the winding): axis = the
// normalized area-weighted mean normal, cos = min over faces of dot(n, axis).
// cos = -1 (no culling) when that spread is over 90 degrees or the mean
// vanishes (a closed surface).
struct NormalCone {
  glm::vec3 axis{0.0f, 0.0f, 1.0f};
  float cos_half_angle = -1.0f;
};
NormalCone computeNormalCone(const Mesh& mesh);

// The convex hull of a box's 8 projected corners, counter-clockwise: edges
// points[e] -> points[e + 1] for e < edges (0: no area).
struct ProjectedHull {
  std::array<glm::dvec2, 17> points;
  int edges = 0;
};
ProjectedHull projectedHull(const std::array<glm::dvec2, 8>& corners);
// Twice the signed area of (o, a, b): >= 0 where b is on or left of o -> a.
double hullCross(const glm::dvec2& o, const glm::dvec2& a, const glm::dvec2& b);

// Pixels of the box's projection (fitted to a size x size viewport) covered by
// the convex hull of its 8 corners, counted at pixel centres like a GL
// rasterizer. `corners_ndc` are the corners in [-1,1]^2.
int boxCoveragePixels(const std::array<glm::dvec2, 8>& corners_ndc, int size);

// Owns the one headless GL context of a build, created lazily by the first
// compute(). All calls from one thread (the one that made the context).
class VisibilityRenderer {
 public:
  static constexpr int kSize = 64;
  VisibilityRenderer();
  ~VisibilityRenderer();
  VisibilityRenderer(const VisibilityRenderer&) = delete;
  VisibilityRenderer& operator=(const VisibilityRenderer&) = delete;

  // Fills `out` for `mesh` inside `box` (the node box): for each sample
  // direction, 255 * geometry pixels / box pixels (0 where the box covers no
  // pixel, e.g. a flat box seen edge-on). Returns false, leaving `out` as it
  // is, when no GL context can be made (then unavailableReason() says why and
  // later calls return false at once).
  bool compute(const Mesh& mesh, const Box3& box, VisibilityCoefficients& out);
  bool available() const { return !failed_; }
  const std::string& unavailableReason() const { return reason_; }

 private:
  bool ensureContext();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool failed_ = false;
  std::string reason_;
};

// What compute() should draw for `mesh` in `box`: its vertices clustered on
// a grid (meshopt_simplifySloppy, vertex clustering as in iWalk ch. 3.3)
// whose error is at most `pixels` of the 64x64 view of the box's two
// largest extents. Positions and indices only. Any thread.
//
// At 1 pixel, from the coarsest level of the leaf's chain whose stored
// error is within 1 pixel (coverageProxyLevel), measured with
// tessera-bench-coefficients on 400 leaves of each dataset, against drawing
// the finest level whole (errors in 255ths, mean / 99th percentile / max):
//   10M plant: 17.3% of the triangles, 2.14 / 9 / 18 (the finest level
//              clustered at 1 pixel: 29.5%, 1.81 / 8 / 16)
//   50M plant: 29.8%, 0.91 / 6 / 11 (56.6%, 0.83 / 6 / 11)
//   10M isosurface: 24.3%, 0.21 / 1 / 1 (77.7%, 0.23 / 1 / 2)
// Clustering at 1.5 pixels everywhere drew a third fewer on the 10M plant
// but its mean error rose to 3.55. The builder's choice per leaf is
// leafCoverageProxy.
constexpr double kCoverageProxyPixels = 1.0;
Mesh coverageProxy(const Mesh& mesh, const Box3& box, double pixels = kCoverageProxyPixels);

// A leaf's proxy (levels: its chain, finest first; errors_m: theirs): the
// one at kCoarseProxyPixels (the level within 2 pixels, clustered at 2)
// when it keeps at least kCoarseProxyMinArea of the area of the level the
// 1-pixel proxy starts from, else the 1-pixel proxy. Where clustering at 2
// pixels loses area, thin parts (the plant's pipes) have collapsed, and
// their coverage with them; where it keeps the area (a smooth surface), the
// coverage stays within a few 255ths. Measured with
// tessera-bench-coefficients (--variant leaf) on 400 leaves each: triangles
// drawn against the 1-pixel proxy, and the error in 255ths (mean / 99th
// percentile / max) against drawing the finest level whole, the 1-pixel
// proxy's in brackets:
//   10M plant: 98.6%, 2.17 / 9 / 18 (2.14 / 9 / 18)
//   50M plant: 79.7%, 1.16 / 7 / 12 (0.91 / 6 / 11)
//   10M isosurface: 54.9%, 0.71 / 3 / 6 (0.21 / 1 / 1)
// Against the 1-pixel proxy's area instead (both proxies made for every
// leaf): 95.1%, 78.4% and 54.9% of the triangles, at 2.21, 1.19 and 0.71.
// The 0.98: on the 10M plant the mean over leaves of each leaf's worst
// error was 4.71 with the 1-pixel proxy, 4.86 at 0.98 and 5.49 at 0.95 (the
// coarse proxy on 16% and 36% of the leaves; compared with the 1-pixel
// proxy's area).
constexpr double kCoarseProxyPixels = 2.0;
constexpr double kCoarseProxyMinArea = 0.98;
Mesh leafCoverageProxy(const std::vector<const Mesh*>& levels, const std::vector<float>& errors_m, const Box3& box);

// One pixel of the 64x64 view of `box`, in metres: its second largest
// extent / 64 (the views fit the box's projection, which is at least that).
double coveragePixelMetres(const Box3& box);

// The coarsest level of a node's chain (errors_m, finest first, never
// decreasing) whose error is at most `pixels` of the 64x64 view of `box`.
std::size_t coverageProxyLevel(const std::vector<float>& errors_m, const Box3& box, double pixels);

// Per-direction maximum: the conservative coefficient of an inner node.
void mergeVisibility(VisibilityCoefficients& into, const VisibilityCoefficients& child);

}  // namespace tessera::builder
