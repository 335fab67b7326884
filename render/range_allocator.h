// Sub-allocation of one fixed-size GPU buffer (the node geometry arena) in
// whole units: best fit over a free list that merges neighbours on free.
// No GL here; the caller maps units to bytes.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <utility>

namespace tessera {

// Not thread-safe: one owner (the render thread) calls everything.
class RangeAllocator {
 public:
  // A range [0, capacity_units) that is all free.
  explicit RangeAllocator(std::uint64_t capacity_units = 0);

  // The start of a free run of `units` (> 0) units, the smallest run that
  // fits (lowest start among equals), or nullopt when no run is that long.
  std::optional<std::uint64_t> allocate(std::uint64_t units);
  // Returns a range that allocate() gave, with the same length.
  void free(std::uint64_t start, std::uint64_t units);

  std::uint64_t capacityUnits() const { return capacity_; }
  std::uint64_t usedUnits() const { return used_; }
  // The longest free run: the largest allocation that can succeed now.
  std::uint64_t largestFreeUnits() const;
  std::size_t freeRunCount() const { return by_start_.size(); }

 private:
  void insertRun(std::uint64_t start, std::uint64_t units);
  void eraseRun(std::map<std::uint64_t, std::uint64_t>::iterator run);

  std::uint64_t capacity_ = 0, used_ = 0;
  std::map<std::uint64_t, std::uint64_t> by_start_;              // start -> length
  std::set<std::pair<std::uint64_t, std::uint64_t>> by_length_;  // (length, start)
};

}  // namespace tessera
