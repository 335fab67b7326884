// The geometry cache on its own (no fetch threads): what it charges, LRU
// order, entries that are busy (pinned or loading) are never evicted, and
// loads that do not fit are refused without exceeding the budget.
#include "ooc/geometry_cache.h"

#include <gtest/gtest.h>

#include "tests/ooc/ooc_test_util.h"

namespace tessera::ooc {
namespace {

using test::OpenDataset;

class GeometryCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    ASSERT_TRUE(data_.create(1, error)) << error;
    boxes_ = test::boxLevels(data_.hierarchy());
    ASSERT_GE(boxes_.size(), 6u);
    box_charge_ = residentChargeBytes(data_.hierarchy(), boxes_[0]);
    box_read_ = data_.payloadBytes(boxes_[0]);
    for (LevelKey k : boxes_) {
      ASSERT_EQ(residentChargeBytes(data_.hierarchy(), k), box_charge_);
      ASSERT_EQ(data_.payloadBytes(k), box_read_) << "box payloads should all be the same size";
    }
  }

  dataset::NodeGeometry load(LevelKey k) {
    dataset::NodeGeometry g;
    std::string error;
    EXPECT_TRUE(data_.reader.loadLevel(k.node, k.level, g, error)) << error;
    return g;
  }

  // Reads `k` into `cache` the way the fetcher does; returns the pin when `pin`.
  GeometryPin insert(GeometryCache& cache, LevelKey k, bool pin) {
    EXPECT_EQ(cache.beginLoad(k, residentChargeBytes(data_.hierarchy(), k), data_.payloadBytes(k)),
              GeometryCache::Reserve::Reserved);
    GeometryPin out;
    std::string error;
    EXPECT_TRUE(cache.commitLoad(k, load(k), pin, &out, error)) << error;
    return out;
  }

  static CacheSettings settings(std::uint64_t budget_bytes) {
    CacheSettings s;
    s.budget_bytes = budget_bytes;
    s.check_invariants = true;
    return s;
  }

  OpenDataset data_;
  std::vector<LevelKey> boxes_;
  std::uint64_t box_charge_ = 0, box_read_ = 0;
};

