// The cubes cells.tsc stores (octree_cells.h) for the nodes a build or an
// add writes, made so that each lies inside its parent's as the reader checks
// it: min + size in doubles, compared exactly. Arithmetic only, O(1) a cell.
#pragma once

#include "common/mesh.h"
#include "dataset/octree_cells.h"

namespace tessera::builder {

// `a + b` rounded towards +infinity / -infinity (the nearest double moved by
// one step where it lies on the wrong side of the exact sum).
double sumUp(double a, double b);
double sumDown(double a, double b);

// `cell` (its size at most its parent's) with its min moved down, on each axis
// where it sticks out of `parent` (as rounding of the octant midpoints can
// make a cube taken from a region do), just far enough to lie inside;
// returned as it is everywhere else. Its depth is kept.
dataset::OctreeCell fittedCell(dataset::OctreeCell cell, const dataset::OctreeCell& parent);

// The cube of twice `inner`'s size that holds `inner` as its octant `octant`
// (x + 2y + 4z; upper halves where the bit is set), exactly: the new min is
// rounded up where it is inner's min less its size, so that the new max,
// rounded as the reader rounds it, is not below inner's. Depth 0 (the caller
// numbers the cells it stacks).
dataset::OctreeCell grownCell(const dataset::OctreeCell& inner, int octant);

// Where grownCell(inner, octant) is split so that one octant holds exactly
// the points of inner's region: inner's min on the axes where it is the upper
// half, inner's max elsewhere (upper where a coordinate is at or above it, as
// octantOf).
glm::dvec3 grownSplitPoint(const dataset::OctreeCell& inner, int octant);

}  // namespace tessera::builder
