// The in-memory split (iWalk, 000 ch. 3.1): a cell that fits is read whole
// and its subtree split by the same rules, counting sorts of 32-byte centroid
// refs, each record then moved once into leaf order. Cost: O(records x levels).
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "builder/dataset_builder.h"
#include "builder/spill_file.h"
#include "builder/split_rules.h"
#include "builder/tree_node.h"

namespace tessera::builder {

// Memory of a loaded cell (its records, the split's refs), left
// uninitialized (each byte is written before it is read). Large ones are
// mapped on their own, asking for transparent huge pages: a fresh 4 KiB page
// costs a fault when first written, and a cell of 90 MiB is 23,000 of them
// each time a cell is loaded.
class CellBuffer {
 public:
  CellBuffer() = default;
  ~CellBuffer() { release(); }
  CellBuffer(CellBuffer&& o) noexcept : data_(o.data_), bytes_(o.bytes_), mapped_(o.mapped_) { o.data_ = nullptr; }
  CellBuffer& operator=(CellBuffer&& o) noexcept {
    if (this != &o) {
      release();
      data_ = o.data_, bytes_ = o.bytes_, mapped_ = o.mapped_;
      o.data_ = nullptr;
    }
    return *this;
  }
  void allocate(std::size_t bytes);
  void release();
  // Gives back the pages past the first `used` bytes (a mapping only), so
  // that what stays resident is what is charged.
  void trimTo(std::size_t used);
  std::uint8_t* data() { return data_; }
  template <class T>
  T* as() {
    static_assert(alignof(T) <= kAlign);
    return reinterpret_cast<T*>(data_);
  }

 private:
  static constexpr std::size_t kMapBytes = 4u << 20, kAlign = 64;  // kMapBytes: two huge pages
  std::uint8_t* data_ = nullptr;
  std::size_t bytes_ = 0;
  bool mapped_ = false;
};

// A cell's records loaded whole, in leaf order once split; the last leaf to
// decode its range releases them.
struct LoadedCell {
  CellBuffer records;
  std::uint64_t charged_bytes = 0;
  std::atomic<std::uint64_t> leaves_left{0};
};

// What the in-memory split moves instead of the records: a record's
// centroid (the split rules' arithmetic works on it, in double, exactly as
// on the records) and its index among the loaded records.
struct CentroidRef {
  glm::dvec3 centroid;
  std::uint32_t record;
};

// The two buffers of the split's counting sorts, by octree level in turn:
// the two halves of one mapping, which then takes the records in leaf
// order (a record is at most 60 bytes, two refs 64). One fresh mapping a
// cell less, and fresh pages are dear on this machine (see removeSpillFile).
struct CentroidRefs {
  CellBuffer storage;
  CentroidRef* a = nullptr;
  CentroidRef* b = nullptr;
  void allocate(std::size_t n) {
    storage.allocate(2 * n * sizeof(CentroidRef));
    a = storage.as<CentroidRef>();
    b = a + n;
  }
};
constexpr std::uint64_t kCentroidRefsBytesPerRecord = 2 * sizeof(CentroidRef);

// The charge of a loaded cell of `count` records while it is split: the
// records and the leaf order, with the refs while splitting, then with the
// records in leaf order.
inline std::uint64_t loadCost(std::uint64_t count, std::uint64_t record_bytes) {
  return count * (record_bytes + sizeof(std::uint32_t) + std::max(kCentroidRefsBytesPerRecord, record_bytes));
}

// One leaf of a loaded cell.
struct LeafRange {
  TreeNode* node;
  std::size_t begin, count;  // records of the loaded cell, in leaf order
  bool in_a;                 // whose refs the split left in CentroidRefs::a
};

// Reads the records of `cell` into `records` (removing its spill files as
// they are read) and splits them under `node` (its region and depth set
// here, its box the caller's): the subtree's nodes made, numbered for
// priority from node->key + 1 on, their boxes set; `records` in leaf order,
// one range per leaf in `leaves`. Under options' leaf size and depth cap.
// False with `error` naming the spill file when one holds more or fewer
// records than the cell counted, or cannot be read. Any thread.
bool loadAndSplitCell(const Cell& cell, TreeNode* node, const SpillLayout& layout, const BuildOptions& options,
                      CellBuffer& records, std::vector<LeafRange>& leaves, std::string& error);

}  // namespace tessera::builder
