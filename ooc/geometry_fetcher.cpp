// Fetch and prefetch threads over the geometry cache (geometry_fetcher.h),
// after iWalk's fetch and prefetch routines (000 ch. 4.4-4.5, figs. 4.4-4.5):
// one work queue served by a pool, demand requests first, prefetches only
// while no demand is pending and within a per-frame byte cap. Cost per
// request: O(1) amortized; a prefetch pick scans the prefetch queue past
// entries too large for what is left of the frame's cap.
#include "ooc/geometry_fetcher.h"

#include <algorithm>
#include <cassert>
#include <cstdio>

#include "common/clock.h"
#include "ooc/point_level.h"

namespace tessera::ooc {

GeometryFetcher::GeometryFetcher(const dataset::DatasetReader& reader, GeometryCache& cache,
                                 const FetcherSettings& settings)
    : reader_(reader), cache_(cache), settings_(settings) {
  assert(settings_.fetch_threads >= 1);
  cache_.setMemoryListener([this] { onMemoryReleased(); });
  threads_.reserve(settings_.fetch_threads);
  for (unsigned k = 0; k < settings_.fetch_threads; ++k) threads_.emplace_back([this] { worker(); });
}

GeometryFetcher::~GeometryFetcher() { stop(); }

bool GeometryFetcher::validKey(LevelKey key) const {
  const dataset::Hierarchy& h = reader_.hierarchy();
  return key.node < h.nodes.size() && key.level < h.nodes[key.node].level_count;
}

void GeometryFetcher::deliver(LevelKey key, FetchStatus status, bool hit, GeometryPin&& pin, std::string reason) {
  FetchResult r;
  r.key = key;
  r.status = status;
  r.hit = hit;
  r.pin = std::move(pin);
  r.reason = std::move(reason);
  ready_.push_back(std::move(r));
  ready_cv_.notify_all();
}

RequestOutcome GeometryFetcher::request(LevelKey key, Priority priority) {
  if (!validKey(key)) return RequestOutcome::NoSuchLevel;
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard lock(mutex_);
  if (stop_) return RequestOutcome::Stopped;
  const bool demand = priority == Priority::Demand;
  if (!demand) ++counters_.prefetch_requests;
  std::string reason;
  if (cache_.isBad(key, &reason)) {
    if (demand) deliver(key, FetchStatus::Bad, false, {}, std::move(reason));
    return RequestOutcome::Bad;
  }
  if (const auto it = pending_.find(key.packed()); it != pending_.end()) {
    Pending& p = it->second;
    if (!demand) return RequestOutcome::Merged;
    ++counters_.misses;
    ++counters_.merged;
    if (!p.deliver) p.deliver = true, p.demanded = now;
    if (p.where == Pending::Where::Queued && p.priority == Priority::Prefetch) {
      // Promote: the stale prefetch queue item is skipped by its old seq.
      p.priority = Priority::Demand;
      p.seq = next_seq_++;
      demand_.push_back({key, p.seq});
      --live_prefetches_;
      work_cv_.notify_one();
    }
    return RequestOutcome::Merged;
  }
  if (!demand) {
    if (cache_.touch(key)) {
      ++counters_.prefetch_hits;
      return RequestOutcome::Resident;
    }
    Pending p;
    p.priority = Priority::Prefetch;
    p.seq = next_seq_++;
    p.frame = frame_;
    pending_.emplace(key.packed(), p);
    prefetch_.push_back({key, p.seq});
    ++live_prefetches_;
    prefetch_blocked_ = false;
    work_cv_.notify_one();
    return RequestOutcome::Queued;
  }
  if (GeometryPin pin = cache_.tryPin(key)) {  // counted as a hit by the cache
    deliver(key, FetchStatus::Ready, true, std::move(pin), {});
    return RequestOutcome::Hit;
  }
  const dataset::LevelRecord& l = reader_.hierarchy().nodes[key.node].levels[key.level];
  const std::uint64_t need = residentChargeBytes(reader_.hierarchy(), key) + l.length;
  if (need > cache_.budgetBytes()) {
    ++counters_.refusals;
    deliver(key, FetchStatus::Refused, false, {},
            toString(key) + " needs " + std::to_string(need) + " bytes, more than the cache budget of " +
                std::to_string(cache_.budgetBytes()));
    return RequestOutcome::Refused;
  }
  ++counters_.misses;
  Pending p;
  p.priority = Priority::Demand;
  p.deliver = true;
  p.seq = next_seq_++;
  p.demanded = now;
  pending_.emplace(key.packed(), p);
  demand_.push_back({key, p.seq});
  work_cv_.notify_one();
  return RequestOutcome::Queued;
}

std::size_t GeometryFetcher::replacePrefetches(std::span<const LevelKey> keys) {
  {
    std::lock_guard lock(mutex_);
    for (const Item& item : prefetch_) {
      const auto it = pending_.find(item.key.packed());
      if (it == pending_.end() || it->second.seq != item.seq) continue;
      pending_.erase(it);
      ++counters_.prefetch_dropped;
    }
    prefetch_.clear();
    live_prefetches_ = 0;
  }
  std::size_t queued = 0;
  for (const LevelKey& k : keys) queued += request(k, Priority::Prefetch) == RequestOutcome::Queued ? 1 : 0;
  return queued;
}

void GeometryFetcher::cancelPrefetches() { replacePrefetches({}); }

std::size_t GeometryFetcher::poll(std::vector<FetchResult>& out, std::chrono::microseconds wait) {
  std::unique_lock lock(mutex_);
  if (ready_.empty() && wait.count() > 0 && !stop_) {
    const auto t0 = std::chrono::steady_clock::now();
    ready_cv_.wait_for(lock, wait, [&] { return !ready_.empty() || stop_; });
    counters_.poll_wait_ms += msSince(t0);
  }
  const std::size_t n = ready_.size();
  for (FetchResult& r : ready_) out.push_back(std::move(r));
  ready_.clear();
  return n;
}

void GeometryFetcher::beginFrame() {
  std::lock_guard lock(mutex_);
  ++frame_;
  prefetch_frame_bytes_ = 0;
  prefetch_blocked_ = false;
  std::deque<Item> kept;
  for (const Item& item : prefetch_) {
    const auto it = pending_.find(item.key.packed());
    if (it == pending_.end() || it->second.seq != item.seq) continue;
    if (frame_ - it->second.frame > settings_.prefetch_max_age_frames) {
      pending_.erase(it);
      --live_prefetches_;
      ++counters_.prefetch_dropped;
      continue;
    }
    kept.push_back(item);
  }
  prefetch_.swap(kept);
  work_cv_.notify_all();
}

OocStats GeometryFetcher::takeStats() {
  std::lock_guard lock(mutex_);
  OocStats s = counters_;
  counters_ = OocStats{};
  for (const auto& [packed, p] : pending_) {
    if (p.where == Pending::Where::Reading) continue;
    if (p.priority == Priority::Demand) ++s.queued_demand;
    else ++s.queued_prefetch;
  }
  cache_.takeStats(s);
  return s;
}

void GeometryFetcher::pause() {
  std::lock_guard lock(mutex_);
  paused_ = true;
}

void GeometryFetcher::resume() {
  {
    std::lock_guard lock(mutex_);
    paused_ = false;
  }
  work_cv_.notify_all();
}

bool GeometryFetcher::awaitingResults() {
  std::lock_guard lock(mutex_);
  if (!ready_.empty()) return true;
  return std::any_of(pending_.begin(), pending_.end(),
                     [](const auto& p) { return p.second.deliver && p.second.where != Pending::Where::Parked; });
}

bool GeometryFetcher::waitIdle(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return idle_cv_.wait_for(lock, timeout, [&] {
    return reading_ == 0 && logging_ == 0 && (paused_ || stop_ || (demand_.empty() && !prefetchEligible()));
  });
}

void GeometryFetcher::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
    demand_.clear();
    prefetch_.clear();
    parked_.clear();
    live_prefetches_ = 0;
    for (auto it = pending_.begin(); it != pending_.end();) {
      it = it->second.where == Pending::Where::Reading ? std::next(it) : pending_.erase(it);
    }
  }
  work_cv_.notify_all();
  ready_cv_.notify_all();
  idle_cv_.notify_all();
  for (std::thread& t : threads_) t.join();  // reads in flight finish and are committed
  threads_.clear();
  cache_.setMemoryListener(nullptr);  // returns once no call into this fetcher is running
  std::vector<FetchResult> unpolled;
  {
    std::lock_guard lock(mutex_);
    unpolled.swap(ready_);
  }
  // `unpolled` unpins here, with no fetcher lock held.
}

