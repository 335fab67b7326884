// One build or add of a dataset (dataset_builder.h): the state its stages
// share, and the stages as members grouped by the file that defines them;
// each of those files says what its stage costs and which paper it follows.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "builder/build_plan.h"
#include "builder/dataset_builder.h"
#include "builder/disk_split.h"
#include "builder/lod_simplifier.h"
#include "builder/memory_split.h"
#include "builder/spill_file.h"
#include "builder/split_rules.h"
#include "builder/task_pool.h"
#include "builder/tree_node.h"
#include "builder/visibility_coefficients.h"
#include "dataset/dataset_reader.h"
#include "dataset/dataset_writer.h"
#include "dataset/octree_cells.h"

namespace tessera::builder {

// Threads: the calling thread runs run() or runAppend(): it reads the
// source, splits on disk and hands every node to the writer; the pool's
// workers load and split cells, build leaves and inner nodes; the GL thread
// measures coefficients. Everything shared between them is under mutex_.
class Builder {
 public:
  Builder(const BuildOptions& options, BuildSummary& summary, const ProgressFn& progress)
      : options_(options),
        summary_(summary),
        progress_(progress),
        chain_(options.lod == LodMethod::kMeshopt ? edgeCollapseChain() : LodChainOptions{}) {}
  ~Builder();

  // The whole build of options_.output_dir from `source` (dataset_builder.cpp).
  bool run(TriangleSource& source, std::string& error);
  // `tessera-build add` (append.cpp): options_ already hold the dataset's parameters.
  bool runAppend(const std::string& dir, TriangleSource& source, std::string& error);

 private:
  using NodeId = dataset::NodeId;

  // ---- the calling thread's part (dataset_builder.cpp) ----
  // Builds the subtree of one cell (its spill segments, octree region and
  // cell depth) and hands it to the writer under `parent` (kNoNode: the
  // root), whose cell in cells.tsc is `parent_cell` (null for the root):
  // node ids written depth first from `node`, its coarsest level in
  // `coarsest`, its visibility coefficients in `visibility`. Removes the
  // cell's spill files. Calling thread only.
  bool buildCellSubtree(Cell cell, NodeId parent, const dataset::OctreeCell* parent_cell, int depth, NodeId& node,
                        LodLevel& coarsest, VisibilityCoefficients& visibility, std::string& error);
  bool emit(TreeNode* node, NodeId parent, const dataset::OctreeCell* parent_cell, NodeId& id,
            VisibilityCoefficients& visibility, std::string& error);
  // A node (and a leaf with level 0 of `finest` triangles) in the summary.
  void countNode(int depth);
  void countLeaf(std::uint64_t finest);
  // Starts the pool and the GL thread; after the last node, the CPU figures
  // into the summary and the GL thread joined.
  void startWorkers();
  void finishWorkers();
  // Queues task() on the pool at priority `key` (lower first); it is
  // skipped if the build has failed by the time a worker takes it.
  template <class Task>
  void submitTask(std::uint64_t key, Task task) {
    pool_->submit(key, [this, task = std::move(task)]() mutable {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (failed_) return;
      }
      task();
    });
  }
  void fail(const std::string& why);
  DiskSplitter diskSplitter() {
    return DiskSplitter(
        options_, layout_, plan_, *pool_, [this] { return newSpillPath(); }, summary_.spill_bytes_written);
  }
  std::string newSpillPath() { return spill_.path() + "/c" + std::to_string(next_spill_++) + ".spill"; }
  void report(const char* phase, std::uint64_t done, std::uint64_t total) {
    if (progress_) progress_(phase, done, total);
  }
  bool cancelled() const { return options_.cancel && options_.cancel->load(std::memory_order_relaxed); }
  // cv_.wait(lock, pred) for the emitter that turns a cancellation into a
  // failure, checked before each wait and every 50 ms of one (a signal
  // handler can only set the flag). `pred` must be true once failed_ is.
  template <class Pred>
  void waitForResult(std::unique_lock<std::mutex>& lock, Pred pred) {
    for (;;) {
      if (cancelled() && !failed_) {
        failure_ = kInterrupted;
        failed_ = true;
        cv_.notify_all();
        visibility_cv_.notify_all();
      }
      if (cv_.wait_for(lock, std::chrono::milliseconds(50), pred)) return;
    }
  }

