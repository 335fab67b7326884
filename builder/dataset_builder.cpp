// Out-of-core octree build (iWalk, 000 ch. 3.1) with HLOD (001 sec. 4.1).
// 1. The source is streamed once into the root's spill segments (one writer
//    thread encodes and writes while the calling thread reads); that pass
//    also gives the exact root box (a TriangleSource cannot be rewound).
// 2. A cell too large to load (over a tenth of the memory budget) is split
//    into its 8 octants on disk, one task per spill segment; a triangle goes
//    to the octant of its centroid (no clipping, no replication), so node
//    boxes are the loose union of their triangles' boxes. Octants with
//    nothing are not made; a cell whose centroids all fall in one octant
//    shrinks to it without any I/O, up to max_cell_depth (coincident
//    clusters stop there and are counted).
// 3. A cell that fits is loaded whole and its subtree split in memory (the
//    same rules, a stable counting sort per level of 32-byte centroid refs,
//    then each record moved once into leaf order: loadAndSplit); each
//    leaf is welded, simplified into its levels (lod_simplifier.h) and
//    encoded by a worker, its coefficients measured on the GL thread; an
//    inner node, once its children are done, gets the simplified union of
//    one level of each (hlodInputLevel).
// 4. The calling thread hands every node to the writer depth first, in the
//    same order whatever the thread count, as the results arrive.
// Cost: the triangles are written twice and read twice per disk split
// level (60 B each for the plant), plus O(n log n) simplification; cells in
// memory cost a pass over their refs per octree level.
#include "builder/dataset_builder.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include <glm/common.hpp>

#include "dataset/dataset_reader.h"
#include "dataset/dataset_writer.h"
#include "dataset/octree_cells.h"
#include "builder/build_plan.h"
#include "builder/disk_split.h"
#include "builder/fine_cells.h"
#include "builder/level_normals.h"
#include "builder/lod_simplifier.h"
#include "builder/memory_split.h"
#include "builder/output_dir.h"
#include "builder/spill_file.h"
#include "builder/spill_pass.h"
#include "builder/split_rules.h"
#include "builder/task_pool.h"
#include "builder/tree_node.h"
#include "builder/vertex_clustering.h"
#include "builder/visibility_coefficients.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;
using dataset::NodeId;
using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

std::uint64_t meshBytes(const Mesh& m) {
  return m.positions.size() * sizeof(glm::dvec3) + m.normals.size() * sizeof(glm::vec3) +
         m.colors.size() * sizeof(Rgba8) + m.indices.size() * sizeof(std::uint32_t);
}

class Builder {
 public:
  Builder(const BuildOptions& options, BuildSummary& summary, const ProgressFn& progress)
      : options_(options), summary_(summary), progress_(progress) {}
  ~Builder();

  bool run(TriangleSource& source, std::string& error);
  // `tessera-build add`: options_ already hold the dataset's parameters.
  bool runAppend(const std::string& dir, TriangleSource& source, std::string& error);

  // Builds the subtree of one cell (its spill segments, octree region and
  // cell depth) and hands it to the writer under `parent` (kNoNode: the
  // root): node ids written depth first from `node`, its coarsest level in
  // `coarsest`, its visibility coefficients in `visibility`. Removes the
  // cell's spill files. Calling thread only.
  bool buildCellSubtree(Cell cell, NodeId parent, int depth, NodeId& node, LodLevel& coarsest,
                        VisibilityCoefficients& visibility, std::string& error);

 private:
  bool readSource(TriangleSource& source, Cell& root, std::string& error);
  DiskSplitter diskSplitter() {
    return DiskSplitter(options_, layout_, plan_, *pool_, [this] { return newSpillPath(); }, summary_.spill_bytes_written);
  }
  void admitFrontier();  // under mutex_
  void loadAndSplit(Cell cell, TreeNode* node);
  void buildLeaf(const std::shared_ptr<LoadedCell>& loaded, const std::uint8_t* records, std::size_t count,
                 TreeNode* node);
  void buildInner(TreeNode* node);
  std::vector<LodLevel> innerLevels(std::vector<LodLevel> coarse, const Box3& box) const;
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
  // Checks the options, sizes the buffers for layout_ (set by the caller),
  // opens the writer on `dir` and creates the spill directory.
  bool prepare(const std::string& dir, bool overwrite, std::string& error);
  // Starts the pool and the GL thread, builds, joins the GL thread.
  void startWorkers();
  void stopVisibility();
  bool publish(const std::string& dir, std::string& error);

  // add: one node of the dataset being grown, an old node or one of the
  // roots added above the old root (grown = 1 is the old root's new parent).
  struct OldRef {
    std::int64_t index = -1;
    int grown = 0;
  };
  bool mergeNode(OldRef ref, Cell& fresh, NodeId parent, int depth, LodLevel& coarsest,
                 VisibilityCoefficients& visibility, std::string& error);
  bool copySubtree(std::uint32_t index, NodeId parent, int depth, LodLevel& coarsest,
                   VisibilityCoefficients& visibility, std::string& error);
  bool appendOldLeaves(std::uint32_t index, SpillWriter& out, Cell& cell, std::string& error);
  bool appendSpill(const Cell& from, SpillWriter& out, Cell& cell, std::string& error);
  bool decodeOld(std::uint32_t index, std::uint32_t level, Mesh& mesh, std::string& error);
  bool encodeLevels(TreeNode* node, std::vector<LodLevel>& levels);
  void childDone(TreeNode* node);  // under mutex_
  void visibilityLoop();
  bool emit(TreeNode* node, NodeId parent, NodeId& id, VisibilityCoefficients& visibility, std::string& error);
  void fail(const std::string& why);
  void releaseLoaded(LoadedCell& loaded);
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
  std::uint64_t build_total_ = 0;  // triangles the "build" phase places

