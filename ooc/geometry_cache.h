// The geometry cache of a tile server (iWalk ch. 4.4): decoded levels of
// detail (dataset::NodeGeometry) keyed by (node, level), under a byte budget
// that is never exceeded, with least-recently-used eviction of entries that
// nobody is using. No GL: uploading to the GPU is the renderer's business; it
// holds a GeometryPin while it reads an entry.
//
// What is charged against the budget (all counts in bytes):
//   resident entry: the capacity of its four decoded arrays (positions 12 per
//     vertex, normals 4, colours 4, indices 4 per index) + kEntryOverheadBytes
//     for the entry record, its hash-map node and bucket;
//   entry being read: the same, computed from the hierarchy's vertex and
//     triangle counts before the read starts, + the stored payload bytes (the
//     read buffer), released when the entry becomes resident.
//   derived level (DerivedLevel, optional): what a loader made of the
//     decoded arrays (an Embree scene of the level), charged its own bytes();
//     a loader that keeps only the derived level is charged it and the
//     overhead, the arrays it decoded it from while it was read.
// Not charged: the decoder's scratch while a payload is decoded (decompressed
// body and quantized positions, two to three times the stored payload, one
// payload per fetch thread at a time), the hierarchy, and the bad-level
// records (a few dozen bytes each, at most one per level of the dataset).
//
// Entry states: loading (a reservation made by beginLoad, owned by one
// loader), resident and pinned (pin count > 0), resident and idle (on the
// LRU list). Only idle entries are evicted. When a new entry does not fit
// even after evicting every idle entry, beginLoad() returns NoRoom and
// changes nothing: the cache never exceeds its budget to make room. The
// GeometryFetcher makes demand requests wait for memory and refuses
// prefetches in that case.
//
// Threads: every member function may be called from any thread; one mutex
// guards the cache. A pinned entry's geometry is immutable and may be read
// without any lock for as long as the pin lives.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "dataset/dataset_format.h"
#include "dataset/payload_codec.h"
#include "ooc/level_key.h"
#include "ooc/ooc_stats.h"

namespace tessera::ooc {

namespace detail {
struct CacheEntry;  // defined in geometry_cache.cpp
}

// Fixed bytes charged per entry on top of its arrays; covers sizeof(Entry),
// its unordered_map node and bucket slot (checked by a static_assert).
constexpr std::uint64_t kEntryOverheadBytes = 256;

// Bytes the decoded arrays of a level with these counts take.
std::uint64_t decodedArrayBytes(std::uint64_t vertex_count, std::uint64_t triangle_count, bool has_normals,
                                bool has_colors);
// Bytes the arrays of `g` take (capacities, not sizes).
std::uint64_t decodedArrayBytes(const dataset::NodeGeometry& g);
// What a resident entry for `key` will be charged: decodedArrayBytes() of the
// hierarchy's counts + kEntryOverheadBytes. `key` must exist in `h`.
std::uint64_t residentChargeBytes(const dataset::Hierarchy& h, LevelKey key);

struct CacheSettings {
  std::uint64_t budget_bytes = 256ull << 20;  // iWalk used 256 MB
  // Verify every invariant (byte sums, budget, LRU membership) after every
  // change, O(entries) each time; violations are counted (invariantViolations).
  // For tests.
  bool check_invariants = false;
};

class GeometryCache;

// What a loader may make of a level's decoded arrays and keep in the cache
// with them or in their place (an acceleration structure for a ray tracer):
// immutable once made, charged bytes() for as long as it is resident.
class DerivedLevel {
 public:
  virtual ~DerivedLevel() = default;
  virtual std::uint64_t bytes() const = 0;
};

// A pin on one resident entry: while it lives, the entry is not evicted and
// geometry() stays valid and unchanged. Move-only; destroying or reset()ting
// it unpins. Pins may be created, moved and destroyed on any thread, and
// must all be gone before their cache is destroyed.
class GeometryPin {
 public:
  GeometryPin() = default;
  GeometryPin(GeometryPin&& other) noexcept { *this = std::move(other); }
  GeometryPin& operator=(GeometryPin&& other) noexcept;
  GeometryPin(const GeometryPin&) = delete;
  GeometryPin& operator=(const GeometryPin&) = delete;
  ~GeometryPin() { reset(); }

  explicit operator bool() const { return entry_ != nullptr; }
  // Only on a non-empty pin. geometry() is empty when the loader kept only
  // a derived level; derived() is null when it made none.
  const dataset::NodeGeometry& geometry() const;
  const DerivedLevel* derived() const;
  LevelKey key() const;
  void reset();

 private:
  friend class GeometryCache;
  GeometryPin(GeometryCache* cache, detail::CacheEntry* entry) : cache_(cache), entry_(entry) {}
  GeometryCache* cache_ = nullptr;
  detail::CacheEntry* entry_ = nullptr;
};

class GeometryCache {
 public:
  explicit GeometryCache(const CacheSettings& settings);
  // Asserts that no pin and no load is outstanding.
  ~GeometryCache();
  GeometryCache(const GeometryCache&) = delete;
  GeometryCache& operator=(const GeometryCache&) = delete;

