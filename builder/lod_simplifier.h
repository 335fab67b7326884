// Levels of detail of one octree node with meshoptimizer 0.18: welding a
// triangle soup, one simplification step on compact buffers (0.18 clears
// arrays sized by the whole vertex count on every call), and the chain of
// coarser levels that keep the node's cuts, each at about twice the
// previous error, with errors in object-space metres that never decrease.
// Pure functions, any thread.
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
  // meshopt_simplify with the vertices locked where the node's cell may cut
  // the surface (an open border near the cell's outside, where a triangle
  // of a neighbouring cell may share the edge), so neighbours' seams stay
  // shared; open borders inside the cell (a pipe's open end) move like any
  // other vertex, which meshopt_SimplifyLockBorder would keep (the plant's
  // leaves stopped at a third of their triangles so). Needs the cell.
  kLockCuts,
  kFree,    // meshopt_simplify, borders may move
  kSloppy,  // meshopt_simplifySloppy: any topology, reaches the target
};

// The triangles of `indices` without repeats and without those that use a
// vertex twice, each rotated to start at its smallest index (winding kept),
// sorted. A simplifier's input: the finest level keeps every input triangle,
// but a million copies of one triangle (coincident input) would stall
// meshoptimizer's edge collapse, and copies add nothing to a coarser level.
std::vector<std::uint32_t> distinctTriangles(const std::vector<std::uint32_t>& indices);

// For each vertex of `mesh`, the first vertex at its position (bit for bit):
// wedges of one position (normals or colours of their own) share it.
std::vector<std::uint32_t> firstAtPosition(const Mesh& mesh);

struct LodChainOptions {
  std::size_t max_levels = 8;      // including the first
  std::size_t min_triangles = 64;  // no coarser level below this
  double ratio = 0.25;             // each level about this fraction of the previous
  double min_progress = 0.75;      // stop when a step keeps more than this fraction
};

// The options buildLodChain is made for: each level about half the
// previous, kept when it drops at least a fifth.
LodChainOptions edgeCollapseChain();

// levels[0] must be set (its mesh and error). Appends coarser levels made
// with kLockCuts against the node's cell `region`, leaves' and inner nodes'
// alike (a vertex on a cut is the finest one on both sides of the seam, at
// any level), each error = previous error + this step's error (which the
// builder replaces by the measured one, level_errors.h). A step may move
// the surface by at most its cap, and the caps double from 1/512 of the
// mesh's extent, one step each: a step that keeps more than min_progress of
// the level it starts from is not kept, and the next cap is tried from that
// level. So the levels come at errors about twice apart, each as small as
// the cap allows. The chain ends at max_levels, at a target under
// min_triangles, or when the cap reaches the whole extent.
//
// Tried before: quarters under caps of 1/128 went from a leaf's finest
// straight to a level off by 0.1-0.3 m (on the 20M plant's orbit at 1 px
// most leaves were drawn at level 0); halves without a cap, and passing
// over the caps under the error at which meshopt first reaches min_progress
// (one call towards that count: a tenth fewer bytes), both left holes over
// 5 px at 4 px in the seam test's isosurface.
void buildLodChain(std::vector<LodLevel>& levels, const LodChainOptions& options, const Box3& region);

// Coarse version of a subtree (HLOD, 001 sec. 4.1): the given levels of the
// children merged and welded, simplified to about `target_triangles` under
// an error cap that starts at twice the children's error (or 1/128 of the
// extent) and grows eightfold until a result is within twice the target.
// First with kLockCuts against the node's cell `region`: the gathering's
// cuts are the children's, which kept their finest vertices there, so the
// node meets its neighbours at any level without cracks. Where the locks
// stop that (the first cap's result, carried on without a cap, stays over
// twice the target), kFree in the same way, borders free; kSloppy
// without a cap is the last resort, taken already after the first cap when
// kFree without a cap stays over twice the target too. The gathering is
// prepared for meshopt once for all these calls. Error = max(the children's
// errors) + this step's error.
LodLevel simplifyGathered(const std::vector<const LodLevel*>& children, std::size_t target_triangles,
                          const Box3& region);

}  // namespace tessera::builder