  // add: the dataset being grown
  const dataset::DatasetReader* old_ = nullptr;
  dataset::OctreeCells old_cells_;
  std::vector<int> grow_octants_;  // octant the previous root takes in each added root, innermost first
};

Builder::~Builder() {
  // Joins the workers while pool_ is still set: a task running when the
  // build failed may still submit its parent (childDone); tasks left see
  // failed_ and return.
  if (pool_) pool_->join();
  pool_.reset();
  if (visibility_thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      visibility_stop_ = true;
    }
    visibility_cv_.notify_all();
    visibility_thread_.join();
  }
}

void Builder::fail(const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!failed_) failure_ = why;
    failed_ = true;
  }
  cv_.notify_all();
  visibility_cv_.notify_all();
}

bool Builder::readSource(TriangleSource& source, Cell& root, std::string& error) {
  // The calling thread reads; up to two threads encode batches and write
  // each at its place in the spill files. On this machine the writes are
  // the read's bottleneck, not the sources: the 50M plant's read took 6.4 s
  // with one writer thread busy all along (60-70% of it in the kernel,
  // copying into new page cache pages) and the reading thread a fifth busy.
  const int writers = std::clamp(plan_.threads, 1, 2);
  constexpr std::size_t kInFlight = 3;  // batches queued or being written
  struct Queued {
    TriangleBatch batch;
    std::uint64_t first = 0;  // its first record's place in the stream
  };
  std::mutex m;
  std::condition_variable cv;
  std::deque<Queued> full;
  std::size_t writing = 0;
  std::vector<TriangleBatch> spare;
  bool done = false, write_failed = false;
  std::string write_error;
  SpillSegments segments(layout_.recordBytes(), plan_.segment_records, [this] { return newSpillPath(); });
  std::vector<CellStats> stats(static_cast<std::size_t>(writers));
  std::vector<std::uint64_t> bytes_written(static_cast<std::size_t>(writers), 0);
  std::vector<std::thread> threads;
  for (int w = 0; w < writers; ++w) {
    threads.emplace_back([&, w] {
      std::vector<std::uint8_t> bytes;
      std::string err;
      const std::size_t rb = layout_.recordBytes();
      CellStats& mine = stats[static_cast<std::size_t>(w)];
      for (;;) {
        Queued q;
        {
          std::unique_lock<std::mutex> lock(m);
          cv.wait(lock, [&] { return done || write_failed || !full.empty(); });
          if (write_failed || full.empty()) break;
          q = std::move(full.front());
          full.pop_front();
          ++writing;
        }
        const std::size_t n = q.batch.triangleCount();
        bytes.clear();
        encodeRecords(q.batch, layout_, bytes);
        for (std::size_t k = 0; k < n; ++k) {
          glm::dvec3 c;
          Box3 b;
          recordGeometry(bytes.data() + k * rb, layout_, c, b);
          mine.add(c, b);
        }
        const bool ok = segments.write(q.first, bytes.data(), n, err);
        {
          std::lock_guard<std::mutex> lock(m);
          --writing;
          bytes_written[static_cast<std::size_t>(w)] += bytes.size();
          spare.push_back(std::move(q.batch));
          if (!ok && !write_failed) write_failed = true, write_error = err;
        }
        cv.notify_all();
        if (!ok) break;
      }
    });
  }
  const auto finishWriter = [&] {
    {
      std::lock_guard<std::mutex> lock(m);
      done = true;
    }
    cv.notify_all();
    for (std::thread& t : threads) t.join();
  };
  std::uint64_t next_record = 0;
  bool have_origin = false;
  try {
    for (;;) {
      TriangleBatch batch;
      {
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return write_failed || full.size() + writing < kInFlight; });
        if (write_failed) break;
        if (!spare.empty()) {
          batch = std::move(spare.back());
          spare.pop_back();
        }
      }
      if (cancelled()) {
        finishWriter();
        error = kInterrupted;
        return false;
      }
      if (!source.next(batch, plan_.batch_triangles)) break;
      const std::size_t n = batch.triangleCount();
      if (batch.corners.size() != 3 * n || (layout_.normals && batch.normals.size() != 3 * n) ||
          (layout_.colors && batch.colors.size() != 3 * n)) {
        finishWriter();
        error = source.description() + ": a batch lacks the normals or colours the source announced";
        return false;
      }
      if (!have_origin && n > 0) {
        layout_.origin = batch.corners[0];  // read by the writer threads only after the push below
        have_origin = true;
      }
      {
        std::lock_guard<std::mutex> lock(m);
        full.push_back({std::move(batch), next_record});
      }
      next_record += n;
      cv.notify_all();
      report("read", source.progressDone(), source.progressTotal());
    }
  } catch (...) {
    finishWriter();
    throw;
  }
  finishWriter();
  if (write_failed) {
    error = write_error;
    return false;
  }
  if (!segments.close(root.segments, error)) return false;
  for (int w = 0; w < writers; ++w) {
    root.stats.add(stats[static_cast<std::size_t>(w)]);  // boxes and counts: the same in any order
    summary_.spill_bytes_written += bytes_written[static_cast<std::size_t>(w)];
  }
  summary_.triangles_in = root.stats.count;
  if (root.stats.count == 0) {
    error = source.description() + ": no usable triangles (" + source.report().summary() + ")";
    return false;
  }
  // The root cell is the cube around the data, so cells stay cubes.
  const glm::dvec3 size = root.stats.loose.size();
  const double half = 0.5 * std::max({size.x, size.y, size.z});
  const glm::dvec3 c = root.stats.loose.center();
  root.region.min = c - glm::dvec3(half);
  root.region.max = c + glm::dvec3(half);
  return true;
}

