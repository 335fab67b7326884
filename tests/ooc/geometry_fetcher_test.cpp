// The fetch threads over a real dataset: misses and hits, merging of
// duplicate requests, demand before prefetch, the per-frame prefetch byte
// cap, superseded and aged prefetches, waiting for memory, refusal, a corrupt
// payload reported once and never retried, levels derived on the fetch
// threads (charged their own bytes, failures marked bad, released after the
// cache's lock), and shutdown with work in flight.
#include "ooc/geometry_fetcher.h"

#include <algorithm>
#include <mutex>

#include <gtest/gtest.h>

#include "tests/ooc/ooc_test_util.h"

namespace tessera::ooc {
namespace {

using namespace std::chrono_literals;
using test::OpenDataset;

// Polls until `n` results arrived or 10 s passed.
std::vector<FetchResult> pollFor(GeometryFetcher& f, std::size_t n) {
  std::vector<FetchResult> out;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) f.poll(out, 20ms);
  return out;
}

class GeometryFetcherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    ASSERT_TRUE(data_.create(1, error)) << error;
    boxes_ = test::boxLevels(data_.hierarchy());
    ASSERT_GE(boxes_.size(), 8u);
    box_charge_ = residentChargeBytes(data_.hierarchy(), boxes_[0]);
    box_read_ = data_.payloadBytes(boxes_[0]);
  }

  static CacheSettings cacheSettings(std::uint64_t budget_bytes = 64ull << 20) {
    CacheSettings s;
    s.budget_bytes = budget_bytes;
    s.check_invariants = true;
    return s;
  }

  FetcherSettings fetcherSettings(unsigned threads = 2) {
    FetcherSettings s;
    s.fetch_threads = threads;
    s.prefetch_bytes_per_frame = 1ull << 30;
    s.log = [this](const std::string& line) {
      std::lock_guard lock(log_mutex_);
      log_.push_back(line);
    };
    return s;
  }

  std::vector<std::string> logLines() {
    std::lock_guard lock(log_mutex_);
    return log_;
  }

  OpenDataset data_;
  std::vector<LevelKey> boxes_;
  std::uint64_t box_charge_ = 0, box_read_ = 0;
  std::mutex log_mutex_;
  std::vector<std::string> log_;
};

