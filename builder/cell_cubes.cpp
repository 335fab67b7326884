// The cells.tsc cubes of new nodes (cell_cubes.h): directed rounding of a sum
// by its exact error (Knuth's TwoSum, TAOCP vol. 2, 4.2.2), a cube fitted into
// its parent, the cube a growing root puts above the old one. Cost: O(1).
#include "builder/cell_cubes.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tessera::builder {
namespace {

// (a + b) - fl(a + b), exactly (TwoSum; round to nearest, no overflow).
double sumError(double a, double b, double s) {
  const double b_virtual = s - a;
  const double a_virtual = s - b_virtual;
  return (a - a_virtual) + (b - b_virtual);
}

}  // namespace

double sumUp(double a, double b) {
  const double s = a + b;
  return sumError(a, b, s) > 0.0 ? std::nextafter(s, std::numeric_limits<double>::infinity()) : s;
}

double sumDown(double a, double b) {
  const double s = a + b;
  return sumError(a, b, s) < 0.0 ? std::nextafter(s, -std::numeric_limits<double>::infinity()) : s;
}

dataset::OctreeCell fittedCell(dataset::OctreeCell cell, const dataset::OctreeCell& parent) {
  cell.size_m = std::min(cell.size_m, parent.size_m);
  const Box3 p = parent.region();
  for (int a = 0; a < 3; ++a) {
    cell.min[a] = std::max(cell.min[a], p.min[a]);
    // min + size <= p.max exactly, so the rounded sum is not above p.max
    // either; at p.min it holds because size <= parent.size_m.
    if (cell.min[a] + cell.size_m > p.max[a]) cell.min[a] = std::max(p.min[a], sumDown(p.max[a], -cell.size_m));
  }
  return cell;
}

dataset::OctreeCell grownCell(const dataset::OctreeCell& inner, int octant) {
  dataset::OctreeCell c;
  c.size_m = 2.0 * inner.size_m;
  for (int a = 0; a < 3; ++a) {
    // min >= inner.min - size exactly, so min + 2 size >= inner.min + size and
    // the rounded sums keep that order; min <= inner.min as inner.min is a double.
    c.min[a] = ((octant >> a) & 1) ? sumUp(inner.min[a], -inner.size_m) : inner.min[a];
  }
  return c;
}

glm::dvec3 grownSplitPoint(const dataset::OctreeCell& inner, int octant) {
  const Box3 r = inner.region();
  glm::dvec3 p;
  for (int a = 0; a < 3; ++a) p[a] = ((octant >> a) & 1) ? r.min[a] : r.max[a];
  return p;
}

}  // namespace tessera::builder
