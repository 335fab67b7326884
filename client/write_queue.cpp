// Bounded write queue of a tile link: past the cap, the oldest queued cameras
// give way (they are superseded by newer ones). O(1) amortised per push while
// cameras dominate the queue; O(n) scan past leading non-camera frames.
#include "client/write_queue.h"

#include <cassert>
#include <utility>

namespace tessera::client {

FrameWriteQueue::FrameWriteQueue(std::size_t max_frames) : max_frames_(max_frames) {
  assert(max_frames >= 1);
}

std::size_t FrameWriteQueue::push(EncodedFrame frame, bool is_camera, bool front_in_flight) {
  frames_.push_back({std::move(frame), is_camera});
  if (frames_.size() <= max_frames_) return 0;
  // The newest camera stays: it is what the tile should draw next.
  std::size_t newest_camera = frames_.size();
  for (std::size_t i = frames_.size(); i-- > 0;) {
    if (frames_[i].is_camera) {
      newest_camera = i;
      break;
    }
  }
  // So does the frame being written (the front, while in flight). Everything
  // before `i` is a keeper, so each scan resumes where the last one dropped.
  std::size_t dropped = 0;
  std::size_t i = front_in_flight ? 1 : 0;
  while (frames_.size() > max_frames_) {
    while (i < newest_camera && !frames_[i].is_camera) ++i;
    if (i >= newest_camera) break;  // only frames that must stay are left
    frames_.erase(frames_.begin() + static_cast<std::ptrdiff_t>(i));
    --newest_camera;
    ++dropped;
  }
  dropped_ += dropped;
  return dropped;
}

}  // namespace tessera::client