TEST_F(GeometryFetcherTest, AMissIsReadFromDiskAndARepeatIsAHit) {
  GeometryCache cache(cacheSettings());
  GeometryFetcher fetcher(data_.reader, cache, fetcherSettings());
  const LevelKey k{1, 0};
  EXPECT_FALSE(fetcher.awaitingResults());
  EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Queued);
  EXPECT_TRUE(fetcher.awaitingResults());  // queued, being read, or in the ready queue
  std::vector<FetchResult> r = pollFor(fetcher, 1);
  EXPECT_FALSE(fetcher.awaitingResults());
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].status, FetchStatus::Ready) << r[0].reason;
  EXPECT_FALSE(r[0].hit);
  ASSERT_TRUE(r[0].pin);
  EXPECT_TRUE(r[0].pin.key() == k);
  dataset::NodeGeometry expect;
  std::string error;
  ASSERT_TRUE(data_.reader.loadLevel(k.node, k.level, expect, error)) << error;
  EXPECT_EQ(r[0].pin.geometry().positions, expect.positions);
  EXPECT_EQ(r[0].pin.geometry().normals, expect.normals);
  EXPECT_EQ(r[0].pin.geometry().indices, expect.indices);
  r.clear();  // unpins

  EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Hit);
  fetcher.poll(r);  // a hit is in the ready queue before request() returns
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(r[0].hit);
  EXPECT_EQ(r[0].status, FetchStatus::Ready);
  r.clear();

  const OocStats s = fetcher.endFrame();
  EXPECT_EQ(s.hits, 1u);
  EXPECT_EQ(s.misses, 1u);
  EXPECT_EQ(s.demand_reads, 1u);
  EXPECT_EQ(s.demand_bytes_read, data_.payloadBytes(k));
  EXPECT_EQ(s.prefetch_reads, 0u);
  EXPECT_EQ(s.demand_completions, 1u);
  EXPECT_GT(s.fetch_wait_ms_total, 0.0);
  EXPECT_EQ(s.resident_bytes, residentChargeBytes(data_.hierarchy(), k));
  EXPECT_EQ(s.entries, 1u);
  EXPECT_EQ(fetcher.endFrame().hits, 0u) << "endFrame() resets the counters";
  EXPECT_EQ(fetcher.request({999, 0}, Priority::Demand), RequestOutcome::NoSuchLevel);
  EXPECT_EQ(fetcher.request({0, 5}, Priority::Prefetch), RequestOutcome::NoSuchLevel);
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryFetcherTest, DuplicateRequestsAreMergedIntoOneRead) {
  GeometryCache cache(cacheSettings());
  GeometryFetcher fetcher(data_.reader, cache, fetcherSettings(3));
  const LevelKey k{2, 0}, p{3, 0};
  fetcher.pause();
  EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Queued);
  EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Merged);
  EXPECT_EQ(fetcher.request(k, Priority::Prefetch), RequestOutcome::Merged);
  EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Merged);
  // A queued prefetch that is then demanded is promoted to the demand queue.
  EXPECT_EQ(fetcher.request(p, Priority::Prefetch), RequestOutcome::Queued);
  EXPECT_EQ(fetcher.request(p, Priority::Demand), RequestOutcome::Merged);
  fetcher.resume();
  std::vector<FetchResult> r = pollFor(fetcher, 2);
  ASSERT_TRUE(fetcher.waitIdle(10s));
  fetcher.poll(r);
  ASSERT_EQ(r.size(), 2u) << "one result per level, however many requests merged";
  EXPECT_TRUE(r[0].key == k || r[1].key == k);
  EXPECT_TRUE(r[0].key == p || r[1].key == p);
  for (const FetchResult& x : r) EXPECT_EQ(x.status, FetchStatus::Ready) << x.reason;
  r.clear();
  const OocStats s = fetcher.takeStats();
  EXPECT_EQ(s.demand_reads, 2u);
  EXPECT_EQ(s.prefetch_reads, 0u);
  EXPECT_EQ(s.misses, 4u);
  EXPECT_EQ(s.merged, 3u);
  EXPECT_EQ(s.prefetch_requests, 2u);
}

TEST_F(GeometryFetcherTest, DemandIsServedBeforeQueuedPrefetches) {
  GeometryCache cache(cacheSettings());
  std::mutex order_mutex;
  std::vector<std::pair<LevelKey, Priority>> order;
  FetcherSettings fs = fetcherSettings(1);
  fs.on_read_start = [&](LevelKey k, Priority p) {
    std::lock_guard lock(order_mutex);
    order.emplace_back(k, p);
  };
  GeometryFetcher fetcher(data_.reader, cache, fs);
  fetcher.pause();
  for (int i = 0; i < 5; ++i) EXPECT_EQ(fetcher.request(boxes_[i], Priority::Prefetch), RequestOutcome::Queued);
  EXPECT_EQ(fetcher.request({1, 0}, Priority::Demand), RequestOutcome::Queued);
  EXPECT_EQ(fetcher.request({2, 0}, Priority::Demand), RequestOutcome::Queued);
  fetcher.resume();
  ASSERT_TRUE(fetcher.waitIdle(10s));
  std::lock_guard lock(order_mutex);
  ASSERT_EQ(order.size(), 7u);
  EXPECT_TRUE(order[0].first == (LevelKey{1, 0}) && order[0].second == Priority::Demand);
  EXPECT_TRUE(order[1].first == (LevelKey{2, 0}) && order[1].second == Priority::Demand);
  for (int i = 0; i < 5; ++i) {
    EXPECT_TRUE(order[2 + i].first == boxes_[i]) << "prefetches keep their order";
    EXPECT_EQ(order[2 + i].second, Priority::Prefetch);
  }
  std::vector<FetchResult> r;
  fetcher.poll(r);
  EXPECT_EQ(r.size(), 2u) << "prefetches give no results";
  r.clear();
}

