// Small hierarchies built in memory for the selection tests, each checked by
// the dataset's own validateHierarchy() so that the tests only use trees a
// real dataset could hold.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dataset/dataset_format.h"

namespace tessera::selection::testing {

Box3 box(const glm::dvec3& min, const glm::dvec3& max);

// Gives `node` levels with these errors (metres, non-decreasing) and triangle
// counts; payload fields are filled with values that pass validation.
void setLevels(dataset::NodeRecord& node, const std::vector<float>& errors_m,
               const std::vector<std::uint32_t>& triangles);

// A full octree of `depth` subdivisions over `root` (depth 0: the root only),
// in breadth-first order, children in octant order (x slowest). `fill` gives
// each node its levels, visibility and cone; by default defaultLevels().
using FillFn = std::function<void(dataset::NodeRecord& node, bool leaf)>;
dataset::Hierarchy makeOctree(const Box3& root, int depth, const FillFn& fill = {});

// Leaves: errors {0, s/256, s/64}, 1000/250/60 triangles; inner nodes:
// errors {s/128, s/32}, 1000/250 triangles, s being the box's largest side.
// Errors are powers of two times s so that boundary cases are exact.
void defaultLevels(dataset::NodeRecord& node, bool leaf);

// A root with the given children boxes (all leaves), each with `fill`.
dataset::Hierarchy makeFlat(const Box3& root, const std::vector<Box3>& children, const FillFn& fill);

// Recomputes bounds and total_triangles and asserts validity (gtest fatal failure).
void finish(dataset::Hierarchy& h);

}  // namespace tessera::selection::testing
