// The waits of tiles that draw from the geometry cache (cache_waits.h).
#include "server/cache_waits.h"

#include <algorithm>

#include "common/clock.h"

namespace tessera {

std::size_t CacheWaits::takeResults(std::chrono::microseconds wait) {
  results_.clear();
  const std::size_t came = fetcher_.poll(results_, wait);
  for (const ooc::FetchResult& r : results_) {
    if (r.status != ooc::FetchStatus::Ready) unloadable_.insert(r.key.packed());
  }
  results_.clear();  // unpins
  return came;
}

bool CacheWaits::anyWaitable(const selection::Selector& selector) const {
  for (const selection::FetchRequest& r : selector.fetchRequests()) {
    const ooc::LevelKey key{r.node, static_cast<std::uint32_t>(r.level)};
    if (!unloadable_.count(key.packed()) && !cache_.isBad(key)) return true;
  }
  return false;
}

CacheWaits::Frame CacheWaits::selectAndWait(const selection::Selector& selector, const std::function<double()>& select,
                                            Clock::time_point deadline, const std::function<bool()>& moved) {
  Frame f;
  f.select_ms = select();
  f.first_stalls = selector.stats().stalls;
  while (selector.stats().stalls > 0 && anyWaitable(selector) && Clock::now() < deadline &&
         fetcher_.awaitingResults() && !moved()) {
    const auto t_wait = Clock::now();
    const auto left = std::chrono::duration_cast<std::chrono::microseconds>(deadline - t_wait);
    const std::size_t came = takeResults(std::min<std::chrono::microseconds>(left, std::chrono::milliseconds(20)));
    f.fetch_wait_ms += msSince(t_wait);
    if (came > 0) f.select_ms += select();
  }
  return f;
}

void CacheWaits::fillStats(const selection::SelectionStats& st, const Frame& frame, std::uint64_t resident_bytes,
                           proto::FrameStats& stats) {
  stats.cull_ms = static_cast<float>(frame.select_ms);
  stats.nodes_visible = static_cast<std::uint32_t>(st.nodes_visible);
  stats.stalls = static_cast<std::uint32_t>(st.stalls);
  stats.late_draws = static_cast<std::uint32_t>(frame.first_stalls > st.stalls ? frame.first_stalls - st.stalls : 0);
  const ooc::OocStats os = fetcher_.endFrame();
  stats.cache_hits = static_cast<std::uint32_t>(os.hits);
  stats.cache_misses = static_cast<std::uint32_t>(os.misses);
  stats.bytes_demand = os.demand_bytes_read;
  stats.bytes_prefetch = os.prefetch_bytes_read;
  stats.resident_bytes = resident_bytes;
  stats.visibility_ms = static_cast<float>(frame.select_ms);
  stats.fetch_wait_ms = static_cast<float>(frame.fetch_wait_ms + os.poll_wait_ms);
}

}  // namespace tessera
