// A "massive isosurface-like" benchmark input of any size: the zero set of a
// warped gyroid bounded by a ball (a closed, porous, many-sheeted surface,
// like the mixing-layer isosurfaces of turbulence simulations), extracted by
// marching tetrahedra on a grid whose resolution is solved from the target,
// and streamed slab by slab.
#pragma once

#include <cstdint>
#include <memory>

#include "common/mesh.h"
#include "preprocess/triangle_source.h"

namespace tessera {

struct IsosurfaceOptions {
  std::uint64_t target_triangles = 2'000'000;  // 20k .. 1e9
  std::uint64_t seed = 1;
};

// What a source for `options` will do. Planning runs counting passes on
// small grids (at most 160^3 cells, about a second at most; a few ms at
// 20k triangles).
struct IsosurfacePlan {
  int cells = 0;                         // grid cells per axis over the box
  std::uint64_t triangles = 0;           // expected count, within 5% of the target
  bool exact = false;                    // `triangles` was counted on the final grid
  std::uint64_t working_bytes = 0;       // the source's peak working memory
};
IsosurfacePlan planIsosurface(const IsosurfaceOptions& options);

// World frame: metres; the surface lies inside the ball of radius 46 m about
// the origin, so always inside isosurfaceBounds() = [-50, 50]^3.
Box3 isosurfaceBounds();

// Deterministic: the same options give the same stream bit for bit on every
// platform (own PRNG, polynomial sine, no FMA contraction), whatever the
// batch sizes. Triangles come with unit per-corner normals from the field's
// gradient (pointing out of the solid, interpolated along the grid edges), counter-clockwise seen from outside;
// no colours. Memory: two grid slices of (cells + 1)^2 values and gradients
// (20 bytes each) and one grid row of triangles (plan().working_bytes),
// whatever the count: about 110 MB at 100 M triangles. Progress is in triangles (total: plan().triangles,
// raised to the true count at the end).
std::unique_ptr<TriangleSource> isosurfaceSource(const IsosurfaceOptions& options);

}  // namespace tessera