void Builder::releaseLoaded(LoadedCell& loaded) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    loaded_bytes_ -= loaded.charged_bytes;
    loaded.charged_bytes = 0;
    loaded.records.release();
    admitFrontier();
  }
  cv_.notify_all();
}

void Builder::admitFrontier() {
  // In depth-first order, while they fit (one always may, so a cell over
  // the budget, a depth-capped cluster, still gets built).
  while (!pending_frontier_.empty() && !failed_) {
    const std::uint64_t cost = loadCost(pending_frontier_.front().first.stats.count, layout_.recordBytes());
    if ((loaded_bytes_ > 0 || results_bytes_ > 0) && loaded_bytes_ + results_bytes_ + cost > plan_.loaded_budget_bytes) break;
    loaded_bytes_ += cost;
    auto item = std::make_shared<std::pair<Cell, TreeNode*>>(std::move(pending_frontier_.front()));
    pending_frontier_.pop_front();
    const std::uint64_t key = item->second->key;
    pool_->submit(key, [this, item] {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (failed_) return;
      }
      loadAndSplit(std::move(item->first), item->second);
    });
  }
}

void Builder::loadAndSplit(Cell cell, TreeNode* node) {
  auto loaded = std::make_shared<LoadedCell>();
  const std::size_t rb = layout_.recordBytes();
  const std::size_t n = cell.stats.count;
  loaded->charged_bytes = loadCost(n, rb);
  std::vector<LeafRange> leaves;
  {
    CpuTimer timer(partition_cpu_);
    std::string error;
    if (!loadAndSplitCell(cell, node, layout_, options_, loaded->records, leaves, error)) return fail(error);
  }
  loaded->leaves_left = leaves.size();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // The refs and the order are gone: only the records stay charged.
    loaded_bytes_ -= loaded->charged_bytes - n * rb;
    loaded->charged_bytes = n * rb;
    admitFrontier();
    // Shapes are published together: the emitter walks them from here.
    std::vector<TreeNode*> stack{node};
    while (!stack.empty()) {
      TreeNode* t = stack.back();
      stack.pop_back();
      t->shaped = true;
      for (auto& c : t->children) stack.push_back(c.get());
    }
  }
  cv_.notify_all();
  for (const LeafRange& r : leaves) {
    const std::uint8_t* records = loaded->records.data() + r.begin * rb;
    pool_->submit(r.node->key, [this, loaded, records, r] {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (failed_) return;
      }
      buildLeaf(loaded, records, r.count, r.node);
    });
  }
}

bool Builder::encodeLevels(TreeNode* node, std::vector<LodLevel>& levels) {
  CpuTimer timer(encode_cpu_);
  node->payloads.resize(levels.size());
  node->errors_m.clear();
  node->level_triangles.clear();
  for (std::size_t l = 0; l < levels.size(); ++l) {
    std::string why;
    if (!dataset::encodePayload(dataset::MeshView::of(levels[l].mesh), node->box, payload_options_, node->payloads[l],
                                why)) {
      fail("node at depth " + std::to_string(node->depth) + " level " + std::to_string(l) + ": " + why);
      return false;
    }
    node->errors_m.push_back(levels[l].error_m);
    node->level_triangles.push_back(levels[l].mesh.triangleCount());
  }
  return true;
}

void Builder::buildLeaf(const std::shared_ptr<LoadedCell>& loaded, const std::uint8_t* records, std::size_t count,
                        TreeNode* node) {
  std::vector<LodLevel> levels(1);
  {
    CpuTimer timer(leaf_cpu_);
    decodeRecords(records, count, layout_, levels[0].mesh);
    if (--loaded->leaves_left == 0) releaseLoaded(*loaded);
    weldVertices(levels[0].mesh);
    levels[0].error_m = 0.f;
    if (options_.lod == LodMethod::kMeshopt) buildLodChain(levels, chain_);
    if (options_.lod == LodMethod::kCluster) {
      buildClusterChain(levels, std::vector<float>(levels[0].mesh.positions.size(), 0.f), node->box, chain_);
    }
    refreshNormals(levels, 1);
  }
  if (!encodeLevels(node, levels)) return;
  Mesh to_measure;
  if (options_.visibility) {
    CpuTimer timer(leaf_cpu_);
    node->cone = computeNormalCone(levels[0].mesh);
    node->has_cone = true;
    std::vector<float> errors_m;
    std::vector<const Mesh*> meshes;
    for (const LodLevel& l : levels) errors_m.push_back(l.error_m), meshes.push_back(&l.mesh);
    to_measure = leafCoverageProxy(meshes, errors_m, node->box);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (options_.lod != LodMethod::kNone) node->coarsest = hlodInput(levels);
    node->levels_ready = true;
    results_bytes_ += resultBytes(*node);
    if (options_.visibility) {
      results_bytes_ += meshBytes(to_measure);
      visibility_jobs_.push_back({node, std::move(to_measure)});
      visibility_cv_.notify_one();
    } else {
      node->visibility.fill(255);
      node->visibility_ready = true;
    }
    if (node->parent) childDone(node->parent);
  }
  cv_.notify_all();
}

