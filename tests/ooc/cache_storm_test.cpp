// A random storm of demand requests, prefetches, direct pins and releases
// from several threads against a cache much smaller than the dataset: the
// cache checks its invariants (byte sums, budget, LRU membership) after every
// change, a sampler thread reads the accounted bytes continuously, and every
// pinned level is checked unchanged when it is released (a busy entry that
// was evicted or rewritten would differ, or be caught by the sanitizers).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <deque>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "ooc/geometry_fetcher.h"
#include "tests/ooc/ooc_test_util.h"

namespace tessera::ooc {
namespace {

struct Held {
  GeometryPin pin;
  std::uint64_t fingerprint = 0;
};

std::uint64_t fingerprint(const dataset::NodeGeometry& g) {
  return dataset::checksum64(g.positions.data(), g.positions.size() * sizeof(glm::vec3)) ^
         (dataset::checksum64(g.indices.data(), g.indices.size() * sizeof(std::uint32_t)) * 31);
}

// The pins one client holds, each with its geometry's fingerprint when it
// arrived, checked again (and counted in `checked`) when it is released;
// any change, or a vertex count off the hierarchy's, counts a mismatch.
class HeldPins {
 public:
  HeldPins(const dataset::Hierarchy& h, std::atomic<std::uint64_t>& mismatches, std::atomic<std::uint64_t>& checked)
      : h_(h), mismatches_(mismatches), checked_(checked) {}
  void hold(GeometryPin&& pin) {
    const dataset::LevelRecord& l = h_.nodes[pin.key().node].levels[pin.key().level];
    if (pin.geometry().vertexCount() != l.vertex_count) ++mismatches_;
    const std::uint64_t fp = fingerprint(pin.geometry());
    held_.push_back({std::move(pin), fp});
  }
  // Releases the oldest until `keep` are left; `count`: in `checked`.
  void releaseTo(std::size_t keep, bool count = true) {
    for (; held_.size() > keep; held_.pop_front()) {
      if (fingerprint(held_.front().pin.geometry()) != held_.front().fingerprint) ++mismatches_;
      if (count) ++checked_;
    }
  }