  // ---- the source pass (source_pass.cpp) ----
  // The source into the spill files of `cell` (its stats, and its region
  // the cube around them), timed, with InputError turned into `error`.
  bool readInput(TriangleSource& source, Cell& cell, std::string& error);
  bool readSource(TriangleSource& source, Cell& root, std::string& error);

  // ---- the output directory (output_dir.cpp) ----
  // Checks the options, plans the budget for layout_ (set by the caller),
  // opens the writer on `dir` and creates the spill directory.
  bool prepare(const std::string& dir, bool overwrite, std::string& error);
  bool publish(const std::string& dir, std::string& error);

  // ---- cells loaded whole and split in memory (memory_split.cpp) ----
  void admitFrontier();  // under mutex_
  void loadAndSplit(Cell cell, TreeNode* node);
  void releaseLoaded(LoadedCell& loaded);

  // ---- levels of detail and HLOD (hlod.cpp) ----
  void buildLeaf(const std::shared_ptr<LoadedCell>& loaded, const std::uint8_t* records, std::size_t count,
                 TreeNode* node);
  void childDone(TreeNode* node);  // under mutex_
  void buildInner(TreeNode* node);
  bool encodeLevels(TreeNode* node, std::vector<LodLevel>& levels);
  // measureLevelErrors() of levels[first..], its CPU time counted apart;
  // the sampling's seed comes from the node's box, so a build and an `add`
  // measure a node the same way whatever the order of the work.
  void measureErrors(std::vector<LodLevel>& levels, std::size_t first, const std::vector<const Mesh*>& finest,
                     float base_error_m, const Box3& box) const;
  // `region`: the node's cell, whose cuts the levels keep (kLockCuts).
  std::vector<LodLevel> innerLevels(std::vector<LodLevel> coarse, const Box3& box, const Box3& region) const;
  // Levels from `first` on get normals of their own (BuildOptions::level_normals_crease_deg).
  void refreshNormals(std::vector<LodLevel>& levels, std::size_t first) const;
  // The level of a node that its parent's HLOD gathers, given the triangle
  // counts of its levels: the coarsest that keeps a sixteenth of a leaf, so
  // eight children give the parent half a leaf's worth or more. Not the
  // coarsest: the parent's finest error starts from its input's, and a
  // child's coarsest level (a few dozen triangles) carries an error near its
  // size. An eighth (the levels a quarter apart: gatherings twice as large)
  // cost 30% more HLOD time (4M plant: 3.07 against 2.36 s) for the same
  // images: 2M plant, bench_quality --small, 60 frames, 2 px, 99.51 against
  // 99.49% correct pixels inside (1.395 against 1.400M triangles drawn),
  // 88.48 against 88.44% outside (1.090 against 1.103M). A thirty-second
  // (tried on the 10M isosurface, whose leaves of 6k triangles then give
  // their level 1 instead of level 0) cut its HLOD CPU from 4.7 to 2.2 s
  // and its build from 11.5 to 9.6 s, but drew fewer correct pixels: 2M
  // plant, same command, 99.38 against 99.49% inside, 88.15 against 88.44%
  // outside, with as many triangles.
  std::size_t hlodInputLevel(const std::vector<std::uint64_t>& triangle_counts) const;
  // That level's mesh and error.
  LodLevel hlodInput(std::vector<LodLevel>& levels) const;

  // ---- the visibility coefficients' GL thread (visibility_stage.cpp) ----
  void visibilityLoop();
  void joinVisibility();