void Builder::childDone(TreeNode* node) {
  if (--node->children_pending > 0) return;
  if (options_.lod == LodMethod::kNone) {
    node->levels_ready = true;  // inner nodes without geometry of their own
    if (node->parent) childDone(node->parent);
    return;
  }
  pool_->submit(node->key, [this, node] {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (failed_) return;
    }
    buildInner(node);
  });
}

std::size_t Builder::hlodInputLevel(const std::vector<std::uint64_t>& triangle_counts) const {
  assert(!triangle_counts.empty());
  const std::uint64_t share = std::max<std::uint64_t>(options_.max_triangles_per_leaf / 16, 1);
  std::size_t l = 0;
  while (l + 1 < triangle_counts.size() && triangle_counts[l + 1] >= share) ++l;
  return l;
}

LodLevel Builder::hlodInput(std::vector<LodLevel>& levels) const {
  std::vector<std::uint64_t> counts;
  for (const LodLevel& l : levels) counts.push_back(l.mesh.triangleCount());
  return std::move(levels[hlodInputLevel(counts)]);
}

// An inner node's own levels: the simplified union of one level of each child
// (HLOD), error = max(those levels' errors) + this step, then the chain.
std::vector<LodLevel> Builder::innerLevels(std::vector<LodLevel> coarse, const Box3& box) const {
  std::vector<const LodLevel*> inputs;
  std::uint64_t gathered = 0;
  float max_child_error = 0.f;
  for (const LodLevel& l : coarse) {
    inputs.push_back(&l);
    gathered += l.mesh.triangleCount();
    max_child_error = std::max(max_child_error, l.error_m);
  }
  const std::size_t target =
      static_cast<std::size_t>(std::min<std::uint64_t>(options_.max_triangles_per_leaf, gathered / 2));
  if (options_.lod == LodMethod::kCluster) {
    std::vector<LodLevel> levels = clusterGathered(inputs, box, std::max<std::size_t>(target, 1), chain_);
    refreshNormals(levels, 0);
    return levels;
  }
  std::vector<LodLevel> levels;
  levels.push_back(simplifyGathered(inputs, std::max<std::size_t>(target, 1)));
  coarse.clear();
  levels[0].error_m = std::max(levels[0].error_m, max_child_error);
  LodChainOptions inner_chain = chain_;
  inner_chain.free_borders = true;
  buildLodChain(levels, inner_chain);
  refreshNormals(levels, 0);
  return levels;
}

void Builder::refreshNormals(std::vector<LodLevel>& levels, std::size_t first) const {
  if (options_.level_normals_crease_deg < 0.0 || !layout_.normals) return;
  const CreaseNormalRule rule(options_.level_normals_crease_deg);
  for (std::size_t l = first; l < levels.size(); ++l) refreshLevelNormals(levels[l].mesh, rule);
}

void Builder::buildInner(TreeNode* node) {
  std::vector<LodLevel> levels;
  {
    CpuTimer timer(hlod_cpu_);
    std::vector<LodLevel> coarse;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& c : node->children) coarse.push_back(std::move(c->coarsest));
    }
    levels = innerLevels(std::move(coarse), node->box);
    // A parent's coarsest error is at least its children's coarsest too
    // (their chains may go further than the parent's): a bound raised is
    // still a bound. mergeNode (add) does the same from the written children.
    float children_coarsest = 0.f;
    for (const auto& c : node->children) {
      if (!c->errors_m.empty()) children_coarsest = std::max(children_coarsest, c->errors_m.back());
    }
    if (!levels.empty()) levels.back().error_m = std::max(levels.back().error_m, children_coarsest);
  }
  if (!encodeLevels(node, levels)) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    node->coarsest = hlodInput(levels);
    node->levels_ready = true;
    results_bytes_ += resultBytes(*node);
    if (node->parent) childDone(node->parent);
  }
  cv_.notify_all();
}

void Builder::visibilityLoop() {
  for (;;) {
    VisibilityJob job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      visibility_cv_.wait(lock, [&] { return visibility_stop_ || failed_ || !visibility_jobs_.empty(); });
      if (visibility_stop_ || failed_) return;
      job = std::move(visibility_jobs_.front());
      visibility_jobs_.pop_front();
    }
    VisibilityCoefficients v;
    v.fill(255);  // until measured: never cull on it
    bool measured = false;
    {
      CpuTimer timer(visibility_seconds_);
      measured = visibility_.compute(job.mesh, job.node->box, v);
    }
    drawn_triangles_ += job.mesh.triangleCount();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job.node->visibility = v;
      job.node->visibility_measured = measured;
      job.node->visibility_ready = true;
      results_bytes_ -= meshBytes(job.mesh);
      admitFrontier();
    }
    cv_.notify_all();
  }
}