TEST_F(GeometryFetcherTest, PrefetchReadsStayUnderTheByteCapOfEachFrame) {
  GeometryCache cache(cacheSettings());
  FetcherSettings fs = fetcherSettings(2);
  fs.prefetch_bytes_per_frame = 2 * box_read_ + box_read_ / 2;  // two box payloads a frame
  fs.prefetch_max_age_frames = 100;
  GeometryFetcher fetcher(data_.reader, cache, fs);
  // A fine level larger than the whole cap is refused, not held in the queue.
  LevelKey big{0, 0};
  for (std::uint32_t n = 1; n < data_.hierarchy().nodes.size(); ++n) {
    if (data_.payloadBytes({n, 0}) > fs.prefetch_bytes_per_frame) big = {n, 0};
  }
  ASSERT_NE(big.node, 0u) << "the test dataset needs a level larger than the cap";

  fetcher.beginFrame();
  const std::vector<LevelKey> want(boxes_.begin(), boxes_.begin() + 6);
  EXPECT_EQ(fetcher.replacePrefetches(want), 6u);
  EXPECT_EQ(fetcher.request(big, Priority::Prefetch), RequestOutcome::Queued);
  for (int frame = 0; frame < 3; ++frame) {
    ASSERT_TRUE(fetcher.waitIdle(10s));
    const OocStats s = fetcher.endFrame();
    EXPECT_EQ(s.prefetch_reads, 2u) << "frame " << frame;
    EXPECT_EQ(s.prefetch_bytes_read, 2 * box_read_);
    EXPECT_LE(s.prefetch_bytes_read, fs.prefetch_bytes_per_frame);
    for (int i = 0; i < 6; ++i) EXPECT_EQ(cache.isResident(want[i]), i < 2 * (frame + 1)) << "frame " << frame;
    if (frame == 0) {
      EXPECT_EQ(s.prefetch_refusals, 1u);
    }
    fetcher.beginFrame();
  }
  ASSERT_TRUE(fetcher.waitIdle(10s));
  EXPECT_EQ(fetcher.takeStats().prefetch_reads, 0u);
  EXPECT_FALSE(cache.isResident(big));
}

TEST_F(GeometryFetcherTest, SupersededAndAgedPrefetchesAreDropped) {
  GeometryCache cache(cacheSettings());
  FetcherSettings fs = fetcherSettings(2);
  fs.prefetch_max_age_frames = 2;
  GeometryFetcher fetcher(data_.reader, cache, fs);
  fetcher.pause();
  const std::vector<LevelKey> first{boxes_[0], boxes_[1], boxes_[2]};
  EXPECT_EQ(fetcher.replacePrefetches(first), 3u);
  const std::vector<LevelKey> second{boxes_[3]};
  EXPECT_EQ(fetcher.replacePrefetches(second), 1u);
  EXPECT_EQ(fetcher.request(boxes_[4], Priority::Prefetch), RequestOutcome::Queued);
  fetcher.beginFrame();
  fetcher.beginFrame();
  const OocStats mid = fetcher.takeStats();
  EXPECT_EQ(mid.queued_prefetch, 2u) << "two frames old: still queued";
  EXPECT_EQ(mid.prefetch_dropped, 3u) << "superseded";
  fetcher.beginFrame();  // three frames old: dropped
  fetcher.resume();
  ASSERT_TRUE(fetcher.waitIdle(10s));
  const OocStats s = fetcher.takeStats();
  EXPECT_EQ(s.prefetch_dropped, 2u) << "aged";
  EXPECT_EQ(s.prefetch_reads, 0u);
  EXPECT_EQ(s.queued_prefetch, 0u);
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(cache.isResident(boxes_[i]));

  // The supersede itself, with reads allowed.
  EXPECT_EQ(fetcher.replacePrefetches(second), 1u);
  ASSERT_TRUE(fetcher.waitIdle(10s));
  EXPECT_TRUE(cache.isResident(boxes_[3]));
  EXPECT_EQ(fetcher.request(boxes_[3], Priority::Prefetch), RequestOutcome::Resident);
  EXPECT_EQ(fetcher.takeStats().prefetch_hits, 1u);
}

