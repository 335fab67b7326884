// Sampled distances between two triangle surfaces: the two sides of a
// Hausdorff distance estimated from points on each surface (its vertices,
// points spread by area, and points in triangles picked uniformly, so a small
// part made of many triangles is sampled even where its area is tiny), each
// point's distance to the nearest triangle of the other surface found through
// a uniform grid. What the builder stores as a level's error and what the
// level-error benchmark checks it against. The sampling is deterministic
// (its own generator), so a build gives the same errors every time.
// Cost: O(n) to build a grid, about O(1) a query near the other surface.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace tessera {

// A surface as triangle corners, three a triangle, in world metres.
using TriangleCorners = std::vector<glm::dvec3>;

// Nearest-triangle distances: cells of a uniform grid list the triangles
// whose boxes overlap them; a query searches shells of cells outwards until
// the nearest triangle found is closer than the next shell can be. (A
// bounding-volume hierarchy searched depth first took twice as long
// measuring the builder's levels, 6.3 against 3.1 s of CPU on the 3M
// plant: most points lie within a cell or two of the other surface.)
class TriangleGrid {
 public:
  explicit TriangleGrid(const TriangleCorners& corners);  // keeps a reference: `corners` must outlive the grid

  // Distance from p to the nearest triangle (1e300 when there is none); one
  // query at a time (not thread-safe: it marks the triangles it tested). The
  // search stops as soon as a triangle within `enough` is found, returning
  // that triangle's distance: a caller after the largest distance over many
  // points passes the largest so far.
  double distance(const glm::dvec3& p, double enough = 0.0) const;

 private:
  glm::ivec3 cellOf(const glm::dvec3& p) const;
  std::size_t index(int x, int y, int z) const;

  const TriangleCorners& corners_;
  glm::dvec3 lo_{0.0};
  double cell_ = 1.0;
  int n_[3] = {1, 1, 1};
  std::vector<std::uint32_t> first_;  // cell c lists items_[first_[c] .. first_[c + 1])
  std::vector<std::uint32_t> items_;
  std::vector<glm::vec3> box_lo_, box_hi_;  // each triangle's box
  // The query that last tested each triangle: a triangle listed by several
  // cells is tested once a query.
  mutable std::vector<std::uint32_t> seen_;
  mutable std::uint32_t query_ = 0;
};

struct SampleCounts {
  bool vertices = true;            // every corner
  std::size_t by_area = 1024;      // points spread uniformly over the area
  std::size_t by_triangle = 1024;  // a point in each of this many triangles picked uniformly
};

// Points on the surface `corners` as `counts` says, from generator state `seed`.
std::vector<glm::dvec3> samplePoints(const TriangleCorners& corners, const SampleCounts& counts, std::uint64_t seed);

// The largest distance from `points` to the surface of `to`: one side of
// the sampled Hausdorff distance. A caller that needs only distances over
// `at_least` (the other side's, or what the result will be raised to
// anyway) passes it: the queries stop there, and `at_least` is returned
// when no point is further.
double largestDistance(const std::vector<glm::dvec3>& points, const TriangleGrid& to, double at_least = 0.0);

}  // namespace tessera
