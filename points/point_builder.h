// The point-cloud builder: a PointSource (a PLY point cloud or a generated
// set) -> a point dataset directory (docs/dataset_format.md), out of core,
// with a PCA cluster hierarchy of levels (seed 003) in an octree of nodes.
//
// Passes, each bounded by `memory_bytes`:
//  1. read: the source into one spill file of 40-byte records (f64
//     position, radius, scalar, oct16 normal, RGBA8), with the bounds.
//  2. partition: a cell whose points do not fit in memory is split by
//     octant into eight spill files, one pass each (iWalk's out-of-core
//     octree, 000 ch. 3); a cell that fits is loaded whole.
//  3. build, in memory per loaded cell: points without a radius get one from
//     their neighbours (0.75 x the distance to the 4th nearest of the 16
//     points around them in Morton order); the cell is cut into an octree
//     of leaves of at most `leaf_points`; each leaf's levels are its points
//     and PCA clusterings of them to a quarter each time; each inner node's
//     finest level is what its children gather (each its coarsest level
//     that keeps a 32nd of a leaf), clustered to `leaf_points` only where
//     there is more, and its chain goes on by quarters. A level's error is the largest extent of
//     its points: a bound on the distance from a splat to every input point
//     it stands for (pca_clusters.h), 0 for the input points.
//     Scattered data: every input point carries the same light, so its
//     weight (brightness per area) is (r_ref / r)^2, r_ref the input's
//     median radius; representatives keep the sum (seed 003 eq. 1).
//     A node's box holds every splat of its levels and subtree whole
//     (centre +- radius), so a tile that culls a node sees none of its discs.
//  4. the writer publishes the directory atomically; a failed or
//     interrupted build leaves nothing (no dataset, no spill files).
//
// Coincident points cannot be split by octants or by PCA: a cell at the
// depth cap keeps them as one leaf, clustered to 4 x leaf_points when there
// are more (the merged points are counted in the summary); a cell at the cap
// that does not fit in memory is reduced chunk by chunk first.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "input/point_source.h"

namespace tessera::points {

enum class SplatKind { kAuto, kSurface, kScattered };

struct PointBuildOptions {
  std::string output_dir;
  std::uint64_t memory_bytes = std::uint64_t{1} << 30;
  std::uint32_t leaf_points = 32768;
  SplatKind splats = SplatKind::kAuto;  // auto: the source's surfaceSamples()
  bool overwrite = false;
  int threads = 0;       // computing threads (0: one per hardware thread); the dataset is the same for every value
  bool compress = true;  // zstd over each payload
  int zstd_level = 3;
  // Must not exist: created and removed (default: beside the output).
  std::string spill_dir;
  const std::atomic<bool>* cancel = nullptr;
};

struct PointBuildSummary {
  std::string input;  // the source's description
  std::uint64_t points_read = 0;
  std::uint64_t points_stored = 0;  // in the leaves' finest levels
  std::uint64_t merged_at_cap = 0;  // input points merged into representatives at the depth cap
  std::uint64_t radii_estimated = 0;
  std::uint64_t non_finite_dropped = 0;
  std::uint64_t nodes = 0, leaves = 0, levels = 0;
  int depth = 0;
  std::uint64_t payload_bytes = 0;
  std::uint64_t spill_bytes_written = 0;
  std::uint64_t cells_in_memory = 0, disk_splits = 0;
  bool scattered = false;
  std::string scalar_name;
  int threads = 1;
  double read_seconds = 0.0, build_seconds = 0.0, seconds = 0.0;
};

using PointProgressFn = std::function<void(const char* phase, std::uint64_t done, std::uint64_t total)>;

// The whole build. Returns false with a reason naming the file or the
// point; then no dataset and no spill file remain.
bool buildPointDataset(PointSource& source, const PointBuildOptions& options, PointBuildSummary& summary,
                       const PointProgressFn& progress, std::string& error);

// Bytes of memory the build holds per point of a loaded cell (the sets, the
// sort keys, the clustering's arrays and levels): the budget over this is
// how many points a cell may hold to be built in memory.
constexpr std::uint64_t kBuildBytesPerPoint = 160;

}  // namespace tessera::points