TEST_F(GeometryFetcherTest, ACorruptPayloadIsReportedOnceAndNeverRetried) {
  const LevelKey k{2, 0};
  test::corruptPayload(data_.dir, data_.hierarchy(), k);
  GeometryCache cache(cacheSettings());
  GeometryFetcher fetcher(data_.reader, cache, fetcherSettings(2));
  EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Queued);
  std::vector<FetchResult> r = pollFor(fetcher, 1);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, FetchStatus::Bad);
  EXPECT_FALSE(r[0].pin);
  const dataset::LevelRecord& l = data_.hierarchy().nodes[k.node].levels[k.level];
  for (const std::string& part : {std::string("checksum mismatch"), dataset::packFileName(l.pack),
                                  "byte " + std::to_string(l.offset), std::string("node 2 level 0")}) {
    EXPECT_NE(r[0].reason.find(part), std::string::npos) << r[0].reason << " lacks " << part;
  }
  r.clear();
  EXPECT_TRUE(cache.isBad(k));

  for (int i = 0; i < 3; ++i) EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Bad);
  EXPECT_EQ(fetcher.request(k, Priority::Prefetch), RequestOutcome::Bad);
  fetcher.poll(r);
  ASSERT_EQ(r.size(), 3u);
  for (const FetchResult& x : r) EXPECT_EQ(x.status, FetchStatus::Bad);
  r.clear();
  // The coarser level of the same node still loads.
  EXPECT_EQ(fetcher.request({k.node, 1}, Priority::Demand), RequestOutcome::Queued);
  r = pollFor(fetcher, 1);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, FetchStatus::Ready) << r[0].reason;
  r.clear();
  ASSERT_TRUE(fetcher.waitIdle(10s));

  const OocStats s = fetcher.takeStats();
  EXPECT_EQ(s.demand_reads, 2u) << "the bad level was read once";
  EXPECT_EQ(s.prefetch_reads, 0u);
  EXPECT_EQ(s.bad_levels, 1u);
  const std::vector<std::string> lines = logLines();
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].find("node 2 level 0"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find(dataset::packFileName(l.pack)), std::string::npos) << lines[0];
  EXPECT_EQ(cache.loadingCount(), 0u);
  EXPECT_EQ(cache.accountedBytes(), residentChargeBytes(data_.hierarchy(), {k.node, 1}));
}

TEST_F(GeometryFetcherTest, ADemandWaitsForMemoryWhileEverythingIsPinned) {
  // Room for one resident box, not for a second one's read as well.
  GeometryCache cache(cacheSettings(box_charge_ + box_read_ + box_charge_ / 2));
  GeometryFetcher fetcher(data_.reader, cache, fetcherSettings(2));
  const LevelKey a = boxes_[0], b = boxes_[1];
  fetcher.request(a, Priority::Demand);
  std::vector<FetchResult> held = pollFor(fetcher, 1);
  ASSERT_EQ(held.size(), 1u);
  ASSERT_EQ(held[0].status, FetchStatus::Ready);
  EXPECT_EQ(fetcher.request(b, Priority::Demand), RequestOutcome::Queued);
  ASSERT_TRUE(fetcher.waitIdle(10s));
  std::vector<FetchResult> r;
  EXPECT_EQ(fetcher.poll(r, 50ms), 0u) << "b must wait while a is pinned";
  EXPECT_FALSE(fetcher.awaitingResults()) << "b is parked: nothing comes until a pin is released";
  OocStats s = fetcher.takeStats();
  EXPECT_EQ(s.memory_waits, 1u);
  EXPECT_EQ(s.queued_demand, 1u);
  EXPECT_LE(s.peak_accounted_bytes, cache.budgetBytes());
  EXPECT_EQ(fetcher.request(boxes_[2], Priority::Prefetch), RequestOutcome::Queued);

  held.clear();  // unpins a: b is retried and evicts it
  r = pollFor(fetcher, 1);
  EXPECT_FALSE(fetcher.awaitingResults());  // b's result polled, the prefetch asked for none
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(r[0].key == b);
  EXPECT_EQ(r[0].status, FetchStatus::Ready) << r[0].reason;
  EXPECT_FALSE(cache.isResident(a));
  r.clear();
  ASSERT_TRUE(fetcher.waitIdle(10s));
  s = fetcher.takeStats();
  EXPECT_EQ(s.memory_waits, 0u);
  EXPECT_GE(s.evictions, 1u);
  EXPECT_LE(cache.peakAccountedBytes(), cache.budgetBytes());
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryFetcherTest, ALevelLargerThanTheBudgetIsRefused) {
  GeometryCache cache(cacheSettings(box_charge_));  // not even the read buffer fits too
  GeometryFetcher fetcher(data_.reader, cache, fetcherSettings(1));
  EXPECT_EQ(fetcher.request(boxes_[0], Priority::Demand), RequestOutcome::Refused);
  std::vector<FetchResult> r;
  fetcher.poll(r);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, FetchStatus::Refused);
  EXPECT_NE(r[0].reason.find("more than the cache budget"), std::string::npos) << r[0].reason;
  EXPECT_EQ(fetcher.request(boxes_[1], Priority::Prefetch), RequestOutcome::Queued);
  ASSERT_TRUE(fetcher.waitIdle(10s));
  const OocStats s = fetcher.takeStats();
  EXPECT_EQ(s.refusals, 1u);
  EXPECT_EQ(s.prefetch_refusals, 1u);
  EXPECT_EQ(s.demand_reads + s.prefetch_reads, 0u);
}