// Hands `node` and its subtree to the writer depth first: the node, its
// children's subtrees, then its levels (the order of the one-thread build).
bool Builder::emit(TreeNode* node, NodeId parent, NodeId& id, VisibilityCoefficients& visibility,
                   std::string& error) {
  id = writer_.addNode(parent, node->box);
  ++summary_.nodes;
  summary_.max_depth = std::max(summary_.max_depth, node->depth);
  {
    std::unique_lock<std::mutex> lock(mutex_);
    waitForResult(lock, [&] { return failed_ || node->shaped; });
    if (failed_) return false;
  }
  if (node->leaf) {
    std::unique_lock<std::mutex> lock(mutex_);
    waitForResult(lock, [&] { return failed_ || (node->levels_ready && node->visibility_ready); });
    if (failed_) return false;
    visibility = node->visibility;
  } else {
    visibility.fill(0);  // inner node: per-direction maximum of its children (conservative); cone stays -1
    for (auto& child : node->children) {
      NodeId child_id = 0;
      VisibilityCoefficients child_visibility{};
      if (!emit(child.get(), id, child_id, child_visibility, error)) return false;
      mergeVisibility(visibility, child_visibility);
    }
    std::unique_lock<std::mutex> lock(mutex_);
    waitForResult(lock, [&] { return failed_ || node->levels_ready; });
    if (failed_) return false;
  }
  for (std::size_t l = 0; l < node->payloads.size(); ++l) {
    if (!writer_.addEncodedLevel(id, node->payloads[l], node->errors_m[l], error)) return false;
    summary_.triangles_stored += node->level_triangles[l];
  }
  writer_.setVisibility(id, visibility);
  writer_.setCell(id, cellOf(node->region, node->cell_depth));
  if (node->leaf) {
    if (node->has_cone) writer_.setNormalCone(id, node->cone.axis, node->cone.cos_half_angle);
    ++summary_.leaves;
    if (node->visibility_measured) ++summary_.visibility_leaves;
    if (node->depth_capped) ++summary_.depth_cap_hits;
    const std::uint64_t finest = node->level_triangles.empty() ? 0 : node->level_triangles[0];
    summary_.triangles_finest += finest;
    summary_.largest_leaf = std::max(summary_.largest_leaf, finest);
    report("build", summary_.triangles_finest, build_total_);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  results_bytes_ -= resultBytes(*node);
  node->payloads = {};
  node->children.clear();  // their results are written and their coarsest levels used
  admitFrontier();
  return true;
}

bool Builder::buildCellSubtree(Cell cell, NodeId parent, int depth, NodeId& node, LodLevel& coarsest,
                               VisibilityCoefficients& visibility, std::string& error) {
  roots_.push_back(std::make_unique<TreeNode>());
  TreeNode& root = *roots_.back();
  root.depth = depth;
  Frontier frontier;
  {
    const auto t0 = Clock::now();
    if (!diskSplitter().split(cell, root, frontier, error)) return false;
    summary_.split_seconds += seconds(t0);
  }
  // Priorities follow the depth-first order: each frontier cell's subtree
  // numbers its nodes from its key up (2^32 apart; more nodes than that
  // under one cell only mix priorities, never the output).
  std::uint64_t frontier_index = 0;
  for (auto& [c, n] : frontier) n->key = (frontier_index++) << 32;
  std::vector<TreeNode*> stack{&root};  // inner nodes above the frontier: after their last cell
  while (!stack.empty()) {
    TreeNode* n = stack.back();
    stack.pop_back();
    if (!n->shaped) continue;  // a frontier cell: keyed above
    std::uint64_t last = 0;
    std::vector<TreeNode*> sub{n};
    while (!sub.empty()) {
      TreeNode* s = sub.back();
      sub.pop_back();
      if (!s->shaped) last = std::max(last, s->key);
      for (auto& c : s->children) sub.push_back(c.get());
    }
    n->key = last | 0xffffffffu;
    for (auto& c : n->children) stack.push_back(c.get());
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& f : frontier) pending_frontier_.push_back(std::move(f));
    admitFrontier();
  }
  bool ok = emit(&root, parent, node, visibility, error);
  if (!ok) {
    fail(error);  // stops the tasks; keeps an earlier failure's message
    std::lock_guard<std::mutex> lock(mutex_);
    error = failure_;
    pending_frontier_.clear();
  }
  if (!ok) return false;
  coarsest = std::move(root.coarsest);
  return true;
}

bool Builder::prepare(const std::string& dir, bool overwrite, std::string& error) {
  const std::string out = trimmedDir(dir);
  if (out.empty()) {
    error = "no output directory given";
    return false;
  }
  const bool planned = planBuild(options_, layout_.recordBytes(), plan_, error);
  summary_.threads = plan_.threads;
  summary_.memory_note = plan_.memory_note;
  if (!planned) return false;
  applyPlan(plan_);

  if (!writer_.open(out, writerOptions(options_, layout_, overwrite), error)) return false;
  writer_.setCellParameters(cellParameters(options_));
  payload_options_ = writer_.payloadOptions();
  const std::string spill_path =
      options_.spill_dir.empty() ? out + ".spill-" + std::to_string(::getpid()) : options_.spill_dir;
  if (!spill_.create(spill_path, options_.spill_dir.empty(), error)) return false;
  return true;
}

void Builder::startWorkers() {
  pool_ = std::make_unique<TaskPool>(plan_.threads);
  if (options_.visibility) visibility_thread_ = std::thread([this] { visibilityLoop(); });
}

void Builder::stopVisibility() {
  summary_.visibility_seconds = visibility_seconds_.load();
  summary_.partition_cpu_seconds = partition_cpu_.load();
  summary_.leaf_cpu_seconds = leaf_cpu_.load();
  summary_.hlod_cpu_seconds = hlod_cpu_.load();
  summary_.encode_cpu_seconds = encode_cpu_.load();
  if (visibility_thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      visibility_stop_ = true;
    }
    visibility_cv_.notify_all();
    visibility_thread_.join();
  }
  summary_.visibility_triangles = drawn_triangles_;
}