  // ---- use -----------------------------------------------------------------
  // Pins `key` and makes it the most recently used when it is resident
  // (counted as a hit); otherwise returns an empty pin and counts nothing.
  GeometryPin tryPin(LevelKey key);
  // Makes a resident, idle `key` the most recently used; false when not resident.
  bool touch(LevelKey key);
  bool isResident(LevelKey key) const;
  // True once markBad() was called for `key`; `reason` gets the message.
  bool isBad(LevelKey key, std::string* reason = nullptr) const;

  // ---- loading (one loader per key; GeometryFetcher is the loader) --------
  enum class Reserve {
    Reserved,  // a loading entry now holds `charge_bytes + read_bytes`; the caller must commit or abort it
    Resident,  // already resident: nothing reserved
    Loading,   // another loader holds it: nothing reserved
    Bad,       // marked bad: nothing reserved
    NoRoom,    // does not fit even after evicting every idle entry: nothing evicted, nothing reserved
    TooLarge,  // charge_bytes + read_bytes exceeds the whole budget
  };
  // Reserves room for a level that will be charged `charge_bytes` once
  // resident (residentChargeBytes) and needs `read_bytes` more while read,
  // evicting least recently used idle entries as needed.
  Reserve beginLoad(LevelKey key, std::uint64_t charge_bytes, std::uint64_t read_bytes);
  // Turns the loading entry into a resident one holding `geometry` (shrunk to
  // fit first), releasing the read bytes. With `pin`, returns it pinned (not
  // on the LRU list); otherwise idle. Fails, aborting the load, when the
  // arrays take more than the reserved charge (a hierarchy that lies).
  bool commitLoad(LevelKey key, dataset::NodeGeometry&& geometry, bool pin, GeometryPin* out, std::string& error) {
    std::unique_ptr<const DerivedLevel> none;
    return commitLoad(key, std::move(geometry), none, pin, out, error);
  }
  // The same with a derived level kept beside `geometry` (which may be
  // empty), charged the arrays, derived->bytes() and the overhead. Takes
  // `derived` only on success: on failure the caller still holds it.
  bool commitLoad(LevelKey key, dataset::NodeGeometry&& geometry, std::unique_ptr<const DerivedLevel>& derived,
                  bool pin, GeometryPin* out, std::string& error);
  // Drops the loading entry and its reservation.
  void abortLoad(LevelKey key);
  // Records that `key` cannot be loaded; the first reason is kept. Returns
  // true the first time for this key.
  bool markBad(LevelKey key, const std::string& reason);

  // Called with no cache lock held, after an unpin made an entry idle, but
  // only when some beginLoad() returned NoRoom since the listener last ran.
  // Set or clear it while no other thread may be unpinning, or accept that
  // a call in progress finishes first: setMemoryListener waits for it.
  void setMemoryListener(std::function<void()> listener);

  // ---- state ---------------------------------------------------------------
  std::uint64_t budgetBytes() const { return budget_bytes_; }
  std::uint64_t residentBytes() const;       // resident entries
  std::uint64_t accountedBytes() const;      // resident + loading: never > budgetBytes()
  std::uint64_t peakAccountedBytes() const;  // since construction
  std::size_t entryCount() const;            // resident entries
  std::size_t pinnedCount() const;
  std::size_t loadingCount() const;
  // Adds the cache's counters to `stats`, sets its gauges, and resets the
  // counters and the interval peak.
  void takeStats(OocStats& stats);

  // Checks every invariant now; returns "" or the first violation found.
  std::string checkInvariants() const;
  std::uint64_t invariantViolations() const { return invariant_violations_.load(); }
  std::string firstViolation() const;

 private:
  friend class GeometryPin;
  using Entry = detail::CacheEntry;

  void unpin(Entry* e);
  void lruPushBack(Entry* e);  // most recently used at the back
  void lruRemove(Entry* e);
  void evict(Entry* e, std::vector<std::unique_ptr<Entry>>& evicted);  // appends the entry for release after the lock
  void noteChange();  // peak tracking and the optional invariant check; lock held
  std::string checkLocked() const;

  const std::uint64_t budget_bytes_;
  const bool check_invariants_;

  mutable std::mutex mutex_;
  std::unordered_map<std::uint64_t, std::unique_ptr<Entry>> entries_;
  std::unordered_map<std::uint64_t, std::string> bad_;
  Entry* lru_head_ = nullptr;  // least recently used idle entry
  Entry* lru_tail_ = nullptr;
  std::uint64_t resident_bytes_ = 0;
  std::uint64_t reserved_bytes_ = 0;
  std::uint64_t peak_bytes_ = 0;
  std::uint64_t interval_peak_bytes_ = 0;
  std::size_t resident_count_ = 0, pinned_count_ = 0, loading_count_ = 0;
  bool memory_wanted_ = false;
  // counters since the last takeStats()
  std::uint64_t hits_ = 0, evictions_ = 0, evicted_bytes_ = 0;

  std::atomic<std::uint64_t> invariant_violations_{0};
  std::string first_violation_;  // guarded by mutex_

  std::mutex listener_mutex_;  // held while the listener runs; taken before any fetcher lock
  std::function<void()> listener_;
};

}  // namespace tessera::ooc