// A derived level that records what it was made from and calls back into
// the cache when released (which must not deadlock: the cache releases
// evicted entries after its lock).
class CountingLevel final : public DerivedLevel {
 public:
  CountingLevel(std::uint64_t triangles, std::uint64_t bytes, const GeometryCache* cache)
      : triangles_(triangles), bytes_(bytes), cache_(cache) {}
  ~CountingLevel() override {
    if (cache_) (void)cache_->accountedBytes();
  }
  std::uint64_t bytes() const override { return bytes_; }
  std::uint64_t triangles() const { return triangles_; }

 private:
  std::uint64_t triangles_, bytes_;
  const GeometryCache* cache_;
};

constexpr std::uint64_t kBytesPerTriangle = 100;

LevelDeriver countingDeriver(const GeometryCache& cache, std::uint64_t extra_bytes = 0) {
  LevelDeriver d;
  d.bound_bytes = [](std::uint64_t, std::uint64_t triangles) { return triangles * kBytesPerTriangle; };
  d.derive = [&cache, extra_bytes](LevelKey, const dataset::NodeGeometry& g,
                                   std::string& error) -> std::unique_ptr<const DerivedLevel> {
    if (g.indices.empty()) {
      error = "no triangles";
      return nullptr;
    }
    const std::uint64_t triangles = g.indices.size() / 3;
    return std::make_unique<CountingLevel>(triangles, triangles * kBytesPerTriangle + extra_bytes, &cache);
  };
  return d;
}

