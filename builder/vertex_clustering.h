// Levels of detail by vertex clustering (iWalk, 000 ch. 3.3, after Rossignac
// and Borrel): a grid of cubic cells over the node box, one representative per
// occupied cell at the average of its vertices weighted by the largest area
// of their incident faces, triangles whose corners share a cell dropped.
// Every call is O(n) in the vertices and triangles it reads. Pure functions,
// any thread.
#pragma once

#include <cstddef>
#include <vector>

#include "builder/lod_simplifier.h"
#include "common/mesh.h"

namespace tessera::builder {

// Clustering carries, per vertex, an upper bound in metres of the distance
// from any finest-level vertex it stands for to its position: a level's error
// (their maximum) never decreases along a chain and is at least that of
// every input it merges.

// One clustering step of `in` (with `in_error_m`, one bound per vertex) on
// the grid of `cell_m`-metre cubes anchored at `box.min` (at least 2^-21 of
// the box's largest extent: the resolution of the cell keys); vertices outside
// `box` by rounding go to the border cells. `out` is compact (vertices in
// first-use order, triangles in input order), `out_error_m` its bounds.
// Returns the largest of them, metres.
float clusterOnce(const Mesh& in, const std::vector<float>& in_error_m, const Box3& box, double cell_m, Mesh& out,
                  std::vector<float>& out_error_m);

// A step towards about `target_triangles`: the first grid is `cell_m` when it
// is > 0, else one estimated from the surface area; up to three more grids,
// each scaled by the miss, while the result is outside [target/2, 1.5 target].
// The closest result (in the ratio of counts) is kept and `cell_m` returns
// its grid.
float clusterTowards(const Mesh& in, const std::vector<float>& in_error_m, const Box3& box,
                     std::size_t target_triangles, double& cell_m, Mesh& out, std::vector<float>& out_error_m);

// Appends to `levels` (not empty; `last_error_m` holds the vertex bounds of
// levels.back()) the coarser levels, each about options.ratio of the
// previous, the grid doubling from one to the next (nested cells); stops like
// buildLodChain. Level errors are the largest vertex bounds.
void buildClusterChain(std::vector<LodLevel>& levels, std::vector<float> last_error_m, const Box3& box,
                       const LodChainOptions& options);

// The levels of an inner node (HLOD, 001 sec. 4.1): the children's coarsest
// levels put together (each vertex starting with its child's error, so the
// result's error is at least every child's), clustered over the node's `box`
// to about `target_triangles`, then the chain of buildClusterChain. When the
// children together have no more than the target, the first level is their
// union as it is.
std::vector<LodLevel> clusterGathered(const std::vector<const LodLevel*>& children, const Box3& box,
                                      std::size_t target_triangles, const LodChainOptions& options);

}  // namespace tessera::builder
