// A "massive isosurface-like" benchmark input of any size: the zero set of a
// warped gyroid bounded by a ball (a closed, porous, many-sheeted surface,
// like the mixing-layer isosurfaces of turbulence simulations), extracted by
// marching tetrahedra on a grid whose resolution is solved from the target,
// and streamed slab by slab. The gyroid's period is a fixed number of grid
// cells (about 12-15, tuned in 8..24 to meet the target), so a larger target
// gives a finer sponge in the same ball rather than finer triangles on the
// same surface, and the cost per triangle (about 1.6 field values and as
// many cubes visited per triangle) does not grow with the target.
#pragma once

#include <cstdint>
#include <memory>

#include "common/mesh.h"
#include "input/triangle_source.h"

namespace tessera {

struct IsosurfaceOptions {
  std::uint64_t target_triangles = 2'000'000;  // 20k .. 1e9
  std::uint64_t seed = 1;
};

// What a source for `options` will do. Planning counts triangles on a 48^3
// grid, then up to three times on the final grid: every row of a grid of at
// most 127^3 cells (exact), or 4096 sampled rows of a larger one (within
// about 1%), until the count is within 1% of the target. So it costs at most
// 3 x 128^3 field values, or 3 x 4096 x 4 x (cells + 1): at 1 M triangles
// about as much as the generation, at 100 M about a tenth.
struct IsosurfacePlan {
  int cells = 0;                    // grid cells per axis over the box
  double period_m = 0.0;            // the gyroid's period
  std::uint64_t triangles = 0;      // expected count, within 2% of the target
  bool exact = false;               // `triangles` was counted on every row of the final grid
  std::uint64_t working_bytes = 0;  // the source's peak working memory
};
IsosurfacePlan planIsosurface(const IsosurfaceOptions& options);

// World frame: metres; the surface lies inside the ball of radius 46 m about
// the origin, so always inside isosurfaceBounds() = [-50, 50]^3.
Box3 isosurfaceBounds();

// Deterministic: the same options give the same stream bit for bit on every
// platform (own PRNG, polynomial sine, no FMA contraction, no libm in the
// plan), whatever the
// batch sizes. Triangles come with unit per-corner normals from the field's
// gradient (pointing out of the solid, interpolated along the grid edges), counter-clockwise seen from outside;
// no colours. Memory: two grid slices of (cells + 1)^2 values and gradients
// (20 bytes each) and one grid row of triangles (plan().working_bytes),
// whatever the count: about 12 MB at 100 M triangles. Progress is in triangles (total: plan().triangles,
// raised to the true count at the end).
std::unique_ptr<TriangleSource> isosurfaceSource(const IsosurfaceOptions& options);

}  // namespace tessera