TEST_F(GeometryFetcherTest, ADerivedLevelReplacesTheArraysAndIsChargedItsOwnBytes) {
  GeometryCache cache(cacheSettings());
  FetcherSettings fs = fetcherSettings();
  fs.deriver = countingDeriver(cache);
  GeometryFetcher fetcher(data_.reader, cache, fs);
  const LevelKey k{1, 0};
  const std::uint64_t triangles = data_.hierarchy().nodes[k.node].levels[k.level].triangle_count;
  ASSERT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Queued);
  std::vector<FetchResult> r = pollFor(fetcher, 1);
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].status, FetchStatus::Ready) << r[0].reason;
  EXPECT_TRUE(r[0].pin.geometry().positions.empty()) << "the arrays are not kept";
  EXPECT_TRUE(r[0].pin.geometry().indices.empty());
  const auto* level = dynamic_cast<const CountingLevel*>(r[0].pin.derived());
  ASSERT_NE(level, nullptr);
  EXPECT_EQ(level->triangles(), triangles);
  EXPECT_EQ(cache.residentBytes(), triangles * kBytesPerTriangle + kEntryOverheadBytes);
  r.clear();
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryFetcherTest, ADerivedLevelKeptBesideTheArraysIsChargedBoth) {
  GeometryCache cache(cacheSettings());
  FetcherSettings fs = fetcherSettings();
  fs.deriver = countingDeriver(cache);
  fs.deriver.keep_geometry = true;
  GeometryFetcher fetcher(data_.reader, cache, fs);
  const LevelKey k{2, 0};
  const std::uint64_t triangles = data_.hierarchy().nodes[k.node].levels[k.level].triangle_count;
  ASSERT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Queued);
  std::vector<FetchResult> r = pollFor(fetcher, 1);
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].status, FetchStatus::Ready) << r[0].reason;
  EXPECT_EQ(r[0].pin.geometry().indices.size(), 3 * triangles);
  ASSERT_NE(r[0].pin.derived(), nullptr);
  EXPECT_EQ(cache.residentBytes(), residentChargeBytes(data_.hierarchy(), k) + triangles * kBytesPerTriangle);
  r.clear();
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryFetcherTest, ALevelThatCannotBeDerivedIsMarkedBadOnce) {
  GeometryCache cache(cacheSettings());
  FetcherSettings fs = fetcherSettings(1);
  // Over its bound by a byte: the commit fails and the level is bad.
  fs.deriver = countingDeriver(cache, 1);
  GeometryFetcher fetcher(data_.reader, cache, fs);
  const LevelKey k{3, 0};
  ASSERT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Queued);
  std::vector<FetchResult> r = pollFor(fetcher, 1);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, FetchStatus::Bad);
  EXPECT_NE(r[0].reason.find("derived"), std::string::npos) << r[0].reason;
  EXPECT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Bad) << "never read again";
  ASSERT_TRUE(fetcher.waitIdle(10s));
  const std::vector<std::string> log = logLines();
  ASSERT_EQ(log.size(), 1u);
  EXPECT_NE(log[0].find("marked bad"), std::string::npos) << log[0];
  EXPECT_EQ(cache.accountedBytes(), 0u) << "the reservation is returned";
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST_F(GeometryFetcherTest, DerivedLevelsAreEvictedUnderTheBudgetAndReleasedAfterTheLock) {
  // Room for about three box levels' derived bytes (12 triangles each) and
  // one more while it is read (its decoded arrays and payload).
  const std::uint64_t derived_charge = 12 * kBytesPerTriangle + kEntryOverheadBytes;
  const std::uint64_t budget = 3 * derived_charge + box_charge_ + box_read_;
  GeometryCache cache(cacheSettings(budget));
  FetcherSettings fs = fetcherSettings(2);
  fs.deriver = countingDeriver(cache);
  GeometryFetcher fetcher(data_.reader, cache, fs);
  for (const LevelKey k : boxes_) {
    ASSERT_EQ(fetcher.request(k, Priority::Demand), RequestOutcome::Queued);
    std::vector<FetchResult> r = pollFor(fetcher, 1);
    ASSERT_EQ(r.size(), 1u);
    ASSERT_EQ(r[0].status, FetchStatus::Ready) << r[0].reason;
  }
  ASSERT_TRUE(fetcher.waitIdle(10s));
  const OocStats s = fetcher.takeStats();
  EXPECT_GE(s.evictions, boxes_.size() - 4);
  EXPECT_LE(cache.peakAccountedBytes(), budget);
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
}

TEST(GeometryFetcherShutdown, StopsCleanlyWithRequestsQueuedAndInFlight) {
  OpenDataset data;
  std::string error;
  ASSERT_TRUE(data.create(2, error)) << error;
  const std::vector<LevelKey> keys = test::allLevels(data.hierarchy());
  CacheSettings cs;
  cs.budget_bytes = 256 << 10;  // smaller than the dataset: evictions and memory waits happen too
  cs.check_invariants = true;
  GeometryCache cache(cs);
  std::vector<FetchResult> kept;
  for (int round = 0; round < 5; ++round) {
    FetcherSettings fs;
    fs.fetch_threads = 4;
    fs.log = [](const std::string&) {};
    GeometryFetcher fetcher(data.reader, cache, fs);
    for (std::size_t i = 0; i < keys.size(); ++i) {
      fetcher.request(keys[i], i % 3 == 0 ? Priority::Prefetch : Priority::Demand);
    }
    if (round % 2 == 1) fetcher.poll(kept, 5ms);  // some pins outlive the fetcher
    // The destructor runs here with reads in flight and results unpolled.
  }
  EXPECT_EQ(cache.loadingCount(), 0u);
  const auto ready_kept = static_cast<std::size_t>(
      std::count_if(kept.begin(), kept.end(), [](const FetchResult& r) { return r.status == FetchStatus::Ready; }));
  EXPECT_LE(cache.pinnedCount(), ready_kept);
  if (ready_kept > 0) {
    EXPECT_GT(cache.pinnedCount(), 0u);
  }
  kept.clear();
  EXPECT_EQ(cache.pinnedCount(), 0u);
  EXPECT_LE(cache.peakAccountedBytes(), cache.budgetBytes());
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();

  GeometryFetcher fetcher(data.reader, cache, FetcherSettings{});
  fetcher.stop();
  fetcher.stop();
  EXPECT_EQ(fetcher.request(keys[0], Priority::Demand), RequestOutcome::Stopped);
}

}  // namespace
}  // namespace tessera::ooc
