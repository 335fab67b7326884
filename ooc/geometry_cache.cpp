// Geometry cache (geometry_cache.h): a byte-budgeted map of decoded levels
// with an intrusive LRU list of idle entries and per-entry pin counts, after
// iWalk's buffer-cache scheme (000 ch. 4.4-4.5, figs. 4.4-4.6) with variable
// sized entries. Cost: O(1) per pin, unpin and touch; O(evicted entries) per
// beginLoad; O(entries) per change only with check_invariants.
#include "ooc/geometry_cache.h"
#include "ooc/point_level.h"

#include <cassert>
#include <cstdio>

namespace tessera::ooc {

namespace detail {
struct CacheEntry {
  enum class State : std::uint8_t { Loading, Resident };
  LevelKey key;
  State state = State::Loading;
  std::uint32_t pins = 0;
  bool in_lru = false;
  std::uint64_t charge_bytes = 0;  // resident charge (reserved charge while loading)
  std::uint64_t read_bytes = 0;    // extra reservation while loading
  CacheEntry* lru_prev = nullptr;
  CacheEntry* lru_next = nullptr;
  dataset::NodeGeometry geometry;
  std::unique_ptr<const DerivedLevel> derived;
};
}  // namespace detail

// The entry record plus an unordered_map node (next pointer, cached hash,
// key, unique_ptr) and a bucket pointer must fit in the fixed overhead.
static_assert(sizeof(detail::CacheEntry) + 4 * sizeof(void*) + 2 * sizeof(std::uint64_t) <= kEntryOverheadBytes);

using State = detail::CacheEntry::State;

std::uint64_t decodedArrayBytes(std::uint64_t vertex_count, std::uint64_t triangle_count, bool has_normals,
                                bool has_colors) {
  std::uint64_t per_vertex = sizeof(glm::vec3);
  if (has_normals) per_vertex += sizeof(std::uint32_t);
  if (has_colors) per_vertex += sizeof(Rgba8);
  return vertex_count * per_vertex + triangle_count * 3 * sizeof(std::uint32_t);
}

std::uint64_t decodedArrayBytes(const dataset::NodeGeometry& g) {
  return g.positions.capacity() * sizeof(glm::vec3) + g.normals.capacity() * sizeof(std::uint32_t) +
         g.colors.capacity() * sizeof(Rgba8) + g.indices.capacity() * sizeof(std::uint32_t);
}

std::uint64_t residentChargeBytes(const dataset::Hierarchy& h, LevelKey key) {
  assert(key.node < h.nodes.size() && key.level < h.nodes[key.node].level_count);
  const dataset::LevelRecord& l = h.nodes[key.node].levels[key.level];
  if (h.isPoints()) return pointArrayBytes(l.vertex_count, h) + kEntryOverheadBytes;
  return decodedArrayBytes(l.vertex_count, l.triangle_count, h.hasNormals(), h.hasColors()) + kEntryOverheadBytes;
}

std::uint64_t pointArrayBytes(std::uint64_t points, const dataset::Hierarchy& h) {
  std::uint64_t per_point = sizeof(glm::vec3) + 2 * sizeof(float);
  if (h.hasNormals()) per_point += sizeof(std::uint32_t);
  if (h.hasColors()) per_point += sizeof(Rgba8);
  if (h.hasScalars()) per_point += sizeof(float);
  return points * per_point;
}

std::uint64_t PointLevel::bytes() const {
  const dataset::NodePoints& p = points_;
  return p.positions.capacity() * sizeof(glm::vec3) + (p.radii.capacity() + p.weights.capacity()) * sizeof(float) +
         p.normals.capacity() * sizeof(std::uint32_t) + p.colors.capacity() * sizeof(Rgba8) +
         p.scalars.capacity() * sizeof(float);
}

namespace {

// What a resident entry holding these is charged.
std::uint64_t entryCharge(const dataset::NodeGeometry& geometry, const DerivedLevel* derived) {
  return decodedArrayBytes(geometry) + (derived ? derived->bytes() : 0) + kEntryOverheadBytes;
}

}  // namespace

// ---- GeometryPin ------------------------------------------------------------

GeometryPin& GeometryPin::operator=(GeometryPin&& other) noexcept {
  if (this != &other) {
    reset();
    cache_ = other.cache_, entry_ = other.entry_;
    other.cache_ = nullptr, other.entry_ = nullptr;
  }
  return *this;
}

const dataset::NodeGeometry& GeometryPin::geometry() const {
  assert(entry_ != nullptr);
  return entry_->geometry;
}

const DerivedLevel* GeometryPin::derived() const {
  assert(entry_ != nullptr);
  return entry_->derived.get();
}

LevelKey GeometryPin::key() const {
  assert(entry_ != nullptr);
  return entry_->key;
}

void GeometryPin::reset() {
  if (entry_ == nullptr) return;
  GeometryCache* cache = cache_;
  detail::CacheEntry* entry = entry_;
  cache_ = nullptr, entry_ = nullptr;
  cache->unpin(entry);
}

// ---- GeometryCache ------------------------------------------------------------

GeometryCache::GeometryCache(const CacheSettings& settings)
    : budget_bytes_(settings.budget_bytes), check_invariants_(settings.check_invariants) {}

GeometryCache::~GeometryCache() {
  // Outstanding pins would dangle; loads in flight would write into freed memory.
  assert(pinned_count_ == 0 && "every GeometryPin must be released before its cache is destroyed");
  assert(loading_count_ == 0 && "every load must be committed or aborted before its cache is destroyed");
}

void GeometryCache::lruPushBack(Entry* e) {
  assert(!e->in_lru);
  e->lru_prev = lru_tail_, e->lru_next = nullptr;
  if (lru_tail_) lru_tail_->lru_next = e;
  else lru_head_ = e;
  lru_tail_ = e;
  e->in_lru = true;
}

void GeometryCache::lruRemove(Entry* e) {
  assert(e->in_lru);
  if (e->lru_prev) e->lru_prev->lru_next = e->lru_next;
  else lru_head_ = e->lru_next;
  if (e->lru_next) e->lru_next->lru_prev = e->lru_prev;
  else lru_tail_ = e->lru_prev;
  e->lru_prev = e->lru_next = nullptr;
  e->in_lru = false;
}

void GeometryCache::evict(Entry* e, std::vector<std::unique_ptr<Entry>>& evicted) {
  assert(e->state == State::Resident && e->pins == 0);
  lruRemove(e);
  resident_bytes_ -= e->charge_bytes;
  --resident_count_;
  ++evictions_;
  evicted_bytes_ += e->charge_bytes;
  const auto it = entries_.find(e->key.packed());
  evicted.push_back(std::move(it->second));
  entries_.erase(it);
}

void GeometryCache::noteChange() {
  const std::uint64_t now = resident_bytes_ + reserved_bytes_;
  if (now > peak_bytes_) peak_bytes_ = now;
  if (now > interval_peak_bytes_) interval_peak_bytes_ = now;
  if (!check_invariants_) return;
  std::string why = checkLocked();
  if (!why.empty()) {
    if (invariant_violations_.fetch_add(1) == 0) first_violation_ = why;
    std::fprintf(stderr, "geometry cache: invariant violated: %s\n", why.c_str());
  }
}

GeometryPin GeometryCache::tryPin(LevelKey key) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(key.packed());
  if (it == entries_.end() || it->second->state != State::Resident) return {};
  Entry* e = it->second.get();
  if (e->pins == 0) {
    lruRemove(e);
    ++pinned_count_;
  }
  ++e->pins;
  ++hits_;
  noteChange();
  return GeometryPin(this, e);
}

