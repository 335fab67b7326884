// The in-memory split (memory_split.h; iWalk, 000 ch. 3.1): the cell read into
// one buffer, split by counting sorts, copied once into leaf order; and the
// admission of loaded cells under the budget. Cost: O(records x levels).
#include "builder/memory_split.h"

#include <sys/mman.h>

#include <array>
#include <cstring>
#include <memory>
#include <new>

#include "builder/builder.h"
#include "builder/spill_pass.h"

namespace tessera::builder {

void CellBuffer::allocate(std::size_t bytes) {
  release();
  bytes_ = std::max<std::size_t>(bytes, 1);
  mapped_ = false;
#ifdef MADV_HUGEPAGE
  if (bytes_ >= kMapBytes) {
    void* p = ::mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p != MAP_FAILED) {
      ::madvise(p, bytes_, MADV_HUGEPAGE);  // a hint: without it, 4 KiB pages
      data_ = static_cast<std::uint8_t*>(p);
      mapped_ = true;
      return;
    }
  }
#endif
  data_ = static_cast<std::uint8_t*>(::operator new (bytes_, std::align_val_t{kAlign}));
}

void CellBuffer::release() {
  if (!data_) return;
  if (mapped_) {
    ::munmap(data_, bytes_);
  } else {
    ::operator delete (data_, std::align_val_t{kAlign});
  }
  data_ = nullptr;
}

void CellBuffer::trimTo(std::size_t used) {
  const std::size_t keep = (used + kMapBytes - 1) / kMapBytes * kMapBytes;
  if (data_ && mapped_ && keep < bytes_) ::madvise(data_ + keep, bytes_ - keep, MADV_DONTNEED);
}

namespace {

// Splits the refs [begin, begin + stats.count) of refs.a (in_a) or refs.b by
// octant into the other buffer at the same offsets, stable (a counting
// sort), and recurses; a leaf's refs stay where the last split put them.
// Children get keys here; their boxes are filled in by loadAndSplitCell.
void splitInMemory(const BuildOptions& options, CentroidRefs& refs, bool in_a, std::size_t begin,
                   const CellStats& stats, Box3 region, int cell_depth, TreeNode* node, std::uint64_t& key,
                   std::vector<LeafRange>& leaves) {
  const CentroidRef* src = (in_a ? refs.a : refs.b) + begin;
  bool leaf = stats.count <= options.max_triangles_per_leaf;
  if (!leaf && shrinkRegion(stats, options.max_cell_depth, region, cell_depth)) {
    leaf = true;
    node->depth_capped = true;
  }
  node->region = region;
  node->cell_depth = cell_depth;
  if (leaf) {
    node->leaf = true;
    leaves.push_back({node, begin, static_cast<std::size_t>(stats.count), in_a});
    return;
  }
  const glm::dvec3 mid = region.center();
  std::array<CellStats, 8> child;
  for (std::uint64_t t = 0; t < stats.count; ++t) child[octantOf(src[t].centroid, mid)].addCentroid(src[t].centroid);
  std::array<std::size_t, 8> offset{};
  for (int o = 1; o < 8; ++o) offset[o] = offset[o - 1] + child[o - 1].count;
  CentroidRef* dst = (in_a ? refs.b : refs.a) + begin;
  std::array<std::size_t, 8> cursor = offset;
  for (std::uint64_t t = 0; t < stats.count; ++t) dst[cursor[octantOf(src[t].centroid, mid)]++] = src[t];
  for (int o = 0; o < 8; ++o) {
    if (child[o].count == 0) continue;
    auto c = std::make_unique<TreeNode>();
    c->parent = node;
    c->depth = node->depth + 1;
    c->key = key++;
    TreeNode* ref = c.get();
    node->children.push_back(std::move(c));
    ++node->children_pending;
    splitInMemory(options, refs, !in_a, begin + offset[o], child[o], octantRegion(region, o), cell_depth + 1, ref, key,
                  leaves);
  }
}

}  // namespace

bool loadAndSplitCell(const Cell& cell, TreeNode* node, const SpillLayout& layout, const BuildOptions& options,
                      CellBuffer& records, std::vector<LeafRange>& leaves, std::string& error) {
  const std::size_t rb = layout.recordBytes();
  const std::size_t n = cell.stats.count;
  records.allocate(n * rb);
  std::uint8_t* data = records.data();
  std::size_t at = 0;  // records
  for (const std::string& path : cell.segments) {
    SpillReader in;
    if (!in.open(path, rb, error)) return false;
    if (in.bytesLeft() > (n - at) * rb) {
      error = path + ": spill file holds more records than counted";
      return false;
    }
    const long long got = in.read(data + at * rb, n - at, error);  // straight into the cell
    if (got < 0) return false;
    at += static_cast<std::size_t>(got);
    removeSpillFile(path);  // its pages back before the next file's part of the cell faults in
  }
  if (at != n) {
    error = cell.segments.front() + ": spill files hold fewer records than counted";
    return false;
  }
  CentroidRefs refs;
  refs.allocate(n);
  for (std::size_t t = 0; t < n; ++t) {
    Box3 unused;
    recordGeometry(data + t * rb, layout, refs.a[t].centroid, unused);
    refs.a[t].record = static_cast<std::uint32_t>(t);
  }
  std::uint64_t key = node->key + 1;
  splitInMemory(options, refs, true, 0, cell.stats, cell.region, cell.cell_depth, node, key, leaves);
  // The records into leaf order, in a second buffer (independent reads,
  // where following the permutation's cycles in place would chain each
  // cache miss on the last), and the node boxes on the way: each leaf's
  // the union of its triangles' boxes, each inner node's the union of its
  // children's (the subtree root's is set).
  std::vector<std::uint32_t> order(n);
  for (const LeafRange& r : leaves) {
    const CentroidRef* from = (r.in_a ? refs.a : refs.b) + r.begin;
    for (std::size_t i = 0; i < r.count; ++i) order[r.begin + i] = from[i].record;
  }
  static_assert(SpillLayout::kMaxRecordBytes <= kCentroidRefsBytesPerRecord);
  CellBuffer sorted = std::move(refs.storage);  // the refs are done with
  for (const LeafRange& r : leaves) {
    Box3 box;
    for (std::size_t i = r.begin; i < r.begin + r.count; ++i) {
      std::uint8_t* to = sorted.data() + i * rb;
      std::memcpy(to, data + static_cast<std::size_t>(order[i]) * rb, rb);
      glm::dvec3 c;
      Box3 b;
      recordGeometry(to, layout, c, b);
      box.extend(b);
    }
    for (TreeNode* up = r.node; up != node; up = up->parent) up->box.extend(box);
  }
  sorted.trimTo(n * rb);  // the refs' second half, beyond the records
  records = std::move(sorted);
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
    if ((loaded_bytes_ > 0 || results_bytes_ > 0) &&
        loaded_bytes_ + results_bytes_ + cost > plan_.loaded_budget_bytes) {
      break;
    }
    loaded_bytes_ += cost;
    auto item = std::make_shared<std::pair<Cell, TreeNode*>>(std::move(pending_frontier_.front()));
    pending_frontier_.pop_front();
    const std::uint64_t key = item->second->key;
    submitTask(key, [this, item] { loadAndSplit(std::move(item->first), item->second); });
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
    submitTask(r.node->key, [this, loaded, records, r] { buildLeaf(loaded, records, r.count, r.node); });
  }
}

}  // namespace tessera::builder
