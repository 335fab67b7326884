// Best-fit range allocation with coalescing free runs (the classic free-list
// allocator, Knuth TAOCP vol. 1 sec. 2.5). Cost: O(log runs) per call.
#include "render/range_allocator.h"

#include <cassert>
#include <iterator>

namespace tessera {

RangeAllocator::RangeAllocator(std::uint64_t capacity_units) : capacity_(capacity_units) {
  if (capacity_units > 0) insertRun(0, capacity_units);
}

void RangeAllocator::insertRun(std::uint64_t start, std::uint64_t units) {
  by_start_.emplace(start, units);
  by_length_.emplace(units, start);
}

void RangeAllocator::eraseRun(std::map<std::uint64_t, std::uint64_t>::iterator run) {
  by_length_.erase({run->second, run->first});
  by_start_.erase(run);
}

std::optional<std::uint64_t> RangeAllocator::allocate(std::uint64_t units) {
  assert(units > 0);
  // (length, start) order: the shortest run that fits, lowest start first.
  const auto fit = by_length_.lower_bound({units, 0});
  if (fit == by_length_.end()) return std::nullopt;
  const auto [length, start] = *fit;
  eraseRun(by_start_.find(start));
  if (length > units) insertRun(start + units, length - units);
  used_ += units;
  return start;
}

void RangeAllocator::free(std::uint64_t start, std::uint64_t units) {
  assert(units > 0 && start + units <= capacity_ && units <= used_);
  used_ -= units;
  std::uint64_t run_start = start, run_units = units;
  auto next = by_start_.lower_bound(start);
  assert(next == by_start_.end() || next->first >= start + units);  // no double free
  if (next != by_start_.end() && next->first == start + units) {
    run_units += next->second;
    auto after = std::next(next);
    eraseRun(next);
    next = after;
  }
  if (next != by_start_.begin()) {
    auto previous = std::prev(next);
    assert(previous->first + previous->second <= start);
    if (previous->first + previous->second == start) {
      run_start = previous->first;
      run_units += previous->second;
      eraseRun(previous);
    }
  }
  insertRun(run_start, run_units);
}

std::uint64_t RangeAllocator::largestFreeUnits() const { return by_length_.empty() ? 0 : by_length_.rbegin()->first; }

}  // namespace tessera
