// Per-frame statistics of the geometry cache and its fetch threads. Counters
// cover the interval since the previous GeometryFetcher::takeStats() (or
// endFrame()); gauges are the state at the moment of the take.
#pragma once

#include <cstdint>

namespace tessera::ooc {

struct OocStats {
  // ---- counters -----------------------------------------------------------
  // Demand requests (GeometryFetcher::request with Priority::Demand and
  // GeometryCache::tryPin): a hit found the level resident and pinned it; a
  // miss did not (it started a read, or joined one already queued or in
  // flight, which also counts as merged).
  std::uint64_t hits = 0;
  std::uint64_t misses = 0;
  std::uint64_t merged = 0;  // requests that joined a pending request for the same level
  // Prefetch requests received, those that found the level resident (which
  // only refreshes its place in the LRU order), and those dropped unread:
  // superseded, older than the age limit, or cancelled.
  std::uint64_t prefetch_requests = 0;
  std::uint64_t prefetch_hits = 0;
  std::uint64_t prefetch_dropped = 0;
  // Reads from disk, split by the queue that started them, in stored
  // (compressed) payload bytes.
  std::uint64_t demand_reads = 0;
  std::uint64_t demand_bytes_read = 0;
  std::uint64_t prefetch_reads = 0;
  std::uint64_t prefetch_bytes_read = 0;
  // LRU evictions and the bytes (as charged, see GeometryCache) they freed.
  std::uint64_t evictions = 0;
  std::uint64_t evicted_bytes = 0;
  // Demand requests refused because the level alone exceeds the budget, and
  // prefetch requests refused because the cache had no evictable room or the
  // level alone exceeds the per-frame prefetch cap.
  std::uint64_t refusals = 0;
  std::uint64_t prefetch_refusals = 0;
  // Demand requests that had to wait for memory (every resident entry busy);
  // each counts once however often it is retried.
  std::uint64_t memory_waits = 0;
  // Levels newly found corrupt or unreadable (each level counts once ever).
  std::uint64_t bad_levels = 0;
  // Demand misses completed, and their latency from request() to the result
  // entering the ready queue (disk, decode and queueing), in milliseconds.
  std::uint64_t demand_completions = 0;
  double fetch_wait_ms_total = 0.0;
  double fetch_wait_ms_max = 0.0;
  // Time the render loop spent blocked inside GeometryFetcher::poll().
  double poll_wait_ms = 0.0;

  // ---- gauges -------------------------------------------------------------
  std::uint64_t budget_bytes = 0;
  std::uint64_t resident_bytes = 0;        // charged bytes of resident entries
  std::uint64_t reserved_bytes = 0;        // charged bytes of reads in flight
  std::uint64_t peak_accounted_bytes = 0;  // max of resident + reserved over the interval
  std::uint64_t entries = 0;               // resident entries
  std::uint64_t pinned_entries = 0;
  std::uint64_t loading_entries = 0;
  std::uint64_t queued_demand = 0;  // waiting for a fetch thread or for memory
  std::uint64_t queued_prefetch = 0;
};

}  // namespace tessera::ooc
