// The octree split rules (split_rules.h; iWalk, 000 ch. 3.1): octant regions,
// the shrink steps down to the depth cap, containment of centroids.
// Cost: O(1) a call, a shrink O(max_cell_depth).
#include "builder/split_rules.h"

namespace tessera::builder {

Box3 octantRegion(const Box3& region, int octant) { return octantRegion(region, region.center(), octant); }

Box3 octantRegion(const Box3& region, const glm::dvec3& mid, int octant) {
  Box3 r;
  for (int a = 0; a < 3; ++a) {
    const bool upper = (octant >> a) & 1;
    r.min[a] = upper ? mid[a] : region.min[a];
    r.max[a] = upper ? region.max[a] : mid[a];
  }
  return r;
}

bool shrinkRegion(const CellStats& stats, int max_cell_depth, Box3& region, int& cell_depth, std::uint64_t* path) {
  // A cluster no split separates ends at the cap.
  for (;;) {
    if (cell_depth >= max_cell_depth) return true;
    const glm::dvec3 mid = region.center();
    const int lo = octantOf(stats.centroids.min, mid), hi = octantOf(stats.centroids.max, mid);
    if (lo != hi) return false;
    region = octantRegion(region, lo);
    ++cell_depth;
    if (path) *path = *path << 3 | static_cast<std::uint64_t>(lo);
  }
}

bool containsPoints(const Box3& region, const Box3& points) {
  for (int a = 0; a < 3; ++a) {
    if (points.min[a] < region.min[a] || points.max[a] > region.max[a]) return false;
  }
  return true;
}

}  // namespace tessera::builder
