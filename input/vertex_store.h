// Bounded storage for the vertices of a streamed OBJ or PLY file. Faces name
// vertices by index, so a streaming source must be able to fetch any vertex
// read so far; keeping them all in memory costs 24-40 bytes per vertex, which
// for hundreds of millions of vertices breaks the builder's memory setting.
//
// A RecordStore holds fixed-size records appended one by one, in blocks of a
// power-of-two number of records. While the records fit the memory budget
// every block stays in memory. When the next block would exceed it, the
// store moves to a spill file: every block is written once, when it is full,
// and read back with pread into a fixed set of block slots managed as an
// LRU cache (the blocks that were in memory become its first entries). The
// block being appended always stays in memory. Faces whose corners lie near
// each other in the file (the common case: exporters write faces close to
// their vertices) hit the same few blocks, so the spilled path stays fast;
// faces in random order cost one block read per corner at worst.
//
// Reads give back exactly the bytes appended, so a spilled stream is
// bit-identical to an in-memory one.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera {

// Counters of the spill path, summed over the stores of one source.
struct VertexSpillStats {
  std::uint64_t bytes_spilled = 0;      // written to spill files
  std::uint64_t block_lookups = 0;      // spilled-path block changes (cache hits + misses)
  std::uint64_t block_reads = 0;        // cache misses: blocks read back with pread
  std::uint64_t peak_memory_bytes = 0;  // block slots allocated (the store's memory)
  bool spilled() const { return bytes_spilled > 0; }
};

// How much of a streamed OBJ or PLY file's vertices stays in memory and where
// the rest goes.
struct VertexStoreOptions {
  static constexpr std::uint64_t kDefaultMemoryBytes = std::uint64_t{256} << 20;
  // Blocks of 16 KiB: faces in file order cost the same as in memory; faces
  // in random order cost a pread per missed corner, cheaper on small blocks
  // (measured in bench/input_throughput_bench.cpp).
  static constexpr std::size_t kDefaultBlockBytes = std::size_t{16} << 10;

  // Memory for vertex records (positions, and for PLY normals and colours)
  // of one source, all of its stores together: an OBJ file's vertex and
  // normal lists share it. Beyond it the records spill to disk and this much
  // memory serves as their cache. A store that spills keeps at least
  // kMinCacheBlocks blocks whatever the budget, so the true bound is
  // max(memory_bytes, 2 x kMinCacheBlocks x block_bytes), plus 4 bytes per
  // block of the file for the block table (0.002 bytes per vertex).
  std::uint64_t memory_bytes = kDefaultMemoryBytes;
  // Directory of the spill file. Empty: the system's temporary directory
  // (TMPDIR, else /tmp). A directory that does not exist is created and
  // removed again as soon as the spill file is open; the file itself is
  // unlinked right after it is created, so nothing is left on disk in any
  // outcome (an exception, a crash, a kill), and its space is freed when the
  // source is destroyed.
  std::string spill_dir;
  // Upper bound on a block's size; a block holds the largest power of two of
  // records that fits (at least one record).
  std::size_t block_bytes = kDefaultBlockBytes;
  // When not null, the source adds its counters here; it must outlive the
  // source. Only the thread that uses the source may read it meanwhile.
  VertexSpillStats* stats = nullptr;
};

// The bytes that the stores of one source may still allocate in memory;
// shared, so a budget serves whichever store grows. Not thread-safe.
struct MemoryBudget {
  std::uint64_t bytes_left = 0;
};

// Fixed-size records, appended in order and read back by index. Private to
// input/. Errors of the spill file (cannot create, write or read it,
// e.g. a full disk) throw InputError naming the file and strerror. One
// instance belongs to one thread.
class RecordStore {
 public:
  static constexpr std::size_t kMinCacheBlocks = 4;

  // `budget` (not owned) must outlive the store; it may be shared with other
  // stores of the same source. `what` names the records in messages
  // ("vertices").
  RecordStore(std::size_t record_bytes, const VertexStoreOptions& options, MemoryBudget* budget, std::string what);
  ~RecordStore();
  RecordStore(const RecordStore&) = delete;
  RecordStore& operator=(const RecordStore&) = delete;

  std::uint64_t size() const { return count_; }
  std::size_t recordBytes() const { return record_bytes_; }
  bool spilled() const { return fd_ >= 0; }

  // Appends one record of recordBytes() bytes.
  void append(const void* record) {
    const std::uint64_t offset = count_ & mask_;
    if (offset == 0) startBlock(count_ >> shift_);
    std::memcpy(tail_data_ + offset * record_bytes_, record, record_bytes_);
    ++count_;
  }