 private:
  const dataset::Hierarchy& h_;
  std::atomic<std::uint64_t>& mismatches_;
  std::atomic<std::uint64_t>& checked_;
  std::deque<Held> held_;
};

// Per client thread; about 0.3 s in all in an optimized build, 10-20x that
// under ThreadSanitizer.
constexpr int kIterations = 12000;

TEST(CacheStorm, BudgetIsNeverExceededAndBusyEntriesAreNeverEvicted) {
  test::OpenDataset data;
  std::string error;
  ASSERT_TRUE(data.create(2, error)) << error;
  const dataset::Hierarchy& h = data.hierarchy();
  const std::vector<LevelKey> keys = test::allLevels(h);
  std::uint64_t total = 0;
  for (LevelKey k : keys) total += residentChargeBytes(h, k);

  CacheSettings cs;
  cs.budget_bytes = total / 3;
  cs.check_invariants = true;
  GeometryCache cache(cs);
  std::atomic<std::uint64_t> over_budget_samples{0}, samples{0}, pins_checked{0}, mismatches{0};
  std::atomic<bool> done{false};
  std::atomic<std::uint64_t> evictions{0}, memory_waits{0}, reads{0};
  {
    FetcherSettings fs;
    fs.fetch_threads = 3;
    fs.prefetch_bytes_per_frame = 16 << 10;
    GeometryFetcher fetcher(data.reader, cache, fs);

    std::thread sampler([&] {
      while (!done.load()) {
        if (cache.accountedBytes() > cs.budget_bytes || cache.residentBytes() > cs.budget_bytes) ++over_budget_samples;
        ++samples;
        std::this_thread::yield();
      }
    });
    std::thread frames([&] {
      std::mt19937 rng(99);
      std::vector<LevelKey> guess(16);
      while (!done.load()) {
        fetcher.beginFrame();
        for (LevelKey& k : guess) k = keys[rng() % keys.size()];
        fetcher.replacePrefetches(guess);
        const OocStats s = fetcher.endFrame();
        if (s.peak_accounted_bytes > cs.budget_bytes) ++over_budget_samples;
        evictions += s.evictions, memory_waits += s.memory_waits, reads += s.demand_reads + s.prefetch_reads;
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    });
    std::vector<std::thread> clients;
    for (unsigned t = 0; t < 4; ++t) {
      clients.emplace_back([&, t] {
        std::mt19937 rng(1234 + t);
        HeldPins held(h, mismatches, pins_checked);
        std::vector<FetchResult> results;
        for (int iter = 0; iter < kIterations; ++iter) {
          const LevelKey k = keys[rng() % keys.size()];
          const unsigned what = rng() % 10;
          if (what < 6) {
            fetcher.request(k, Priority::Demand);
          } else if (what < 8) {
            if (GeometryPin pin = cache.tryPin(k)) held.hold(std::move(pin));
          } else {
            fetcher.request(k, Priority::Prefetch);
          }
          if (cache.accountedBytes() > cs.budget_bytes) ++over_budget_samples;
          ++samples;
          results.clear();
          fetcher.poll(results);
          for (FetchResult& r : results) {
            if (r.status == FetchStatus::Ready) held.hold(std::move(r.pin));
          }
          held.releaseTo(rng() % 4);
        }
        held.releaseTo(0, false);
      });
    }
    for (std::thread& c : clients) c.join();
    // The clients can queue their requests faster than the fetch threads
    // read (much faster under a sanitizer, or beside another test). Until
    // the storm has read enough to force evictions and pinned enough, one
    // more client asks for random nodes on demand, one at a time, holding
    // what arrives over its next request (evictions go on meanwhile) and
    // checking it on release, while the budget is still sampled.
    {
      std::mt19937 rng(4321);
      std::vector<FetchResult> results;
      HeldPins held(h, mismatches, pins_checked);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while ((reads.load() <= 100 || evictions.load() == 0 || pins_checked.load() <= 100) &&
             std::chrono::steady_clock::now() < deadline) {
        fetcher.request(keys[rng() % keys.size()], Priority::Demand);
        held.releaseTo(0);
        results.clear();
        fetcher.poll(results, std::chrono::milliseconds(5));
        for (FetchResult& r : results) {
          if (r.status == FetchStatus::Ready) held.hold(std::move(r.pin));
        }
      }
      held.releaseTo(0);
    }
    done = true;
    sampler.join();
    frames.join();
    // With every pin released, a demand request still completes: nothing
    // was left waiting for memory that will never be released.
    // Results still in the ready queue hold pins; polling drops them.
    const LevelKey last = keys[keys.size() / 2];
    fetcher.request(last, Priority::Demand);
    bool arrived = false;
    FetchStatus status = FetchStatus::Bad;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!arrived && std::chrono::steady_clock::now() < deadline) {
      std::vector<FetchResult> batch;
      fetcher.poll(batch, std::chrono::milliseconds(20));
      for (const FetchResult& x : batch) {
        if (x.key == last) arrived = true, status = x.status;
      }
    }
    ASSERT_TRUE(arrived) << "a demand request after the storm never completed";
    EXPECT_EQ(status, FetchStatus::Ready);
    // Reads still queued or in flight end with the fetcher, here.
  }
  EXPECT_GT(evictions.load(), 0u) << "the budget should have forced evictions";
  EXPECT_GT(reads.load(), 100u);
  std::printf("storm: %llu reads, %llu evictions, %llu memory waits, %llu pins checked, %llu budget samples\n",
              static_cast<unsigned long long>(reads.load()), static_cast<unsigned long long>(evictions.load()),
              static_cast<unsigned long long>(memory_waits.load()),
              static_cast<unsigned long long>(pins_checked.load()), static_cast<unsigned long long>(samples.load()));
  EXPECT_EQ(over_budget_samples.load(), 0u);
  EXPECT_GT(samples.load(), 0u);
  EXPECT_GT(pins_checked.load(), 100u) << "the storm should pin and release a lot";
  EXPECT_EQ(mismatches.load(), 0u);
  EXPECT_LE(cache.peakAccountedBytes(), cs.budget_bytes);
  EXPECT_EQ(cache.invariantViolations(), 0u) << cache.firstViolation();
  EXPECT_EQ(cache.checkInvariants(), "");
  EXPECT_EQ(cache.pinnedCount(), 0u);
  EXPECT_EQ(cache.loadingCount(), 0u);
}

}  // namespace
}  // namespace tessera::ooc
