// The node arena's range allocator (no GL): best fit, lowest start among
// equals, neighbours merged on free, and a random storm that never hands out
// overlapping ranges and ends with the whole range free again.
#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <vector>

#include "render/range_allocator.h"

namespace tessera {
namespace {

TEST(RangeAllocatorTest, BestFitThenMergesOnFree) {
  RangeAllocator a(100);
  EXPECT_EQ(a.allocate(10), 0u);
  EXPECT_EQ(a.allocate(20), 10u);
  EXPECT_EQ(a.allocate(5), 30u);
  EXPECT_EQ(a.allocate(30), 35u);
  EXPECT_EQ(a.usedUnits(), 65u);
  a.free(10, 20);  // runs: [10,30) and [65,100)
  EXPECT_EQ(a.freeRunCount(), 2u);
  EXPECT_EQ(a.allocate(15), 10u);  // the 20-run fits better than the 35-run
  EXPECT_EQ(a.allocate(35), 65u);
  EXPECT_FALSE(a.allocate(6).has_value());  // only [25,30) is left
  EXPECT_EQ(a.largestFreeUnits(), 5u);
  a.free(30, 5);   // [25,35)
  a.free(0, 10);   // [0,10)
  a.free(35, 30);  // [25,65)
  a.free(10, 15);  // [0,65)
  EXPECT_EQ(a.freeRunCount(), 1u);
  EXPECT_EQ(a.largestFreeUnits(), 65u);
  a.free(65, 35);
  EXPECT_EQ(a.usedUnits(), 0u);
  EXPECT_EQ(a.largestFreeUnits(), 100u);
  EXPECT_EQ(a.freeRunCount(), 1u);
}

TEST(RangeAllocatorTest, RandomStormNeverOverlapsAndFreesToOneRun) {
  RangeAllocator a(10000);
  std::map<std::uint64_t, std::uint64_t> live;  // start -> units
  std::uint64_t state = 7;
  const auto next = [&state](std::uint64_t n) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return (state >> 33) % n;
  };
  int refused = 0;
  for (int step = 0; step < 20000; ++step) {
    if (live.empty() || next(3) != 0) {
      const std::uint64_t units = 1 + next(300);
      const auto start = a.allocate(units);
      if (!start) {
        EXPECT_LT(a.largestFreeUnits(), units);
        ++refused;
        continue;
      }
      ASSERT_LE(*start + units, 10000u);
      const auto after = live.lower_bound(*start);
      if (after != live.end()) {
        ASSERT_GE(after->first, *start + units);
      }
      if (after != live.begin()) {
        const auto before = std::prev(after);
        ASSERT_LE(before->first + before->second, *start);
      }
      live.emplace(*start, units);
    } else {
      auto victim = live.begin();
      std::advance(victim, static_cast<long>(next(live.size())));
      a.free(victim->first, victim->second);
      live.erase(victim);
    }
    std::uint64_t used = 0;
    for (const auto& [start, units] : live) used += units;
    ASSERT_EQ(a.usedUnits(), used);
  }
  EXPECT_GT(refused, 0);  // the storm did fill the range
  for (const auto& [start, units] : live) a.free(start, units);
  EXPECT_EQ(a.usedUnits(), 0u);
  EXPECT_EQ(a.freeRunCount(), 1u);
  EXPECT_EQ(a.largestFreeUnits(), 10000u);
}

}  // namespace
}  // namespace tessera
