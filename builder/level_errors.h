// The measured error of each level of detail: how far the level is from
// the surface it stands for, as the sampled two-sided Hausdorff distance
// (common/surface_distance.h). For a leaf, from its level 0; for an inner
// node, from the children's levels it was simplified from, plus the largest
// error of those (a union of surfaces each within e of its own finest is
// within e of the union's finest, and distances add along the way). Both
// sides count: a level that drops a whole pipe is as far from the finest as
// the pipe is from the nearest surface the level kept, which the
// simplifier's own error (how far the kept vertices moved from the planes
// of the triangles they replace) does not see. Errors never decrease along
// a chain.
//
// A sampled maximum is an estimate from below, not a guaranteed bound. The
// finer side is sampled by area, by triangle and at a few vertices of every
// connected part (a small part that a level drops gets samples however
// little area it has); the level's side by area, by triangle and at its
// vertices. Against a sampling about ten times as dense (dataset/
// level_deviation.h), the stored errors are 0.9-1.0 of it at the median.
// What the selection relies on as a bound holds by construction: errors
// that grow with the level index, and a parent's coarsest at least its
// children's (hlod.cpp). Cost: a grid over each surface and a few thousand
// nearest-triangle queries a level.
#pragma once

#include <cstdint>
#include <vector>

#include "builder/lod_simplifier.h"

namespace tessera::builder {

// Sets levels[first..].error_m to `base_error_m` plus the level's measured
// deviation from `finest` (the surface they were made from), raised where
// needed so that errors never decrease (levels[first - 1] included). `seed`
// keeps the sampling deterministic per node.
void measureLevelErrors(std::vector<LodLevel>& levels, std::size_t first, const std::vector<const Mesh*>& finest,
                        float base_error_m, std::uint64_t seed);

// A sampling seed from the bits of a box's corners.
std::uint64_t boxSeed(const Box3& box);

}  // namespace tessera::builder
