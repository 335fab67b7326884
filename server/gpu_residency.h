// GPU residency of a dataset tile: which levels of detail are in the
// NodeRenderer's arena. Levels the fetch threads delivered, and CPU-cache
// hits the selection asks for, are uploaded within a byte budget per frame;
// when the arena is full the least recently drawn levels are released, never
// one of this frame, and a level that still does not fit waits for space.
// It is the geometry cache's least-recently-used policy (iWalk, seeds/000
// ch. 4.4) one level further down, under a fixed footprint (Guthe et al.,
// seeds/001 sec. 6.1): the arena is allocated once and never grows.
//
// Frames: beginFrame() opens one (the levels that arrived since the last
// are uploaded); a level that makeResident() or keep() named stays in the
// arena until the next beginFrame().
//
// Threads: every call from the render thread (the GL context's), except
// inArena(), which the look-ahead thread may call at any time.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <unordered_set>
#include <utility>

#include "dataset/dataset_format.h"
#include "dataset/payload_codec.h"
#include "ooc/geometry_cache.h"
#include "ooc/geometry_fetcher.h"
#include "render/node_renderer.h"

namespace tessera {

class GpuResidency {
 public:
  // Every reference must outlive the residency. `gpu_bytes` is the arena's
  // size as asked (for messages); `upload_bytes_per_frame` the budget of
  // makeResident() (0: none).
  GpuResidency(NodeRenderer& renderer, const dataset::Hierarchy& hierarchy, ooc::GeometryCache& cache,
               ooc::GeometryFetcher& fetcher, std::uint64_t gpu_bytes, std::uint64_t upload_bytes_per_frame);

  // A new frame: levels that waited for arena space get the first chance,
  // then every level the fetch threads delivered is uploaded, then queued
  // bytes are copied into the arena up to the renderer's own budget.
  void beginFrame();
  // The selection's residency test: true for a level in the arena, or one
  // the CPU cache holds, uploaded now within the frame's upload budget so
  // that it is drawn in this frame. Levels it answers yes for stay in the
  // arena until the frame ends.
  bool makeResident(NodeKey key);
  // Uploads a pinned level; the pin lives until the upload is complete.
  void uploadPinned(ooc::GeometryPin pin);
  // Uploads every level the fetch threads delivered, waiting up to `wait` for
  // the first; the keys of those that came bad or refused go to `failed` when
  // given. Returns how many results came, uploaded or not.
  std::size_t uploadFetched(std::chrono::microseconds wait = std::chrono::microseconds(0),
                            std::unordered_set<std::uint64_t>* failed = nullptr);
  // Copies every queued byte into the arena, whatever the frame's budget.
  void uploadAllQueued();
  // Keeps `key` in the arena until the frame ends (it is this frame's).
  void keep(NodeKey key);
  // A level not resident that may still arrive this frame: not marked bad,
  // not waiting for arena space.
  bool mayStillArrive(NodeKey key) const;
  // Whether `key` is in the arena, drawable or uploading. Any thread.
  bool inArena(ooc::LevelKey key) const;
  // Drops the levels waiting for arena space (and their pins).
  void dropWaiting();
  // While lifted, makeResident() uploads CPU-cache hits whatever the frame's
  // upload budget (a frame drawn at rest waits for its levels anyway).
  void liftUploadBudget(bool lifted) { budget_lifted_ = lifted; }

 private:
  void uploadGeometry(NodeKey key, std::shared_ptr<const dataset::NodeGeometry> geometry);
  void releaseLeastRecent(std::uint64_t needed_bytes);
  void markInArena(NodeKey key, bool present);

  NodeRenderer& renderer_;
  const dataset::Hierarchy& hierarchy_;
  ooc::GeometryCache& cache_;
  ooc::GeometryFetcher& fetcher_;
  const std::uint64_t gpu_bytes_, upload_bytes_per_frame_;

  // The frame each level was last drawn or uploaded in.
  std::unordered_map<std::uint64_t, std::uint64_t> last_used_;
  std::uint64_t frame_ = 0;
  std::uint64_t frame_upload_bytes_ = 0;  // this frame's, against upload_bytes_per_frame_
  bool budget_lifted_ = false;
  // Levels waiting for arena space, with the pins that keep their decoded
  // geometry alive until then.
  std::deque<std::pair<NodeKey, std::shared_ptr<const dataset::NodeGeometry>>> waiting_for_space_;
  // Levels in the arena (drawable or uploading), for the look-ahead thread.
  mutable std::mutex in_arena_mutex_;
  std::unordered_set<std::uint64_t> in_arena_;
};

}  // namespace tessera