bool GeometryFetcher::prefetchEligible() const {
  return !prefetch_blocked_ && live_prefetches_ > 0 && demand_.empty() && parked_.empty() && demand_reading_ == 0;
}

void GeometryFetcher::unpark() {
  for (auto it = parked_.rbegin(); it != parked_.rend(); ++it) {
    const auto p = pending_.find(it->key.packed());
    if (p == pending_.end() || p->second.seq != it->seq) continue;
    p->second.where = Pending::Where::Queued;
    demand_.push_front(*it);
  }
  parked_.clear();
}

void GeometryFetcher::onMemoryReleased() {
  {
    std::lock_guard lock(mutex_);
    if (parked_.empty()) return;
    unpark();
  }
  work_cv_.notify_all();
}

bool GeometryFetcher::takeJob(Job& job) {
  while (!demand_.empty()) {
    const Item item = demand_.front();
    demand_.pop_front();
    const auto it = pending_.find(item.key.packed());
    if (it == pending_.end() || it->second.seq != item.seq) continue;
    return tryStart(item, it->second, job);
  }
  if (!prefetchEligible()) return false;
  const std::uint64_t cap = settings_.prefetch_bytes_per_frame;
  const dataset::Hierarchy& h = reader_.hierarchy();
  for (auto qi = prefetch_.begin(); qi != prefetch_.end();) {
    const auto it = pending_.find(qi->key.packed());
    if (it == pending_.end() || it->second.seq != qi->seq) {
      qi = prefetch_.erase(qi);
      continue;
    }
    const std::uint64_t length = h.nodes[qi->key.node].levels[qi->key.level].length;
    if (length > cap) {  // could never start: refuse rather than hold the queue
      pending_.erase(it);
      --live_prefetches_;
      ++counters_.prefetch_refusals;
      qi = prefetch_.erase(qi);
      continue;
    }
    if (prefetch_frame_bytes_ + length > cap) {
      ++qi;
      continue;
    }
    const Item item = *qi;
    prefetch_.erase(qi);
    --live_prefetches_;
    return tryStart(item, it->second, job);
  }
  prefetch_blocked_ = true;  // until the next beginFrame() or a new prefetch
  return false;
}

