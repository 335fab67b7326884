// What the tiles that draw straight from the geometry cache share (the
// ray-traced dataset and the point dataset: no GPU arena between the cache
// and the frame): taking the fetch threads' results, the levels that may
// still come, and a frame's selection run again as wanted levels arrive
// while the frame may wait (a late draw), and the out-of-core statistics.
//
// Thread: the frame loop's.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <unordered_set>
#include <vector>

#include "common/protocol.h"
#include "ooc/geometry_cache.h"
#include "ooc/geometry_fetcher.h"
#include "selection/selector.h"

namespace tessera {

class CacheWaits {
 public:
  using Clock = std::chrono::steady_clock;

  // Both must outlive this object.
  CacheWaits(ooc::GeometryCache& cache, ooc::GeometryFetcher& fetcher) : cache_(cache), fetcher_(fetcher) {}

  // Takes the results that arrived (waiting up to `wait` for the first);
  // the levels are in the cache, where the next selection finds them; the
  // ones that cannot come are remembered. Returns how many came.
  std::size_t takeResults(std::chrono::microseconds wait);

  // Whether a level `selector` wanted and did not find may still arrive.
  bool anyWaitable(const selection::Selector& selector) const;

  struct Frame {
    double select_ms = 0.0, fetch_wait_ms = 0.0;
    std::uint64_t first_stalls = 0;  // of the first selection: those it still lacks are stalls, the others late draws
  };
  // Runs `select` (which returns its milliseconds), then, while the
  // selection lacks levels that may still come, the fetch threads have
  // results on the way, `deadline` is ahead and `moved` is false, waits for
  // them and runs `select` again when some came.
  Frame selectAndWait(const selection::Selector& selector, const std::function<double()>& select,
                      Clock::time_point deadline, const std::function<bool()>& moved);

  // The frame's out-of-core figures: the fetcher's counters (its frame
  // ends here), the selection's, what the frame waited.
  void fillStats(const selection::SelectionStats& st, const Frame& frame, std::uint64_t resident_bytes,
                 proto::FrameStats& stats);

 private:
  ooc::GeometryCache& cache_;
  ooc::GeometryFetcher& fetcher_;
  std::vector<ooc::FetchResult> results_;
  std::unordered_set<std::uint64_t> unloadable_;  // bad or refused: never waited for
};

}  // namespace tessera
