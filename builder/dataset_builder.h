// The out-of-core dataset builder (issue 3): triangles from a TriangleSource
// -> an octree of spill files on disk -> a dataset directory (DatasetWriter)
// with levels of detail in every leaf and hierarchical LODs in inner nodes.
//
// Threads: the calling thread reads the source and hands the dataset writer
// every node, level and coefficient in one fixed order (depth first), so the
// output does not depend on `threads`; `threads` workers split cells, build
// leaves (weld, simplify, encode) and inner nodes' HLOD; one more thread owns
// the headless GL context of the visibility coefficients.
//
// Memory is bounded by a fixed reserve (program, GL context, one leaf or
// HLOD gathering per worker: BuildOptions::memory_bytes) and, out of the
// rest, the read batch, the open spill writers' buffers, a disk split's
// counts per cell (at most a quarter of the loaded cells' share, used
// before any cell is loaded), the cells loaded whole (each at most a
// tenth, twice over for the in-memory split) and the results waiting for
// the writer or the GL thread (together about 45%); never by the input
// size. The only exception is a cluster that no split separates (depth
// cap), which is loaded whole as one leaf.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "input/triangle_source.h"

namespace tessera::builder {

// kMeshopt: quadric edge collapse (meshopt_simplify, cuts locked: lod_simplifier.h);
// kCluster: vertex clustering on grids over the node box (iWalk ch. 3.3,
// vertex_clustering.h); kNone: leaves hold level 0 only.
enum class LodMethod { kMeshopt, kCluster, kNone };

struct BuildOptions {
  std::string output_dir;
  // Spill files go to `<output_dir>.spill-<pid>` (same file system as the
  // output) unless set; the directory is removed in every outcome.
  std::string spill_dir;  // must not exist: it is created and removed
  // Peak resident memory the build stays under. A fixed part is reserved
  // first (about 24 MiB for the program, 88 MiB for the GL context of the
  // visibility coefficients, 72 MiB per worker thread for its leaf or HLOD
  // gathering); less than that plus 48 MiB is refused (2 workers with
  // coefficients: 304 MiB; 1 worker: 232 MiB; 2 without: 216 MiB).
  std::uint64_t memory_bytes = 2ull << 30;
  // At or above 0: the input's normals were computed by the crease rule at
  // this angle, and every coarse level gets its own (level_normals.h);
  // below 0, levels keep the normals of the vertices they keep.
  double level_normals_crease_deg = -1.0;
  std::uint64_t max_triangles_per_leaf = 32768;
  // Triangles read from the source or a spill file at once; 0: derived from
  // memory_bytes.
  std::uint64_t batch_triangles = 0;
  // Triangles per spill file of the read (the disk splits work on these in
  // parallel); 0: a read batch, a leaf or 2^16, whichever is more, so that
  // the writer threads, a batch each, write different files (ext4
  // serializes buffered writes into one file on its inode lock: the 50M
  // plant's read took 4.7-5.1 s with files of 2^20 triangles, 4.1 s like
  // this), and a small budget's small batches still make few files.
  std::uint64_t segment_triangles = 0;
  int max_cell_depth = 24;  // octree subdivisions before a cluster is kept as it is
  LodMethod lod = LodMethod::kMeshopt;
  bool overwrite = false;
  bool compress = true;
  int normal_bits = 8;  // octahedral normals: 8 or 16 bits per component
  // Visibility coefficients and normal cones of the leaves
  // (visibility_coefficients.h); off: coefficients 255, cones -1.
  bool visibility = true;
  // Worker threads; 0: std::thread::hardware_concurrency(). The dataset is
  // byte-identical for every value.
  int threads = 0;
  // When set, the build stops soon after *cancel turns true (a signal
  // handler may set it: the flag is only read) and fails with
  // kInterrupted, leaving nothing behind as any failure does.
  const std::atomic<bool>* cancel = nullptr;
};

// The error of a build stopped through BuildOptions::cancel.
inline constexpr const char* kInterrupted = "interrupted";

struct BuildSummary {
  std::string input;                   // the source's description
  std::uint64_t triangles_in = 0;      // read from the source
  std::uint64_t triangles_finest = 0;  // level 0 of the leaves (no clipping, no replication: = triangles_in)
  std::uint64_t triangles_stored = 0;  // all levels of all nodes
  std::uint64_t nodes = 0, leaves = 0;
  int max_depth = 0;                 // tree depth of the deepest node
  std::uint64_t depth_cap_hits = 0;  // leaves kept whole because no split separated them
  std::uint64_t largest_leaf = 0;    // triangles
  std::uint64_t spill_bytes_written = 0;
  std::uint64_t dataset_bytes = 0;  // every file of the published directory
  double seconds = 0;
  std::uint64_t visibility_leaves = 0;  // leaves with measured coefficients
  double visibility_seconds = 0;        // CPU seconds of the GL thread measuring them (context included; not
                                        // llvmpipe's own rasterizer threads)
  std::string visibility_note;          // why coefficients are 255, when they are
  std::string read_report;              // the source's dropped primitives
  std::string normals_note;             // where the normals came from (TriangleSource::normalsNote)
  std::string memory_note;              // fewer worker threads than asked for, to fit the budget
  int threads = 0;                      // workers used
  // Where the time went: wall seconds of the read phase and of the
  // out-of-core splits, and CPU seconds summed over all threads of the rest.
  double read_seconds = 0, split_seconds = 0;
  double partition_cpu_seconds = 0;        // cells loaded and split in memory
  double leaf_cpu_seconds = 0;             // leaves: decode, weld, LOD chain
  double hlod_cpu_seconds = 0;             // inner nodes: gather, simplify, chain
  double level_error_cpu_seconds = 0;      // measuring the levels' errors (within leaves and HLOD)
  double encode_cpu_seconds = 0;           // payload encoding of every level
  std::uint64_t visibility_triangles = 0;  // drawn per direction for the coefficients
  // `tessera-build add` only (appendToDataset):
  bool appended = false;
  std::uint64_t triangles_existing = 0;  // level 0 of the dataset before the add
  std::uint64_t nodes_copied = 0;        // untouched nodes, payloads copied byte for byte
  std::uint64_t leaves_merged = 0;       // old leaves whose triangles were re-read and rebuilt with new ones
  std::uint64_t subtrees_rebuilt = 0;    // shrunk inner cells new data fell outside of, rebuilt whole
  int root_growth = 0;                   // times the root cell doubled towards the new data
};

// Phase "read" (done/total in the source's progress unit, total may be 0),
// then "build" (triangles placed in leaves / triangles read).
using ProgressFn = std::function<void(const char* phase, std::uint64_t done, std::uint64_t total)>;

// Builds the dataset. On failure returns false with `error` naming what and
// where, and leaves neither a dataset nor spill files behind. An InputError
// from the source is caught and reported the same way.
bool buildDataset(TriangleSource& source, const BuildOptions& options, BuildSummary& summary, std::string& error,
                  const ProgressFn& progress = {});

// Grows the dataset at `dir` with the triangles of `source` (iWalk's section
// insertion, 000 ch. 3.1): the root cell doubles towards new data outside it;
// new triangles are routed down the existing octree by centroid; only the
// leaves they reach are re-read (their finest level, decoded) and rebuilt
// with them, inner nodes on their paths get new coarse levels, and every
// other node is copied with its payload bytes unchanged. The build
// parameters come from the dataset's cells.tsc; of `options` only
// memory_bytes, batch_triangles, spill_dir and cancel are used. The dataset is
// replaced atomically; on failure it is left as it was.
bool appendToDataset(const std::string& dir, TriangleSource& source, const BuildOptions& options, BuildSummary& summary,
                     std::string& error, const ProgressFn& progress = {});

}  // namespace tessera::builder