void GeometryFetcher::reservation(LevelKey key, std::uint64_t& charge_bytes, std::uint64_t& read_bytes) const {
  const dataset::Hierarchy& h = reader_.hierarchy();
  const dataset::LevelRecord& l = h.nodes[key.node].levels[key.level];
  charge_bytes = residentChargeBytes(h, key);
  read_bytes = l.length;
  const LevelDeriver& d = settings_.deriver;
  if (!d.derive) return;
  const std::uint64_t arrays = charge_bytes - kEntryOverheadBytes;
  charge_bytes += d.bound_bytes(l.vertex_count, l.triangle_count);
  if (!d.keep_geometry) charge_bytes -= arrays, read_bytes += arrays;
}

bool GeometryFetcher::tryStart(Item item, Pending& p, Job& job) {
  const LevelKey key = item.key;
  const dataset::LevelRecord& l = reader_.hierarchy().nodes[key.node].levels[key.level];
  const bool demand = p.priority == Priority::Demand;
  std::uint64_t charge_bytes = 0, read_bytes = 0;
  reservation(key, charge_bytes, read_bytes);
  switch (cache_.beginLoad(key, charge_bytes, read_bytes)) {
    case GeometryCache::Reserve::Reserved:
      p.where = Pending::Where::Reading;
      job = Job{key, p.priority, l.length};
      if (!demand) prefetch_frame_bytes_ += l.length;
      return true;
    case GeometryCache::Reserve::Resident:
      // Only if another loader filled it (not supported, see the header); serve it as a hit.
      if (p.deliver) {
        if (GeometryPin pin = cache_.tryPin(key)) {
          deliver(key, FetchStatus::Ready, true, std::move(pin), {});
        } else {
          p.seq = next_seq_++, p.where = Pending::Where::Queued, p.priority = Priority::Demand;
          demand_.push_back({key, p.seq});
          return false;
        }
      }
      pending_.erase(key.packed());
      return false;
    case GeometryCache::Reserve::Loading:
      assert(false && "GeometryFetcher must be the only loader of its cache");
      [[fallthrough]];
    case GeometryCache::Reserve::NoRoom:
      if (demand) {
        p.where = Pending::Where::Parked;
        if (!p.waited_for_memory) p.waited_for_memory = true, ++counters_.memory_waits;
        parked_.push_back(item);
      } else {
        ++counters_.prefetch_refusals;
        pending_.erase(key.packed());
      }
      return false;
    case GeometryCache::Reserve::Bad: {
      std::string reason;
      cache_.isBad(key, &reason);
      if (p.deliver) deliver(key, FetchStatus::Bad, false, {}, std::move(reason));
      pending_.erase(key.packed());
      return false;
    }
    case GeometryCache::Reserve::TooLarge:
      if (demand) ++counters_.refusals;
      else ++counters_.prefetch_refusals;
      if (p.deliver) {
        deliver(key, FetchStatus::Refused, false, {}, toString(key) + " is larger than the cache budget");
      }
      pending_.erase(key.packed());
      return false;
  }
  return false;
}

