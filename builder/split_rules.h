// The octree split rules of the partition (iWalk, 000 ch. 3.1), the same on
// disk and in memory: a triangle goes whole to the octant of its centroid, and
// a cell whose centroids share one octant shrinks to it. Cost: O(1) a record.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/mesh.h"

namespace tessera::builder {

// What the split rules need of a cell, on disk or in memory.
struct CellStats {
  std::uint64_t count = 0;
  Box3 loose;      // union of its triangles' boxes: the node box
  Box3 centroids;  // box of its triangles' centroids: what a split can separate
  void add(const glm::dvec3& c, const Box3& b) {
    loose.extend(b);
    centroids.extend(c);
    ++count;
  }
  void addCentroid(const glm::dvec3& c) {  // the loose box is filled in later
    centroids.extend(c);
    ++count;
  }
  void add(const CellStats& o) {
    if (o.count == 0) return;
    loose.extend(o.loose);
    centroids.extend(o.centroids);
    count += o.count;
  }
};

// A cell on disk: its triangles are the records of `segments` (spill
// files, spill_file.h), in order.
struct Cell {
  std::vector<std::string> segments;
  CellStats stats;
  Box3 region;  // the octree cell; splits are at its centre
  int cell_depth = 0;
};

// The octant (x + 2y + 4z, upper halves from `mid` on) of a point.
inline int octantOf(const glm::dvec3& p, const glm::dvec3& mid) {
  return (p.x >= mid.x ? 1 : 0) | (p.y >= mid.y ? 2 : 0) | (p.z >= mid.z ? 4 : 0);
}

// One octant of `region`, split at its centre.
Box3 octantRegion(const Box3& region, int octant);
// One octant of `region` split at `mid`, a point inside it (the split of a
// root grown by `add`, cell_cubes.h).
Box3 octantRegion(const Box3& region, const glm::dvec3& mid, int octant);

// Shrinks the cell's region to the octant holding every centroid while that
// holds; true when the cell must stay a leaf (`max_cell_depth` reached).
// Each step appends its octant to `path` (x 8 + octant) when given.
// Arithmetic only, no I/O.
bool shrinkRegion(const CellStats& stats, int max_cell_depth, Box3& region, int& cell_depth,
                  std::uint64_t* path = nullptr);

// Whether every point of `points` lies in `region` (its faces included).
bool containsPoints(const Box3& region, const Box3& points);

}  // namespace tessera::builder