void GeometryCache::unpin(Entry* e) {
  bool notify = false;
  {
    std::lock_guard lock(mutex_);
    assert(e->state == State::Resident && e->pins > 0);
    if (--e->pins == 0) {
      --pinned_count_;
      lruPushBack(e);  // released entries are the most recently used
      notify = memory_wanted_;
      memory_wanted_ = false;
    }
    noteChange();
  }
  if (notify) {
    std::lock_guard lock(listener_mutex_);
    if (listener_) listener_();
  }
}

bool GeometryCache::touch(LevelKey key) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(key.packed());
  if (it == entries_.end() || it->second->state != State::Resident) return false;
  Entry* e = it->second.get();
  if (e->in_lru) {
    lruRemove(e);
    lruPushBack(e);
  }
  return true;
}

bool GeometryCache::isResident(LevelKey key) const {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(key.packed());
  return it != entries_.end() && it->second->state == State::Resident;
}

bool GeometryCache::isBad(LevelKey key, std::string* reason) const {
  std::lock_guard lock(mutex_);
  const auto it = bad_.find(key.packed());
  if (it == bad_.end()) return false;
  if (reason) *reason = it->second;
  return true;
}

GeometryCache::Reserve GeometryCache::beginLoad(LevelKey key, std::uint64_t charge_bytes, std::uint64_t read_bytes) {
  // Freed after the lock: releasing a derived level may wait (an Embree
  // scene's release waits for a build in progress on its device).
  std::vector<std::unique_ptr<Entry>> evicted;
  std::lock_guard lock(mutex_);
  if (bad_.count(key.packed())) return Reserve::Bad;
  const auto it = entries_.find(key.packed());
  if (it != entries_.end()) return it->second->state == State::Resident ? Reserve::Resident : Reserve::Loading;
  const std::uint64_t need = charge_bytes + read_bytes;
  if (need > budget_bytes_) return Reserve::TooLarge;
  // Would evicting every idle entry make room? Decide before evicting any.
  std::uint64_t idle_bytes = 0;
  const std::uint64_t used = resident_bytes_ + reserved_bytes_;
  if (used + need > budget_bytes_) {
    for (Entry* e = lru_head_; e && used - idle_bytes + need > budget_bytes_; e = e->lru_next) {
      idle_bytes += e->charge_bytes;
    }
    if (used - idle_bytes + need > budget_bytes_) {
      memory_wanted_ = true;
      return Reserve::NoRoom;
    }
    while (resident_bytes_ + reserved_bytes_ + need > budget_bytes_) evict(lru_head_, evicted);
  }
  auto e = std::make_unique<Entry>();
  e->key = key;
  e->state = State::Loading;
  e->charge_bytes = charge_bytes;
  e->read_bytes = read_bytes;
  reserved_bytes_ += need;
  ++loading_count_;
  entries_.emplace(key.packed(), std::move(e));
  noteChange();
  return Reserve::Reserved;
}