  // ---- add (append.cpp) ----
  // One node of the dataset being grown, an old node or one of the roots
  // added above the old root (grown = 1 is the old root's new parent).
  struct OldRef {
    std::int64_t index = -1;
    int grown = 0;
  };
  bool mergeNode(OldRef ref, Cell& fresh, NodeId parent, const dataset::OctreeCell* parent_cell, int depth,
                 LodLevel& coarsest, VisibilityCoefficients& visibility, std::string& error);
  bool oldCell(std::uint32_t index, dataset::OctreeCell& cell, std::string& error) const;
  bool copySubtree(std::uint32_t index, NodeId parent, int depth, LodLevel* coarsest,
                   VisibilityCoefficients& visibility, std::string& error);
  bool appendOldLeaves(std::uint32_t index, SpillWriter& out, Cell& cell, std::string& error);
  bool appendSpill(const Cell& from, SpillWriter& out, Cell& cell, std::string& error);
  bool decodeOld(std::uint32_t index, std::uint32_t level, Mesh& mesh, std::string& error);
  // The same from the level's stored bytes, already read.
  bool decodeOld(std::uint32_t index, std::uint32_t level, const std::vector<std::uint8_t>& raw, Mesh& mesh,
                 std::string& error);

  const BuildOptions& options_;
  BuildSummary& summary_;
  const ProgressFn& progress_;
  SpillLayout layout_;
  BuildPlan plan_;
  TempDirectory spill_;
  std::atomic<std::uint64_t> next_spill_{0};
  dataset::DatasetWriter writer_;
  dataset::PayloadOptions payload_options_;
  LodChainOptions chain_;
  std::unique_ptr<TaskPool> pool_;

  std::mutex mutex_;
  std::condition_variable cv_;  // any change the emitter or admission waits for
  bool failed_ = false;
  std::string failure_;
  std::deque<std::pair<Cell, TreeNode*>> pending_frontier_;
  std::uint64_t loaded_bytes_ = 0;
  // Results made but not yet written (payloads) or measured (meshes queued
  // for the GL thread): they count against the same budget as loaded cells,
  // so workers cannot run ahead of the writer or the GL thread unboundedly.
  std::uint64_t results_bytes_ = 0;
  std::vector<std::unique_ptr<TreeNode>> roots_;  // outlive the pool's tasks

  // Visibility: jobs for the GL thread (leaf, mesh to draw, box).
  struct VisibilityJob {
    TreeNode* node;
    Mesh mesh;
  };
  std::deque<VisibilityJob> visibility_jobs_;
  std::condition_variable visibility_cv_;
  bool visibility_stop_ = false;
  std::thread visibility_thread_;
  VisibilityRenderer visibility_;
  std::uint64_t drawn_triangles_ = 0;  // GL thread only; read after it is joined
  std::atomic<double> visibility_seconds_{0}, partition_cpu_{0}, leaf_cpu_{0}, hlod_cpu_{0}, encode_cpu_{0};
  mutable std::atomic<double> level_error_cpu_{0};  // charged by the const measureErrors
  std::uint64_t build_total_ = 0;                   // triangles the "build" phase places

  // add: the dataset being grown
  const dataset::DatasetReader* old_ = nullptr;
  dataset::OctreeCells old_cells_;
  std::vector<int> grow_octants_;                 // octant the previous root takes in each added root, innermost first
  std::vector<dataset::OctreeCell> grown_cells_;  // [0] the old root's cell, [k] the root k growth steps above it
};

// What both entry points do around their Builder, which `build` makes and
// runs: the summary reset, meshopt's allocator installed before any thread
// of the build uses meshopt (prepare() sets its room), and the time of it
// all in summary.seconds, the Builder's destruction (its threads joined,
// its directories removed) included. Returns what `build` returns.
bool timedBuild(BuildSummary& summary, const std::function<bool()>& build);

}  // namespace tessera::builder
