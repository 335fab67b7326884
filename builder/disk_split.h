// The out-of-core split (iWalk, 000 ch. 3.1): a cell too large to load is
// split on disk by the split rules, several octree levels a pass, until its
// cells fit the load limit. Cost: two reads and one write of its records a split.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "builder/build_plan.h"
#include "builder/dataset_builder.h"
#include "builder/spill_file.h"
#include "builder/split_rules.h"
#include "builder/task_pool.h"
#include "builder/tree_node.h"

namespace tessera::builder {

// Cells small enough to load whole, each with the node it becomes, in
// depth-first order.
using Frontier = std::vector<std::pair<Cell, TreeNode*>>;

// Threads: one caller at a time, not a worker of `pool`: the passes run on
// the pool's workers (TaskPool::runAll) and return when they are done.
// Every reference given to the constructor must outlive the splitter; new
// files are named by `new_spill_path` (from any worker), and the bytes they
// take are added to `spill_bytes_written` on the calling thread. A split
// removes the cell's spill files; on failure (error set; kInterrupted when
// options.cancel turned true) some may be left for the spill directory's
// removal.
class DiskSplitter {
 public:
  DiskSplitter(const BuildOptions& options, const SpillLayout& layout, const BuildPlan& plan, TaskPool& pool,
               std::function<std::string()> new_spill_path, std::uint64_t& spill_bytes_written)
      : options_(options),
        layout_(layout),
        plan_(plan),
        pool_(pool),
        new_spill_path_(std::move(new_spill_path)),
        spill_bytes_written_(spill_bytes_written) {}

  // Splits `cell` on disk while it is too large to load, making the nodes
  // under `node` (whose box is set to the cell's); appends the cells to
  // load to `frontier`, in depth-first order.
  bool split(Cell& cell, TreeNode& node, Frontier& frontier, std::string& error);
  // One level: the cell's records into its 8 octants' cells, split at `mid`
  // (a point of its region: its centre, or where a grown root is split), each
  // octant's region and cell depth set; no segments where it has no records.
  bool splitOctants(const Cell& cell, const glm::dvec3& mid, std::array<Cell, 8>& children, std::string& error);

 private:
  struct PlannedCell;
  struct RoutedFiles;
  static constexpr std::uint32_t kNoPlannedCell = 0xffffffffu;

  // Small enough to be loaded whole and split in memory.
  bool loadable(const CellStats& stats) const {
    return stats.count <= options_.max_triangles_per_leaf ||
           stats.count * layout_.recordBytes() <= plan_.load_limit_bytes;
  }
  // The tasks of a pass over a cell's spill files: one per worker, each
  // taking a run of consecutive segments.
  std::size_t segmentGroups(const Cell& cell) const {
    return std::min<std::size_t>(static_cast<std::size_t>(plan_.threads), cell.segments.size());
  }
  // split()'s split of a cell too large to load (its region shrunk):
  // several octree levels in one pass over its records (distribute).
  bool splitLevels(Cell& cell, TreeNode& node, Frontier& frontier, std::string& error);
  void plan(const std::vector<CellStats>& fine, int levels, const Box3& region, int cell_depth, int rel,
            std::uint64_t prefix, TreeNode* node, std::vector<PlannedCell>& planned) const;
  bool countFineCells(const Cell& cell, int levels, std::vector<CellStats>& fine, std::string& error);
  bool distribute(const Cell& cell, int levels, const std::vector<std::uint32_t>& planned_of_fine,
                  std::vector<PlannedCell>& planned, std::string& error);
  template <class Route>
  bool routeRecords(const Cell& cell, std::size_t tasks, std::size_t outputs, std::size_t buffer_bytes, Route&& route,
                    std::vector<RoutedFiles>& files, std::string& error);

  const BuildOptions& options_;
  const SpillLayout& layout_;
  const BuildPlan& plan_;
  TaskPool& pool_;
  std::function<std::string()> new_spill_path_;
  std::uint64_t& spill_bytes_written_;
};

}  // namespace tessera::builder