bool Builder::publish(const std::string& dir, std::string& error) {
  if (options_.visibility && !visibility_.available()) {
    summary_.visibility_note = visibility_.unavailableReason() + "; visibility coefficients left at 255";
    writer_.setBuildOption("visibility", "not computed (255): " + visibility_.unavailableReason());
  }
  if (!writer_.finish(error)) return false;
  summary_.dataset_bytes += directoryBytes(dir);
  return true;
}

bool Builder::run(TriangleSource& source, std::string& error) {
  layout_.normals = source.hasNormals();
  layout_.colors = source.hasColors();
  if (!prepare(options_.output_dir, options_.overwrite, error)) return false;
  summary_.input = source.description();
  Cell root;
  try {
    const auto t0 = Clock::now();
    if (!readSource(source, root, error)) return false;
    summary_.read_seconds = seconds(t0);
  } catch (const InputError& e) {
    error = e.what();
    return false;
  }
  summary_.read_report = source.report().summary();
  build_total_ = summary_.triangles_in;
  startWorkers();
  NodeId root_id = 0;
  LodLevel coarsest;
  VisibilityCoefficients root_visibility;
  if (!buildCellSubtree(std::move(root), dataset::kNoNode, 0, root_id, coarsest, root_visibility, error)) return false;
  stopVisibility();
  return publish(trimmedDir(options_.output_dir), error);
}

// ---- add: growing an existing dataset (000 ch. 3.1) ----

// Level `level` of old node `index` as a world-space mesh, clamped into the
// node box (float offsets from the origin may overshoot it by rounding).
bool Builder::decodeOld(std::uint32_t index, std::uint32_t level, Mesh& mesh, std::string& error) {
  dataset::NodeGeometry g;
  if (!old_->loadLevel(index, level, g, error)) return false;
  const dataset::NodeRecord& r = old_->hierarchy().nodes[index];
  mesh = Mesh{};
  mesh.positions.resize(g.positions.size());
  for (std::size_t v = 0; v < g.positions.size(); ++v) {
    mesh.positions[v] = glm::clamp(r.origin + glm::dvec3(g.positions[v]), r.box.min, r.box.max);
  }
  mesh.normals.reserve(g.normals.size());
  for (std::uint32_t n : g.normals) mesh.normals.push_back(dataset::unpackNormal2101010(n));
  mesh.colors = std::move(g.colors);
  mesh.indices = std::move(g.indices);
  return true;
}

// Appends the finest triangles of every leaf under old node `index` to `out`.
bool Builder::appendOldLeaves(std::uint32_t index, SpillWriter& out, Cell& cell, std::string& error) {
  const dataset::NodeRecord& r = old_->hierarchy().nodes[index];
  if (r.child_count > 0) {
    for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
      if (!appendOldLeaves(c, out, cell, error)) return false;
    }
    return true;
  }
  Mesh mesh;
  if (!decodeOld(index, 0, mesh, error)) return false;
  TriangleBatch batch;
  for (std::uint32_t i : mesh.indices) {
    batch.corners.push_back(mesh.positions[i]);
    if (layout_.normals) batch.normals.push_back(mesh.normals[i]);
    if (layout_.colors) batch.colors.push_back(mesh.colors[i]);
  }
  std::vector<std::uint8_t> bytes;
  encodeRecords(batch, layout_, bytes);
  const std::size_t rb = layout_.recordBytes();
  for (std::size_t t = 0; t < batch.triangleCount(); ++t) {
    glm::dvec3 c;
    Box3 b;
    recordGeometry(bytes.data() + t * rb, layout_, c, b);
    cell.stats.add(c, b);
  }
  summary_.spill_bytes_written += bytes.size();
  return out.append(bytes.data(), bytes.size(), error);
}

// Appends the records of `from`'s spill files to `out` (and removes them).
bool Builder::appendSpill(const Cell& from, SpillWriter& out, Cell& cell, std::string& error) {
  const std::size_t rb = layout_.recordBytes();
  const bool ok = forEachRecord(from.segments, 0, from.segments.size(), layout_, plan_.batch_triangles, options_.cancel,
                                error, AfterRead::kRemove,
                                [&](const std::uint8_t* rec, std::size_t, const glm::dvec3& c, const Box3& b) {
                                  cell.stats.add(c, b);
                                  summary_.spill_bytes_written += rb;
                                  return out.append(rec, rb, error);
                                });
  std::error_code ec;
  for (const std::string& path : from.segments) fs::remove(path, ec);
  return ok;
}

