// The fetch threads of a tile server (iWalk ch. 4.4-4.6): a pool that reads
// levels of detail from a DatasetReader into a GeometryCache on behalf of the
// render loop, demand requests before prefetches, with a per-frame byte cap
// on prefetching and a ready queue of results.
//
// Per frame, the render loop (one thread) does:
//   fetcher.beginFrame();                         // fresh prefetch allowance
//   for each node level the selection wants:
//     if (GeometryPin p = cache.tryPin(key)) draw(p);     // resident: a hit
//     else { fetcher.request(key, Priority::Demand); draw a coarser level; }
//   fetcher.poll(results, wait);                  // pins of levels that arrived
//   ... draw or upload them, then drop the pins ...
//   OocStats s = fetcher.endFrame();              // counters of this frame
// and a look-ahead thread calls replacePrefetches() with what predicted
// cameras would see, most likely first.
//
// Requests:
// - Demand: a resident level is pinned and put in the ready queue at once,
//   on the caller's thread (no fetch thread involved). Otherwise the request
//   is queued, or merged with the pending request for the same level (queued
//   prefetches are promoted); a fetch thread reserves room in the cache and
//   reads it. When the cache has no room because every entry is pinned or
//   being read, the request WAITS for memory (it is parked, holding no
//   thread, and retried when a pin is released or a read ends; counted in
//   memory_waits). A level whose charge alone exceeds the budget is REFUSED
//   (FetchStatus::Refused, counted in refusals). Each pending level gives one
//   result in the ready queue however many demand requests were merged into it.
// - Prefetch: ignored when resident (its LRU position is refreshed), when
//   pending, or when bad. A fetch thread starts a prefetch only while no
//   demand request is queued, parked or being read, and only when its stored
//   bytes fit in what is left of the frame's cap (prefetch_bytes_per_frame,
//   counted from beginFrame() to the next); one larger than the whole cap is
//   refused, as is one for which the cache has no room (never waits).
//   Queued prefetches are dropped by replacePrefetches(), cancelPrefetches()
//   and by age; reads already started finish. A prefetch produces no result
//   unless a demand request was merged into it.
// - With a LevelDeriver, a fetch thread makes the derived level right after
//   decoding; the cache reserves its bound and the decoded arrays (which it
//   is made from) while the level is read.
// - A level that fails to load (read error, checksum mismatch, decode
//   failure, a derived level that cannot be made) is marked bad in the cache once, logged once with the node,
//   level, pack file and byte offset, and never read again: later demand
//   requests get FetchStatus::Bad at once, so the caller draws a coarser level.
//
// Threads and ownership: the reader and the cache are borrowed and must
// outlive the fetcher. request(), replacePrefetches(), cancelPrefetches(),
// poll(), beginFrame(), endFrame() and takeStats() may be called from any
// thread. Pins returned by poll() belong to the caller. The fetcher never
// calls back into the caller except through FetcherSettings::log and
// on_read_start, from fetch threads, with no lock held.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "dataset/dataset_reader.h"
#include "ooc/geometry_cache.h"
#include "ooc/level_key.h"
#include "ooc/ooc_stats.h"

namespace tessera::ooc {

enum class Priority : std::uint8_t { Demand, Prefetch };

enum class FetchStatus : std::uint8_t {
  Ready,    // pin holds the level
  Bad,      // the level cannot be loaded; reason says why (file, offset)
  Refused,  // the level alone is larger than the cache budget
};

struct FetchResult {
  LevelKey key;
  FetchStatus status = FetchStatus::Ready;
  bool hit = false;    // resident when requested: no read
  GeometryPin pin;     // non-empty exactly when status == Ready
  std::string reason;  // for Bad and Refused
};

// What request() did, decided on the caller's thread.
enum class RequestOutcome : std::uint8_t {
  Hit,          // demand: resident, a pinned result is in the ready queue
  Queued,       // a new pending request
  Merged,       // joined the pending request for this level
  Resident,     // prefetch: already resident, LRU position refreshed
  Bad,          // marked bad (a demand request also gets a Bad result)
  Refused,      // demand: larger than the budget (a Refused result is queued)
  NoSuchLevel,  // the node or level is not in the hierarchy (nothing queued)
  Stopped,      // stop() was called
};

// What the fetch threads make of each level once decoded, kept in the cache
// in place of its arrays (or beside them): an Embree scene for the ray-traced
// tiles. Set both functions or neither.
struct LevelDeriver {
  // The most bytes() the derived level of a level with these counts may
  // take: reserved in the cache before its read starts. A derived level
  // over it fails the level (it is marked bad).
  std::function<std::uint64_t(std::uint64_t vertices, std::uint64_t triangles)> bound_bytes;
  // Runs on a fetch thread with no lock held. Null with `error`: the level
  // is marked bad, as for a payload that does not decode.
  std::function<std::unique_ptr<const DerivedLevel>(LevelKey key, const dataset::NodeGeometry& geometry,
                                                    std::string& error)>
      derive;
  // Keeps the decoded arrays as well (charged too).
  bool keep_geometry = false;
};

struct FetcherSettings {
  unsigned fetch_threads = 4;  // iWalk used 8 for fetches and 1 for prefetches on one disk
  // Stored payload bytes that prefetch reads may start between two beginFrame()s (000 ch. 4.6: 2 MB).
  std::uint64_t prefetch_bytes_per_frame = 2ull << 20;
  // A queued prefetch is dropped at the beginFrame() that makes it older than this many frames.
  std::uint32_t prefetch_max_age_frames = 2;
  // Receives one line per level marked bad; default: stderr.
  std::function<void(const std::string&)> log;
  // Called on a fetch thread just before each read, with no lock held (tracing, tests).
  std::function<void(LevelKey, Priority)> on_read_start;
  // Empty: the cache keeps the decoded arrays.
  LevelDeriver deriver;
};

class GeometryFetcher {
 public:
  // Starts the fetch threads. `reader` must be open.
  GeometryFetcher(const dataset::DatasetReader& reader, GeometryCache& cache, const FetcherSettings& settings);
  // stop()
  ~GeometryFetcher();
  GeometryFetcher(const GeometryFetcher&) = delete;
  GeometryFetcher& operator=(const GeometryFetcher&) = delete;