bool GeometryCache::commitLoad(LevelKey key, dataset::NodeGeometry&& geometry,
                               std::unique_ptr<const DerivedLevel>& derived, bool pin, GeometryPin* out,
                               std::string& error) {
  geometry.positions.shrink_to_fit();
  geometry.normals.shrink_to_fit();
  geometry.colors.shrink_to_fit();
  geometry.indices.shrink_to_fit();
  const std::uint64_t charge = entryCharge(geometry, derived.get());
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(key.packed());
  assert(it != entries_.end() && it->second->state == State::Loading);
  Entry* e = it->second.get();
  reserved_bytes_ -= e->charge_bytes + e->read_bytes;
  --loading_count_;
  if (charge > e->charge_bytes) {
    error = toString(key) + ": " + (derived ? "the decoded arrays and the level derived from them" : "decoded arrays") +
            " take " + std::to_string(charge) + " bytes with overhead, the hierarchy's counts allow " +
            std::to_string(e->charge_bytes);
    entries_.erase(it);
    noteChange();
    return false;  // `derived` stays the caller's
  }
  e->geometry = std::move(geometry);
  e->derived = std::move(derived);
  e->charge_bytes = charge;
  e->read_bytes = 0;
  e->state = State::Resident;
  resident_bytes_ += charge;
  ++resident_count_;
  if (pin) {
    e->pins = 1;
    ++pinned_count_;
    assert(out != nullptr && !*out);  // replacing a live pin would unpin under the lock
    *out = GeometryPin(this, e);
  } else {
    lruPushBack(e);
  }
  noteChange();
  return true;
}

void GeometryCache::abortLoad(LevelKey key) {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(key.packed());
  assert(it != entries_.end() && it->second->state == State::Loading);
  reserved_bytes_ -= it->second->charge_bytes + it->second->read_bytes;
  --loading_count_;
  entries_.erase(it);
  noteChange();
}

bool GeometryCache::markBad(LevelKey key, const std::string& reason) {
  std::lock_guard lock(mutex_);
  return bad_.emplace(key.packed(), reason).second;
}

void GeometryCache::setMemoryListener(std::function<void()> listener) {
  std::lock_guard lock(listener_mutex_);
  listener_ = std::move(listener);
}