TEST_F(GeometryCacheTest, ChargeIsTheDecodedArraysPlusAFixedOverhead) {
  const dataset::Hierarchy& h = data_.hierarchy();
  GeometryCache cache(settings(1ull << 30));
  std::uint64_t sum = 0;
  for (LevelKey k : test::allLevels(h)) {
    dataset::NodeGeometry g = load(k);
    const std::uint64_t arrays =
        g.positions.size() * 12 + g.normals.size() * 4 + g.colors.size() * 4 + g.indices.size() * 4;
    EXPECT_EQ(residentChargeBytes(h, k), arrays + kEntryOverheadBytes) << toString(k);
    sum += arrays + kEntryOverheadBytes;
    insert(cache, k, false);
  }
  EXPECT_EQ(cache.residentBytes(), sum);
  EXPECT_EQ(cache.accountedBytes(), sum);
  EXPECT_EQ(cache.entryCount(), test::allLevels(h).size());
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryCacheTest, EvictsTheLeastRecentlyUsedIdleEntry) {
  // Room for three resident boxes and the read buffer of a fourth.
  GeometryCache cache(settings(3 * box_charge_ + box_read_ + box_charge_ / 2));
  const LevelKey a = boxes_[0], b = boxes_[1], c = boxes_[2], d = boxes_[3], e = boxes_[4];
  insert(cache, a, false);
  insert(cache, b, false);
  insert(cache, c, false);
  ASSERT_TRUE(cache.tryPin(a));  // a becomes the most recently used: LRU order b, c, a
  insert(cache, d, false);       // evicts b
  EXPECT_FALSE(cache.isResident(b));
  EXPECT_TRUE(cache.isResident(a) && cache.isResident(c) && cache.isResident(d));
  EXPECT_TRUE(cache.touch(c));  // LRU order a, d, c
  insert(cache, e, false);      // evicts a
  EXPECT_FALSE(cache.isResident(a));
  EXPECT_TRUE(cache.isResident(c) && cache.isResident(d) && cache.isResident(e));
  OocStats s;
  cache.takeStats(s);
  EXPECT_EQ(s.evictions, 2u);
  EXPECT_EQ(s.evicted_bytes, 2 * box_charge_);
  EXPECT_EQ(s.hits, 1u);
  EXPECT_EQ(s.entries, 3u);
  EXPECT_LE(s.peak_accounted_bytes, cache.budgetBytes());
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryCacheTest, PinnedAndLoadingEntriesAreNeverEvicted) {
  // Two resident boxes, or one resident and one being read.
  GeometryCache cache(settings(2 * box_charge_ + box_read_ + box_charge_ / 2));
  const LevelKey a = boxes_[0], b = boxes_[1], c = boxes_[2];
  GeometryPin pin_a = insert(cache, a, true);
  ASSERT_TRUE(pin_a);
  ASSERT_EQ(cache.beginLoad(b, box_charge_, box_read_), GeometryCache::Reserve::Reserved);
  // a is pinned and b is loading: c cannot get room, and nothing is evicted to try.
  EXPECT_EQ(cache.beginLoad(c, box_charge_, box_read_), GeometryCache::Reserve::NoRoom);
  EXPECT_EQ(cache.beginLoad(b, box_charge_, box_read_), GeometryCache::Reserve::Loading);
  EXPECT_TRUE(cache.isResident(a));
  EXPECT_EQ(cache.loadingCount(), 1u);
  std::string error;
  GeometryPin none;
  ASSERT_TRUE(cache.commitLoad(b, load(b), false, &none, error)) << error;
  // Now b is idle: c evicts b, never the pinned a.
  EXPECT_EQ(cache.beginLoad(c, box_charge_, box_read_), GeometryCache::Reserve::Reserved);
  EXPECT_TRUE(cache.isResident(a));
  EXPECT_FALSE(cache.isResident(b));
  EXPECT_EQ(pin_a.geometry().vertexCount(), data_.hierarchy().nodes[a.node].levels[a.level].vertex_count);
  cache.abortLoad(c);
  pin_a.reset();
  EXPECT_EQ(cache.pinnedCount(), 0u);
  EXPECT_LE(cache.peakAccountedBytes(), cache.budgetBytes());
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryCacheTest, ALevelLargerThanTheBudgetIsRefusedWithoutEvicting) {
  GeometryCache cache(settings(box_charge_ + box_read_));
  insert(cache, boxes_[0], false);
  EXPECT_EQ(cache.beginLoad(boxes_[1], box_charge_ + 1, box_read_), GeometryCache::Reserve::TooLarge);
  EXPECT_TRUE(cache.isResident(boxes_[0]));
  EXPECT_EQ(cache.loadingCount(), 0u);
}

TEST_F(GeometryCacheTest, CommitRejectsArraysLargerThanReserved) {
  GeometryCache cache(settings(1 << 20));
  const LevelKey k = boxes_[0];
  ASSERT_EQ(cache.beginLoad(k, box_charge_ - 4, box_read_), GeometryCache::Reserve::Reserved);
  std::string error;
  GeometryPin pin;
  EXPECT_FALSE(cache.commitLoad(k, load(k), true, &pin, error));
  EXPECT_NE(error.find("decoded arrays take"), std::string::npos) << error;
  EXPECT_FALSE(pin);
  EXPECT_EQ(cache.accountedBytes(), 0u);
  EXPECT_EQ(cache.loadingCount(), 0u);
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryCacheTest, ABadLevelIsMarkedOnceAndNeverLoaded) {
  GeometryCache cache(settings(1 << 20));
  const LevelKey k = boxes_[0];
  EXPECT_TRUE(cache.markBad(k, "first"));
  EXPECT_FALSE(cache.markBad(k, "second"));
  std::string reason;
  EXPECT_TRUE(cache.isBad(k, &reason));
  EXPECT_EQ(reason, "first");
  EXPECT_EQ(cache.beginLoad(k, box_charge_, box_read_), GeometryCache::Reserve::Bad);
  EXPECT_FALSE(cache.isBad(boxes_[1]));
}

}  // namespace
}  // namespace tessera::ooc