  RequestOutcome request(LevelKey key, Priority priority);
  // Drops every queued (not yet started) prefetch and queues `keys` in their
  // order, most likely first. Returns how many were queued.
  std::size_t replacePrefetches(std::span<const LevelKey> keys);
  void cancelPrefetches();

  // Moves every result in the ready queue to the end of `out`; when there is
  // none, waits up to `wait` for one (the time blocked counts as
  // poll_wait_ms). Returns the number moved.
  std::size_t poll(std::vector<FetchResult>& out, std::chrono::microseconds wait = std::chrono::microseconds(0));

  // Opens the next frame's prefetch allowance and ages queued prefetches.
  void beginFrame();
  // What the cache is charged for `key` once resident, as the fetch threads
  // reserve it (with a deriver: its bound and the overhead). `key` must exist.
  std::uint64_t residentCharge(LevelKey key) const {
    std::uint64_t charge_bytes = 0, read_bytes = 0;
    reservation(key, charge_bytes, read_bytes);
    return charge_bytes;
  }
  // takeStats(): the counters since the previous call, and the gauges now.
  OocStats endFrame() { return takeStats(); }
  OocStats takeStats();

  // While paused, fetch threads start no new read (reads in flight finish);
  // requests still queue, merge and hit. Used to stage work, e.g. in tests.
  void pause();
  void resume();
  // Waits until no read is in flight and nothing queued can start now
  // (queues empty, or only prefetches over this frame's cap, or paused),
  // and every finished read's log line has been handed to the log.
  // False on timeout.
  bool waitIdle(std::chrono::milliseconds timeout);
  // True while a demand request has a result on its way: one not yet
  // polled, or a level a demand asked for that is queued or being read. A
  // level parked for memory does not count (it moves only when a pin is
  // released, as waitIdle() also takes it). False: poll() finds nothing more
  // until the next request or released pin.
  bool awaitingResults();

  // Stops taking work, drops everything queued, waits for reads in flight to
  // finish (they are committed to the cache), joins the threads and releases
  // the pins of unpolled results. Idempotent; request() then returns Stopped.
  void stop();

 private:
  struct Pending {
    Priority priority = Priority::Prefetch;  // queue it is in, or that started its read
    enum class Where : std::uint8_t { Queued, Parked, Reading } where = Where::Queued;
    bool deliver = false;  // a demand request wants a result
    bool waited_for_memory = false;
    std::uint64_t seq = 0;    // matches the live queue item
    std::uint64_t frame = 0;  // frame a prefetch was queued in
    std::chrono::steady_clock::time_point demanded;
  };
  struct Item {
    LevelKey key;
    std::uint64_t seq;
  };
  struct Job {
    LevelKey key;
    Priority priority;
    std::uint32_t length;
  };

  void worker();
  bool takeJob(Job& job);                          // lock held
  bool tryStart(Item item, Pending& p, Job& job);  // lock held
  // Lock held. `derived` is moved into the cache on success; on failure it
  // is left to the caller, to release with no lock held.
  void finish(const Job& job, bool read_ok, bool ok, dataset::NodeGeometry&& g,
              std::unique_ptr<const DerivedLevel>& derived, std::string& error);
  // What the cache reserves for `key`: its resident charge and, while read, its extra bytes.
  void reservation(LevelKey key, std::uint64_t& charge_bytes, std::uint64_t& read_bytes) const;
  bool prefetchEligible() const;  // lock held
  void unpark();                  // lock held
  void onMemoryReleased();
  void deliver(LevelKey key, FetchStatus status, bool hit, GeometryPin&& pin, std::string reason);  // lock held
  bool validKey(LevelKey key) const;

  const dataset::DatasetReader& reader_;
  GeometryCache& cache_;
  const FetcherSettings settings_;

  std::mutex mutex_;                  // lock order: cache listener lock, then this, then the cache's own lock
  std::condition_variable work_cv_;   // fetch threads
  std::condition_variable ready_cv_;  // poll()
  std::condition_variable idle_cv_;   // waitIdle()
  std::unordered_map<std::uint64_t, Pending> pending_;
  std::deque<Item> demand_;
  std::deque<Item> prefetch_;
  std::vector<Item> parked_;
  std::vector<FetchResult> ready_;
  std::uint64_t next_seq_ = 1;
  std::uint64_t frame_ = 0;
  std::uint64_t prefetch_frame_bytes_ = 0;
  bool prefetch_blocked_ = false;  // nothing queued fits this frame's remaining cap
  unsigned demand_reading_ = 0;
  unsigned reading_ = 0;
  unsigned logging_ = 0;  // finished reads whose log line or release a fetch thread is doing, no lock held
  bool paused_ = false;
  bool stop_ = false;
  std::size_t live_prefetches_ = 0;  // queued prefetch entries in pending_
  OocStats counters_;                // fetcher's counters since the last takeStats()
  std::vector<std::thread> threads_;
};

}  // namespace tessera::ooc