std::uint64_t GeometryCache::residentBytes() const {
  std::lock_guard lock(mutex_);
  return resident_bytes_;
}

std::uint64_t GeometryCache::accountedBytes() const {
  std::lock_guard lock(mutex_);
  return resident_bytes_ + reserved_bytes_;
}

std::uint64_t GeometryCache::peakAccountedBytes() const {
  std::lock_guard lock(mutex_);
  return peak_bytes_;
}

std::size_t GeometryCache::entryCount() const {
  std::lock_guard lock(mutex_);
  return resident_count_;
}

std::size_t GeometryCache::pinnedCount() const {
  std::lock_guard lock(mutex_);
  return pinned_count_;
}

std::size_t GeometryCache::loadingCount() const {
  std::lock_guard lock(mutex_);
  return loading_count_;
}

void GeometryCache::takeStats(OocStats& s) {
  std::lock_guard lock(mutex_);
  s.hits += hits_;
  s.evictions += evictions_;
  s.evicted_bytes += evicted_bytes_;
  s.budget_bytes = budget_bytes_;
  s.resident_bytes = resident_bytes_;
  s.reserved_bytes = reserved_bytes_;
  s.peak_accounted_bytes = interval_peak_bytes_;
  s.entries = resident_count_;
  s.pinned_entries = pinned_count_;
  s.loading_entries = loading_count_;
  hits_ = evictions_ = evicted_bytes_ = 0;
  interval_peak_bytes_ = resident_bytes_ + reserved_bytes_;
}

std::string GeometryCache::checkInvariants() const {
  std::lock_guard lock(mutex_);
  return checkLocked();
}

std::string GeometryCache::firstViolation() const {
  std::lock_guard lock(mutex_);
  return first_violation_;
}

std::string GeometryCache::checkLocked() const {
  std::uint64_t resident = 0, reserved = 0;
  std::size_t n_resident = 0, n_pinned = 0, n_loading = 0, n_idle = 0;
  for (const auto& [packed, e] : entries_) {
    if (e->key.packed() != packed) return toString(e->key) + " is filed under another key";
    if (e->state == State::Loading) {
      ++n_loading;
      reserved += e->charge_bytes + e->read_bytes;
      if (e->in_lru || e->pins != 0) return toString(e->key) + " is loading but idle or pinned";
      continue;
    }
    ++n_resident;
    resident += e->charge_bytes;
    if (e->read_bytes != 0) return toString(e->key) + " is resident with read bytes reserved";
    if (entryCharge(e->geometry, e->derived.get()) != e->charge_bytes) {
      return toString(e->key) + " is charged " + std::to_string(e->charge_bytes) + " bytes but holds " +
             std::to_string(entryCharge(e->geometry, e->derived.get()));
    }
    if (e->pins > 0) {
      ++n_pinned;
      if (e->in_lru) return toString(e->key) + " is pinned and on the LRU list";
    } else {
      ++n_idle;
      if (!e->in_lru) return toString(e->key) + " is idle and not on the LRU list";
    }
  }
  std::size_t n_lru = 0;
  for (const Entry* e = lru_head_; e; e = e->lru_next) {
    if (++n_lru > entries_.size()) return "the LRU list has a cycle";
    if (e->lru_next && e->lru_next->lru_prev != e) return "the LRU list is broken after " + toString(e->key);
  }
  if (n_lru != n_idle)
    return "the LRU list holds " + std::to_string(n_lru) + " entries, " + std::to_string(n_idle) + " are idle";
  if (resident != resident_bytes_ || reserved != reserved_bytes_) {
    return "byte totals drifted: resident " + std::to_string(resident_bytes_) + " (entries sum to " +
           std::to_string(resident) + "), reserved " + std::to_string(reserved_bytes_) + " (entries sum to " +
           std::to_string(reserved) + ")";
  }
  if (n_resident != resident_count_ || n_pinned != pinned_count_ || n_loading != loading_count_) {
    return "entry counts drifted";
  }
  if (resident + reserved > budget_bytes_) {
    return "over budget: " + std::to_string(resident + reserved) + " bytes accounted, budget " +
           std::to_string(budget_bytes_);
  }
  return {};
}

}  // namespace tessera::ooc
