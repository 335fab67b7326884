// GPU residency of a dataset tile (gpu_residency.h). Cost: an upload copies
// a level's 20 bytes a vertex and 4 an index into the arena once; a release
// sorts the arena's levels by last use (O(n log n), only when one does not
// fit).
#include "server/gpu_residency.h"

#include <algorithm>
#include <cstdio>
#include <vector>

namespace tessera {

GpuResidency::GpuResidency(NodeRenderer& renderer, const dataset::Hierarchy& hierarchy, ooc::GeometryCache& cache,
                           ooc::GeometryFetcher& fetcher, std::uint64_t gpu_bytes, std::uint64_t upload_bytes_per_frame)
    : renderer_(renderer),
      hierarchy_(hierarchy),
      cache_(cache),
      fetcher_(fetcher),
      gpu_bytes_(gpu_bytes),
      upload_bytes_per_frame_(upload_bytes_per_frame) {}

void GpuResidency::markInArena(NodeKey key, bool present) {
  std::lock_guard<std::mutex> lock(in_arena_mutex_);
  if (present) {
    in_arena_.insert(key.packed());
  } else {
    in_arena_.erase(key.packed());
  }
}

bool GpuResidency::inArena(ooc::LevelKey key) const {
  std::lock_guard<std::mutex> lock(in_arena_mutex_);
  return in_arena_.count(key.packed()) > 0;
}

// Frees arena space, least recently drawn first, never a level of this frame.
void GpuResidency::releaseLeastRecent(std::uint64_t needed_bytes) {
  std::vector<std::pair<std::uint64_t, std::uint64_t>> candidates;  // (last used, key)
  for (const auto& [key, used] : last_used_) {
    if (used < frame_) candidates.emplace_back(used, key);
  }
  std::sort(candidates.begin(), candidates.end());
  for (const auto& [used, key] : candidates) {
    if (renderer_.largestFreeBytes() >= needed_bytes) break;
    const NodeKey k{static_cast<std::uint32_t>(key >> 32), static_cast<std::uint32_t>(key & 0xffffffffu)};
    renderer_.release(k);
    last_used_.erase(key);
    markInArena(k, false);
  }
}

void GpuResidency::uploadGeometry(NodeKey key, std::shared_ptr<const dataset::NodeGeometry> geometry) {
  const dataset::NodeRecord& r = hierarchy_.nodes[key.node];
  UploadResult result = renderer_.upload(key, r.origin, geometry);
  if (result == UploadResult::kNoSpace) {
    const std::uint64_t need = 20 * geometry->vertexCount() + 4 * geometry->indices.size() + 20;
    releaseLeastRecent(need);
    result = renderer_.upload(key, r.origin, geometry);
  }
  if (result == UploadResult::kQueued || result == UploadResult::kAlreadyPresent) {
    last_used_[key.packed()] = frame_;
    markInArena(key, true);
  } else if (result == UploadResult::kNoSpace) {
    waiting_for_space_.emplace_back(key, std::move(geometry));  // everything in the arena is drawn this frame
  } else if (result == UploadResult::kTooLarge) {
    std::fprintf(stderr, "dataset tile: node %u level %u is larger than the GPU arena (%.0f MiB); not drawn\n",
                 key.node, key.level, static_cast<double>(gpu_bytes_) / (1 << 20));
  }
}

void GpuResidency::uploadPinned(ooc::GeometryPin pin) {
  const ooc::LevelKey key = pin.key();
  auto holder = std::make_shared<ooc::GeometryPin>(std::move(pin));
  uploadGeometry({key.node, key.level}, std::shared_ptr<const dataset::NodeGeometry>(holder, &holder->geometry()));
}

std::size_t GpuResidency::uploadFetched(std::chrono::microseconds wait, std::unordered_set<std::uint64_t>* failed) {
  std::vector<ooc::FetchResult> results;
  fetcher_.poll(results, wait);  // counts the time it blocks as fetch wait
  for (ooc::FetchResult& r : results) {
    if (r.status == ooc::FetchStatus::Ready) {
      uploadPinned(std::move(r.pin));
    } else if (failed) {  // bad or refused: logged by the fetcher, drawn coarser
      failed->insert(r.key.packed());
    }
  }
  return results.size();
}

void GpuResidency::beginFrame() {
  ++frame_;
  std::deque<std::pair<NodeKey, std::shared_ptr<const dataset::NodeGeometry>>> waiting;
  waiting.swap(waiting_for_space_);
  for (auto& [key, geometry] : waiting) uploadGeometry(key, std::move(geometry));
  uploadFetched();
  frame_upload_bytes_ = renderer_.pumpUploads().bytes;
}

void GpuResidency::uploadAllQueued() { frame_upload_bytes_ += renderer_.pumpUploads(0).bytes; }

void GpuResidency::keep(NodeKey key) { last_used_[key.packed()] = frame_; }

bool GpuResidency::makeResident(NodeKey key) {
  if (!renderer_.isResident(key)) {
    const std::uint64_t budget = budget_lifted_ ? 0 : upload_bytes_per_frame_;
    if (renderer_.isPresent(key) || (budget != 0 && frame_upload_bytes_ >= budget)) return false;
    ooc::GeometryPin pin = cache_.tryPin({key.node, key.level});
    if (!pin) return false;
    uploadPinned(std::move(pin));
    frame_upload_bytes_ += renderer_.pumpUploads(budget == 0 ? 0 : budget - frame_upload_bytes_).bytes;
    if (!renderer_.isResident(key)) return false;
  }
  keep(key);
  return true;
}

bool GpuResidency::mayStillArrive(NodeKey key) const {
  if (cache_.isBad({key.node, key.level})) return false;
  for (const auto& w : waiting_for_space_) {
    if (w.first == key) return false;
  }
  return true;
}

void GpuResidency::dropWaiting() { waiting_for_space_.clear(); }

}  // namespace tessera