// An untouched subtree: boxes, cells, coefficients and payload bytes as they were.
bool Builder::copySubtree(std::uint32_t index, NodeId parent, int depth, LodLevel& coarsest,
                          VisibilityCoefficients& visibility, std::string& error) {
  const dataset::NodeRecord& r = old_->hierarchy().nodes[index];
  const NodeId node = writer_.addNode(parent, r.box);
  writer_.setVisibility(node, r.visibility);
  writer_.setNormalCone(node, r.cone_axis, r.cone_cos);
  dataset::OctreeCell cell = old_cells_.cells[index];
  const int cell_depth = cell.cell_depth + static_cast<int>(grow_octants_.size());
  if (cell_depth > 255) {
    error = "growing the root made a cell deeper than 255 subdivisions";
    return false;
  }
  cell.cell_depth = static_cast<std::uint8_t>(cell_depth);
  writer_.setCell(node, cell);
  ++summary_.nodes, ++summary_.nodes_copied;
  summary_.max_depth = std::max(summary_.max_depth, depth);
  std::vector<std::uint8_t> raw;
  for (std::uint32_t l = 0; l < r.level_count; ++l) {
    if (!old_->readLevel(index, l, raw, error) || !writer_.addStoredLevel(node, r.levels[l], raw, error)) return false;
    summary_.triangles_stored += r.levels[l].triangle_count;
  }
  if (r.child_count == 0) {
    ++summary_.leaves;
    summary_.triangles_finest += r.levels[0].triangle_count;
    summary_.largest_leaf = std::max<std::uint64_t>(summary_.largest_leaf, r.levels[0].triangle_count);
  }
  for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
    LodLevel unused;
    VisibilityCoefficients child_visibility;
    if (!copySubtree(c, node, depth + 1, unused, child_visibility, error)) return false;
  }
  visibility = r.visibility;
  coarsest = LodLevel{};
  if (r.level_count > 0) {
    std::vector<std::uint64_t> counts;
    for (std::uint32_t l = 0; l < r.level_count; ++l) counts.push_back(r.levels[l].triangle_count);
    const auto l = static_cast<std::uint32_t>(hlodInputLevel(counts));
    if (!decodeOld(index, l, coarsest.mesh, error)) return false;
    coarsest.error_m = r.levels[l].error_m;
  }
  return true;
}

// `fresh` holds the new triangles of this node, all centroids inside
// fresh.region, which is the node's cell before any shrink step.
bool Builder::mergeNode(OldRef ref, Cell& fresh, NodeId parent, int depth, LodLevel& coarsest,
                        VisibilityCoefficients& visibility, std::string& error) {
  const dataset::Hierarchy& h = old_->hierarchy();
  if (ref.grown == 0 && fresh.stats.count == 0) {
    return copySubtree(static_cast<std::uint32_t>(ref.index), parent, depth, coarsest, visibility, error);
  }
  if (ref.grown == 0) {
    const auto index = static_cast<std::uint32_t>(ref.index);
    const dataset::NodeRecord& r = h.nodes[index];
    if (r.child_count == 0 || !containsPoints(old_cells_.cells[index].region(), fresh.stats.centroids)) {
      // A leaf, or a shrunk inner cell the new data falls outside of: its old
      // triangles and the new ones are built again as one cell.
      Cell merged;
      merged.segments.push_back(newSpillPath());
      merged.region = fresh.region;
      merged.cell_depth = fresh.cell_depth;
      SpillWriter out;
      if (!out.open(merged.segments.back(), plan_.spill_buffer_bytes, error) ||
          !appendOldLeaves(index, out, merged, error) || !appendSpill(fresh, out, merged, error) || !out.close(error)) {
        return false;
      }
      ++(r.child_count == 0 ? summary_.leaves_merged : summary_.subtrees_rebuilt);
      NodeId node = 0;
      return buildCellSubtree(std::move(merged), parent, depth, node, coarsest, visibility, error);
    }
  }

  // An inner node that stays: new triangles go to its octants.
  Box3 box = fresh.stats.loose;
  Box3 region;  // this node's cell, after the shrink steps of the old build
  int cell_depth = 0;
  std::array<std::int64_t, 8> old_children;
  old_children.fill(-1);
  if (ref.grown == 0) {
    const auto index = static_cast<std::uint32_t>(ref.index);
    const dataset::NodeRecord& r = h.nodes[index];
    box.extend(r.box);
    region = old_cells_.cells[index].region();
    cell_depth = old_cells_.cells[index].cell_depth + static_cast<int>(grow_octants_.size());
    const glm::dvec3 mid = region.center();
    for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
      old_children[octantOf(old_cells_.cells[c].region().center(), mid)] = c;
    }
  } else {
    box.extend(h.nodes[0].box);
    region = fresh.region;
    cell_depth = fresh.cell_depth;
    old_children[grow_octants_[ref.grown - 1]] = -2;  // the root below
  }
  const NodeId node = writer_.addNode(parent, box);
  writer_.setCell(node, cellOf(region, cell_depth));
  ++summary_.nodes;
  summary_.max_depth = std::max(summary_.max_depth, depth);

  std::array<Cell, 8> children;
  if (fresh.stats.count > 0) {
    fresh.region = region;
    fresh.cell_depth = cell_depth;
    if (!diskSplitter().splitOctants(fresh, children, error)) return false;
  } else {
    for (int o = 0; o < 8; ++o) {
      children[o].region = octantRegion(region, o);
      children[o].cell_depth = cell_depth + 1;
    }
  }
  std::vector<LodLevel> coarse;
  visibility.fill(0);  // per-direction maximum of the children
  for (int o = 0; o < 8; ++o) {
    Cell& child = children[o];
    LodLevel child_coarsest;
    VisibilityCoefficients child_visibility{};
    if (old_children[o] == -2) {
      const OldRef below = ref.grown > 1 ? OldRef{-1, ref.grown - 1} : OldRef{0, 0};
      if (!mergeNode(below, child, node, depth + 1, child_coarsest, child_visibility, error)) return false;
    } else if (old_children[o] >= 0) {
      if (!mergeNode({old_children[o], 0}, child, node, depth + 1, child_coarsest, child_visibility, error)) {
        return false;
      }
    } else if (child.stats.count > 0) {
      NodeId child_id = 0;
      if (!buildCellSubtree(std::move(child), node, depth + 1, child_id, child_coarsest, child_visibility, error)) {
        return false;
      }
    } else {
      continue;
    }
    coarse.push_back(std::move(child_coarsest));
    mergeVisibility(visibility, child_visibility);
  }
  writer_.setVisibility(node, visibility);
  if (options_.lod == LodMethod::kNone) return true;  // inner nodes without geometry of their own
  std::vector<LodLevel> levels = innerLevels(std::move(coarse), box);
  // As buildInner: the coarsest error at least the children's coarsest
  // (theirs are written: the children come first).
  if (!levels.empty()) levels.back().error_m = std::max(levels.back().error_m, writer_.childrenCoarsestError(node));
  for (const LodLevel& l : levels) {
    if (!writer_.addLevel(node, dataset::MeshView::of(l.mesh), l.error_m, error)) return false;
    summary_.triangles_stored += l.mesh.triangleCount();
  }
  coarsest = hlodInput(levels);
  return true;
}

