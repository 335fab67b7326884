// Levels of detail of one octree node with meshoptimizer 0.18: welding a
// triangle soup, one simplification step on compact buffers (0.18 clears
// arrays sized by the whole vertex count on every call), and the chain of
// coarser levels, each about a quarter of the previous, with errors in
// object-space metres that never decrease. Pure functions, any thread.
#pragma once

#include <cstddef>
#include <vector>

#include "common/mesh.h"

namespace tessera::builder {

struct LodLevel {
  Mesh mesh;            // compact: every vertex is referenced
  float error_m = 0.f;  // geometric error against the finest input, metres
};

// Hands meshoptimizer an allocator that keeps, per thread, the scratch
// blocks of its last calls (at most `bytes_per_thread`, 0: none) for the
// next ones. meshopt 0.18 allocates a dozen arrays sized by the vertex and
// index counts on every call; with buffers over 1 MiB mapped and unmapped
// (buildDataset's mallopt) each call paid a page fault per 4 KiB of them,
// about half the time of HLOD. What a thread keeps is resident between its
// calls, so the caller gives it room in its memory budget. The allocator is
// installed by the first call, which must come before any thread uses
// meshopt; later calls only change the limit (the process-wide last one
// holds), and a thread's blocks are freed when it ends.
void useMeshoptScratchCache(std::size_t bytes_per_thread);

// Merges corners that agree bit for bit in position, normal and colour;
// keeps triangle order. `soup` is replaced by the indexed mesh.
void weldVertices(Mesh& soup);

// Drops unreferenced vertices (keeps first-use order).
void compactVertices(Mesh& mesh);

enum class SimplifyMode {
  kLockBorder,  // meshopt_simplify with meshopt_SimplifyLockBorder: neighbours' seams stay shared
  kFree,        // meshopt_simplify, borders may move
  kSloppy,      // meshopt_simplifySloppy: any topology, reaches the target
};

// The triangles of `indices` without repeats and without those that use a
// vertex twice, each rotated to start at its smallest index (winding kept),
// sorted. A simplifier's input: the finest level keeps every input triangle,
// but a million copies of one triangle (coincident input) would stall
// meshoptimizer's edge collapse, and copies add nothing to a coarser level.
std::vector<std::uint32_t> distinctTriangles(const std::vector<std::uint32_t>& indices);

// One step towards `target_triangles` from distinctTriangles() of `in`, at
// most `max_relative_error` of the mesh's extent (1: the triangle target
// alone decides). `out` is compact and must not be `in`. Returns the error
// in metres that meshopt reports (relative error x meshopt_simplifyScale).
// Positions are handed to meshopt as floats relative to the mesh's box
// centre, so a model far from the origin keeps its precision.
float simplifyOnce(const Mesh& in, std::size_t target_triangles, SimplifyMode mode, Mesh& out,
                   float max_relative_error = 1.0f);

struct LodChainOptions {
  std::size_t max_levels = 8;      // including the first
  std::size_t min_triangles = 64;  // no coarser level below this
  double ratio = 0.25;             // each level about this fraction of the previous
  double min_progress = 0.75;      // stop when a step keeps more than this fraction
};

// levels[0] must be set (its mesh and error). Appends coarser levels made
// with kLockBorder, leaves' and inner nodes' alike (a border vertex is the
// finest one on both sides of a seam, at any level), each error =
// previous error + this step's error. Level l
// may cost at most 2^(l-1)/128 of the mesh's extent: meshoptimizer reaches a
// triangle target at any error it must (a pipe or box collapsed whole), and
// a level that is off by half its node is never drawn; the chain stops where
// the cap holds the step under min_progress.
void buildLodChain(std::vector<LodLevel>& levels, const LodChainOptions& options);

// Coarse version of a subtree (HLOD, 001 sec. 4.1): the given levels of the
// children merged and welded, simplified to about `target_triangles` under
// an error cap that starts at twice the children's error (or 1/128 of the
// extent) and grows eightfold until a result is within twice the target.
// First with kLockBorder: the gathering's outer border is the children's,
// which kept their finest border vertices, so the node meets its neighbours
// at any level without cracks. Where the borders stop that (the first cap's
// result, carried on without a cap, stays over twice the target: a node of
// many small open parts), kFree in the same way, borders free; kSloppy
// without a cap is the last resort, taken already after the first cap when
// kFree without a cap stays over twice the target too. The gathering is
// prepared for meshopt once for all these calls. Error = max(the children's
// errors) + this step's error.
LodLevel simplifyGathered(const std::vector<const LodLevel*>& children, std::size_t target_triangles);

}  // namespace tessera::builder
