// cells.tsc: what `tessera-build add` needs to grow a dataset later and that
// no server reads (so it stays out of hierarchy.tsh, which every server keeps
// in memory): the build parameters, and for every node the octree cell that
// routed triangles into it. Byte layout in docs/dataset_format.md; the file
// is optional (a dataset without it can be drawn, not grown).
//
// A cell is an axis-aligned cube. The root's is the cube around the first
// section's data; a child's is an octant of its parent's, halved again for
// every shrink step (the builder shrinks a cell to the one octant that holds
// all its triangles' centroids), to within a rounding step: the builder
// moves a written cube down just enough to lie inside its parent's, as the
// reader checks exactly (builder/cell_cubes.h). A triangle belongs to the
// cell that holds its centroid; the node box (hierarchy.tsh) is the looser
// union of its triangles' boxes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "dataset/dataset_format.h"

namespace tessera::dataset {

constexpr std::uint32_t kCellsMagic = 0x43445354u;  // bytes "TSDC"
constexpr std::uint16_t kCellsVersion = 1;
constexpr std::size_t kCellsHeaderBytes = 32;
constexpr std::size_t kCellRecordBytes = 40;
constexpr const char* kCellsFileName = "cells.tsc";
// The deepest subdivision a build may ask for (--max-cell-depth).
constexpr int kMaxCellDepth = 200;

// Build parameters a later `add` must reuse so the grown dataset is built
// like the first one.
struct CellBuildParameters {
  std::uint32_t max_triangles_per_leaf = 32768;
  std::uint8_t max_cell_depth = 24;
  bool lod_meshopt = true;   // else levels: none (leaves hold level 0 only)
  bool lod_cluster = false;  // levels by vertex clustering (then lod_meshopt is false)
  bool visibility = true;    // coefficients and cones measured
  bool compress = true;      // zstd allowed on payloads
  std::uint8_t normal_bits = 8;
};

struct OctreeCell {
  glm::dvec3 min{0.0};          // metres, world
  double size_m = 0.0;          // edge of the cube, > 0
  std::uint8_t cell_depth = 0;  // subdivisions from the root cell (shrink steps included)

  Box3 region() const { return {min, min + glm::dvec3(size_m)}; }
};

struct OctreeCells {
  CellBuildParameters parameters;
  std::vector<OctreeCell> cells;  // one per node, in hierarchy file order
};

std::vector<std::uint8_t> encodeOctreeCells(const OctreeCells& cells);

// Validates untrusted bytes: size, magic, version, trailer XXH64, one cell
// per node of `h`, finite cubes, each child's cell inside its parent's, cell
// depths growing down the tree. Messages read `<name>: byte <offset>: <reason>`.
bool decodeOctreeCells(const std::uint8_t* data, std::size_t size, const std::string& name, const Hierarchy& h,
                       OctreeCells& out, std::string& error);

// Reads `dir`/cells.tsc for the hierarchy `h` of that dataset.
bool readOctreeCells(const std::string& dir, const Hierarchy& h, OctreeCells& out, std::string& error);

}  // namespace tessera::dataset
