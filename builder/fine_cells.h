// The cell a centroid falls in `levels` octree levels below a region, as the
// builder's splits choose it: at each level the octant of the region's
// centre (octantOf: upper where c >= centre), then that octant's halves.
// The index holds the octants taken, the first level's most significant, so
// a subtree's cells are consecutive.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "common/mesh.h"

namespace tessera::builder {

// The definition: the splits' arithmetic, level by level. O(levels) dependent
// steps per axis.
std::uint32_t fineCellOf(const glm::dvec3& c, const Box3& region, int levels);

// The same index for many centroids of one region (the partition's passes
// over a cell on disk): per axis, the 2^levels - 1 centres the bisection
// would compute, in order. A coordinate's rank among them (how many are at
// or below it) is the run of halves the bisection takes, found by an
// arithmetic guess corrected against them; the three ranks interleave into
// the index. levels is 1 to 10.
class FineCellGrid {
 public:
  FineCellGrid(const Box3& region, int levels);
  std::uint32_t cellOf(const glm::dvec3& c) const;

 private:
  std::uint32_t last_;  // 2^levels - 1: the last rank
  std::array<std::vector<double>, 3> centres_;
  std::array<double, 3> min_{}, scale_{};
};

}  // namespace tessera::builder