  // Copies record `index` (< size()) to `out` (recordBytes() bytes).
  void get(std::uint64_t index, void* out) {
    const std::uint64_t block = index >> shift_;
    if (block != last_block_) locate(block);
    std::memcpy(out, last_data_ + (index & mask_) * record_bytes_, record_bytes_);
  }

 private:
  static constexpr std::uint64_t kNone = ~std::uint64_t{0};
  static constexpr std::int32_t kNoSlot = -1;

  void startBlock(std::uint64_t block);
  void locate(std::uint64_t block);
  void spill();
  void writeBlock(std::int32_t slot, std::uint64_t block);
  void readBlock(std::int32_t slot, std::uint64_t block);
  std::int32_t takeVictim();  // the LRU slot, unlinked and unmapped
  void linkFront(std::int32_t slot);
  void unlink(std::int32_t slot);
  std::uint8_t* slotData(std::int32_t slot) const { return slots_[static_cast<std::size_t>(slot)].get(); }
  [[noreturn]] void fail(const std::string& what, int err) const;

  std::size_t record_bytes_;
  int shift_ = 0;           // log2 of the records per block
  std::uint64_t mask_ = 0;  // records per block - 1
  std::size_t block_bytes_ = 0;
  VertexStoreOptions options_;
  MemoryBudget* budget_;
  std::string what_;
  std::uint64_t count_ = 0;

  // In memory: block b is slots_[b]. Spilled: slot_of_block_ maps blocks to
  // slots (kNoSlot when not resident), and the slots other than the tail
  // form an LRU list (head: most recent).
  std::vector<std::unique_ptr<std::uint8_t[]>> slots_;
  std::uint8_t* tail_data_ = nullptr;  // the block being appended
  std::int32_t tail_slot_ = kNoSlot;
  std::uint64_t tail_block_ = kNone;
  std::vector<std::int32_t> slot_of_block_;
  std::vector<std::uint64_t> block_of_slot_;  // kNone for a free slot
  std::vector<std::int32_t> prev_, next_;
  std::int32_t lru_head_ = kNoSlot, lru_tail_ = kNoSlot;
  std::uint64_t last_block_ = kNone;  // the block get() read last
  const std::uint8_t* last_data_ = nullptr;

  int fd_ = -1;
  std::string spill_path_;
};

// A vertex as the streaming sources hand it on: the position, and the normal
// and colour when the store's layout has them.
struct StoredVertex {
  glm::dvec3 position{0.0};
  glm::vec3 normal{0.0f};
  Rgba8 color;
};

// Vertices packed as records: position (3 doubles), then the normal (3
// floats) and the colour (RGBA8) when the layout has them: 24-40 bytes.
class VertexStore {
 public:
  VertexStore(bool normals, bool colors, const VertexStoreOptions& options, MemoryBudget* budget)
      : normals_(normals),
        colors_(colors),
        records_(sizeof(glm::dvec3) + (normals ? sizeof(glm::vec3) : 0) + (colors ? sizeof(Rgba8) : 0), options, budget,
                 "vertices") {}

  bool hasNormals() const { return normals_; }
  bool hasColors() const { return colors_; }
  std::uint64_t size() const { return records_.size(); }
  bool spilled() const { return records_.spilled(); }

  void append(const glm::dvec3& position, const glm::vec3& normal, const Rgba8& color) {
    unsigned char b[kMaxBytes];
    std::size_t n = 0;
    std::memcpy(b, &position, sizeof position);
    n += sizeof position;
    if (normals_) {
      std::memcpy(b + n, &normal, sizeof normal);
      n += sizeof normal;
    }
    if (colors_) std::memcpy(b + n, &color, sizeof color);
    records_.append(b);
  }
  // Vertex `index` (< size()); fields the layout lacks are left as they are.
  void get(std::uint64_t index, StoredVertex& out) {
    unsigned char b[kMaxBytes];
    records_.get(index, b);
    std::size_t n = 0;
    std::memcpy(&out.position, b, sizeof out.position);
    n += sizeof out.position;
    if (normals_) {
      std::memcpy(&out.normal, b + n, sizeof out.normal);
      n += sizeof out.normal;
    }
    if (colors_) std::memcpy(&out.color, b + n, sizeof out.color);
  }

 private:
  static constexpr std::size_t kMaxBytes = sizeof(glm::dvec3) + sizeof(glm::vec3) + sizeof(Rgba8);
  bool normals_, colors_;
  RecordStore records_;
};

}  // namespace tessera