void GeometryFetcher::worker() {
  std::unique_lock lock(mutex_);
  for (;;) {
    work_cv_.wait(lock, [&] { return stop_ || (!paused_ && (!demand_.empty() || prefetchEligible())); });
    if (stop_) break;
    Job job;
    if (!takeJob(job)) {
      idle_cv_.notify_all();
      continue;
    }
    ++reading_;
    if (job.priority == Priority::Demand) ++demand_reading_;
    lock.unlock();

    if (settings_.on_read_start) settings_.on_read_start(job.key, job.priority);
    std::string error;
    dataset::NodeGeometry geometry;
    std::unique_ptr<const DerivedLevel> derived;
    bool ok = false;
    bool read_ok = false;
    {
      std::vector<std::uint8_t> raw;
      read_ok = reader_.readLevel(job.key.node, job.key.level, raw, error);
      if (reader_.hierarchy().isPoints()) {
        // A point level is kept as a derived level in place of triangle arrays.
        dataset::NodePoints points;
        ok = read_ok && dataset::DatasetReader::decodePointLevel(reader_.hierarchy(), job.key.node, job.key.level,
                                                                 raw.data(), raw.size(), points, error);
        if (ok) derived = std::make_unique<PointLevel>(std::move(points));
      } else {
        ok = read_ok && dataset::DatasetReader::decodeLevel(reader_.hierarchy(), job.key.node, job.key.level,
                                                            raw.data(), raw.size(), geometry, error);
      }
    }
    if (ok && settings_.deriver.derive) {
      derived = settings_.deriver.derive(job.key, geometry, error);
      ok = derived != nullptr;
      if (!ok) error = toString(job.key) + ": " + error;
      if (!settings_.deriver.keep_geometry) geometry = {};
    }

    lock.lock();
    finish(job, read_ok, ok, std::move(geometry), derived, error);
    // A derived level the cache did not take is released, and the log
    // line written, with no lock held (a release may wait for its device);
    // waitIdle() waits for both as well as for the read.
    if (derived || !error.empty()) {
      ++logging_;
      lock.unlock();
      derived.reset();
      if (!error.empty()) {
        if (settings_.log) settings_.log(error);
        else std::fprintf(stderr, "%s\n", error.c_str());
      }
      lock.lock();
      --logging_;
      idle_cv_.notify_all();
    }
  }
}

void GeometryFetcher::finish(const Job& job, bool read_ok, bool ok, dataset::NodeGeometry&& geometry,
                             std::unique_ptr<const DerivedLevel>& derived, std::string& error) {
  const LevelKey key = job.key;
  const auto it = pending_.find(key.packed());
  assert(it != pending_.end() && it->second.where == Pending::Where::Reading);
  Pending& p = it->second;
  if (read_ok) {
    if (job.priority == Priority::Demand) ++counters_.demand_reads, counters_.demand_bytes_read += job.length;
    else ++counters_.prefetch_reads, counters_.prefetch_bytes_read += job.length;
  }
  GeometryPin pin;
  if (ok) {
    // On failure the entry is gone.
    ok = cache_.commitLoad(key, std::move(geometry), derived, p.deliver, &pin, error);
  } else {
    cache_.abortLoad(key);
  }
  std::string log_line;
  if (ok) {
    if (p.deliver) deliver(key, FetchStatus::Ready, false, std::move(pin), {});
  } else {
    if (cache_.markBad(key, error)) {
      ++counters_.bad_levels;
      log_line = "geometry cache: " + toString(key) + " marked bad, not read again: " + error;
    }
    if (p.deliver) deliver(key, FetchStatus::Bad, false, {}, error);
  }
  if (p.deliver) {
    const double ms = msSince(p.demanded);
    ++counters_.demand_completions;
    counters_.fetch_wait_ms_total += ms;
    if (ms > counters_.fetch_wait_ms_max) counters_.fetch_wait_ms_max = ms;
  }
  --reading_;
  if (job.priority == Priority::Demand) --demand_reading_;
  pending_.erase(it);
  unpark();  // a read ending frees its read bytes, or all of its reservation
  work_cv_.notify_all();
  idle_cv_.notify_all();
  error = std::move(log_line);  // the caller logs it with no lock held
}

}  // namespace tessera::ooc
