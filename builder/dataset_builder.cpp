// The out-of-core octree build (iWalk, 000 ch. 3.1, with the HLODs of 001
// sec. 4.1), the calling thread's part: read, split on disk, then every node
// to the writer depth first as the workers' results arrive. Cost: each
// triangle is written by the read and once per disk split, read twice per
// disk split and once when loaded; O(n log n) simplification.
//
// The stages, a file each (the Builder's members are grouped the same way in
// builder.h):
// 1. source_pass.cpp: the source streamed once into the root's spill files;
//    that pass also gives the exact root box (a TriangleSource cannot be
//    rewound).
// 2. disk_split.cpp: a cell too large to load (over a tenth of the budget's
//    share, build_plan.h) is split on disk, several octree levels a pass, by
//    the rules of split_rules.h: a triangle goes to the octant of its
//    centroid (no clipping, no replication), node boxes are the loose union
//    of their triangles' boxes, a cell whose centroids all fall in one octant
//    shrinks to it, up to max_cell_depth (coincident clusters stop there).
// 3. memory_split.cpp: a cell that fits is loaded whole and its subtree
//    split in memory by the same rules, as the budget admits cells.
// 4. hlod.cpp: each leaf is welded, simplified into its levels and encoded
//    by a worker (task_pool.h); an inner node, once its children are done,
//    gets the simplified union of one level of each.
// 5. visibility_stage.cpp: the GL thread measures the leaves' coefficients.
// 6. Here: every node to the writer, in the same order whatever the thread
//    count; output_dir.cpp opens and publishes the directory, append.cpp
//    grows an existing one.
#include "builder/dataset_builder.h"

#include <algorithm>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "builder/builder.h"
#include "builder/cell_cubes.h"
#include "builder/output_dir.h"
#include "common/clock.h"

namespace tessera::builder {

bool timedBuild(BuildSummary& summary, const std::function<bool()>& build) {
  const auto t0 = std::chrono::steady_clock::now();
  summary = BuildSummary{};
  useMeshoptScratchCache(0);
  const bool ok = build();
  summary.seconds = msSince(t0) * 1e-3;
  return ok;
}

Builder::~Builder() {
  // Joins the workers while pool_ is still set: a task running when the
  // build failed may still submit its parent (childDone); tasks left see
  // failed_ and return.
  if (pool_) pool_->join();
  pool_.reset();
  joinVisibility();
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

void Builder::countNode(int depth) {
  ++summary_.nodes;
  summary_.max_depth = std::max(summary_.max_depth, depth);
}

void Builder::countLeaf(std::uint64_t finest) {
  ++summary_.leaves;
  summary_.triangles_finest += finest;
  summary_.largest_leaf = std::max(summary_.largest_leaf, finest);
}

void Builder::startWorkers() {
  pool_ = std::make_unique<TaskPool>(plan_.threads);
  if (options_.visibility) visibility_thread_ = std::thread([this] { visibilityLoop(); });
}

void Builder::finishWorkers() {
  summary_.visibility_seconds = visibility_seconds_.load();
  summary_.partition_cpu_seconds = partition_cpu_.load();
  summary_.leaf_cpu_seconds = leaf_cpu_.load();
  summary_.hlod_cpu_seconds = hlod_cpu_.load();
  summary_.level_error_cpu_seconds = level_error_cpu_.load();
  summary_.encode_cpu_seconds = encode_cpu_.load();
  joinVisibility();
  summary_.visibility_triangles = drawn_triangles_;
}

bool Builder::buildCellSubtree(Cell cell, NodeId parent, const dataset::OctreeCell* parent_cell, int depth,
                               NodeId& node, LodLevel& coarsest, VisibilityCoefficients& visibility,
                               std::string& error) {
  roots_.push_back(std::make_unique<TreeNode>());
  TreeNode& root = *roots_.back();
  root.depth = depth;
  Frontier frontier;
  {
    const auto t0 = std::chrono::steady_clock::now();
    if (!diskSplitter().split(cell, root, frontier, error)) return false;
    summary_.split_seconds += msSince(t0) * 1e-3;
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
  bool ok = emit(&root, parent, parent_cell, node, visibility, error);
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

// Hands `node` and its subtree to the writer depth first: the node, its
// children's subtrees, then its levels (the order of the one-thread build).
// Its cell is its region's cube, fitted into `parent_cell` (null: the root).
bool Builder::emit(TreeNode* node, NodeId parent, const dataset::OctreeCell* parent_cell, NodeId& id,
                   VisibilityCoefficients& visibility, std::string& error) {
  id = writer_.addNode(parent, node->box);
  countNode(node->depth);
  {
    std::unique_lock<std::mutex> lock(mutex_);
    waitForResult(lock, [&] { return failed_ || node->shaped; });
    if (failed_) return false;
  }
  dataset::OctreeCell cell = cellOf(node->region, node->cell_depth);  // the region is final once shaped
  if (parent_cell != nullptr) cell = fittedCell(cell, *parent_cell);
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
      if (!emit(child.get(), id, &cell, child_id, child_visibility, error)) return false;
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
  writer_.setCell(id, cell);
  if (node->leaf) {
    if (node->has_cone) writer_.setNormalCone(id, node->cone.axis, node->cone.cos_half_angle);
    countLeaf(node->level_triangles.empty() ? 0 : node->level_triangles[0]);
    if (node->visibility_measured) ++summary_.visibility_leaves;
    if (node->depth_capped) ++summary_.depth_cap_hits;
    report("build", summary_.triangles_finest, build_total_);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  results_bytes_ -= resultBytes(*node);
  node->payloads = {};
  node->children.clear();  // their results are written and their coarsest levels used
  admitFrontier();
  return true;
}

bool Builder::run(TriangleSource& source, std::string& error) {
  layout_.normals = source.hasNormals();
  layout_.colors = source.hasColors();
  if (!prepare(options_.output_dir, options_.overwrite, error)) return false;
  Cell root;
  if (!readInput(source, root, error)) return false;
  build_total_ = summary_.triangles_in;
  startWorkers();
  NodeId root_id = 0;
  LodLevel coarsest;
  VisibilityCoefficients root_visibility;
  if (!buildCellSubtree(std::move(root), dataset::kNoNode, nullptr, 0, root_id, coarsest, root_visibility, error)) {
    return false;
  }
  finishWorkers();
  return publish(trimmedDir(options_.output_dir), error);
}

bool buildDataset(TriangleSource& source, const BuildOptions& options, BuildSummary& summary, std::string& error,
                  const ProgressFn& progress) {
  return timedBuild(summary, [&] {
    // ~Builder joins the threads; the writer abort()s its temporary
    // directory unless finish() succeeded, and the spill directory is
    // removed in every case.
    Builder b(options, summary, progress);
    return b.run(source, error);
  });
}

}  // namespace tessera::builder