bool Builder::runAppend(const std::string& dir, TriangleSource& source, std::string& error) {
  dataset::DatasetReader old;
  if (!old.open(dir, error)) return false;
  const dataset::Hierarchy& h = old.hierarchy();
  if (!dataset::readOctreeCells(old.dir(), h, old_cells_, error)) return false;
  old_ = &old;
  summary_.appended = true;
  summary_.triangles_existing = h.total_triangles;
  layout_.normals = h.hasNormals();
  layout_.colors = h.hasColors();
  if (source.hasNormals() != layout_.normals || source.hasColors() != layout_.colors) {
    const auto attributes = [](bool n, bool c) {
      return std::string(n ? "normals" : "no normals") + (c ? " and colours" : ", no colours");
    };
    error = source.description() + " has " + attributes(source.hasNormals(), source.hasColors()) + ", but " + dir +
            " has " + attributes(layout_.normals, layout_.colors) + ": a dataset keeps the attributes it was built with";
    return false;
  }
  if (!prepare(dir, true, error)) return false;

  summary_.input = source.description();
  Cell fresh;
  try {
    const auto t0 = Clock::now();
    if (!readSource(source, fresh, error)) return false;
    summary_.read_seconds = seconds(t0);
  } catch (const InputError& e) {
    error = e.what();
    return false;
  }
  summary_.read_report = source.report().summary();
  build_total_ = summary_.triangles_in + summary_.triangles_existing;

  // Grow the root cell towards the new data, the old root taking one octant
  // of each new root, until it holds every new centroid.
  Box3 region = old_cells_.cells[0].region();
  while (!containsPoints(region, fresh.stats.centroids)) {
    if (grow_octants_.size() >= 64) {
      error = summary_.input + ": new data lies more than 2^64 root cells away from " + dir;
      return false;
    }
    const double size = region.max.x - region.min.x;
    int octant = 0;
    for (int a = 0; a < 3; ++a) {
      if (fresh.stats.centroids.min[a] < region.min[a]) {
        octant |= 1 << a;  // the old root is the upper half on this axis
        region.min[a] -= size;
      } else {
        region.max[a] += size;
      }
    }
    grow_octants_.push_back(octant);
  }
  summary_.root_growth = static_cast<int>(grow_octants_.size());
  fresh.region = region;
  fresh.cell_depth = 0;
  startWorkers();
  const OldRef root = grow_octants_.empty() ? OldRef{0, 0} : OldRef{-1, static_cast<int>(grow_octants_.size())};
  LodLevel coarsest;
  VisibilityCoefficients root_visibility;
  if (!mergeNode(root, fresh, dataset::kNoNode, 0, coarsest, root_visibility, error)) return false;
  stopVisibility();
  old.close();
  return publish(dir, error);
}

}  // namespace

bool buildDataset(TriangleSource& source, const BuildOptions& options, BuildSummary& summary, std::string& error,
                  const ProgressFn& progress) {
  const auto t0 = Clock::now();
  summary = BuildSummary{};
  useMeshoptScratchCache(0);  // installed before any thread of the build uses meshopt; prepare() sets its room
  bool ok = false;
  {
    Builder b(options, summary, progress);
    ok = b.run(source, error);
    // ~Builder: joins the threads; the writer abort()s its temporary
    // directory unless finish() succeeded, and the spill directory is
    // removed in every case.
  }
  summary.seconds = seconds(t0);
  return ok;
}

bool appendToDataset(const std::string& dir, TriangleSource& source, const BuildOptions& options,
                     BuildSummary& summary, std::string& error, const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  summary = BuildSummary{};
  useMeshoptScratchCache(0);  // installed before any thread of the build uses meshopt; prepare() sets its room
  bool ok = false;
  {
    // The parameters of the first build, from its cells.tsc.
    dataset::DatasetReader probe;
    dataset::OctreeCells cells;
    if (!probe.open(dir, error) || !dataset::readOctreeCells(probe.dir(), probe.hierarchy(), cells, error)) {
      return false;
    }
    probe.close();
    BuildOptions o = withCellParameters(options, cells.parameters);
    o.output_dir = dir;
    Builder b(o, summary, progress);
    ok = b.runAppend(dir, source, error);
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ok;
}

}  // namespace tessera::builder
