// Write queue of a tile link in which a droppable camera replaces the
// droppable cameras still waiting. The queue holds at most one droppable
// camera, so each push scans only the frames that must stay (kWelcome,
// control frames and capture cameras, few of them) and that one camera.
#include "client/write_queue.h"

#include <algorithm>
#include <utility>

namespace tessera::client {

std::size_t FrameWriteQueue::push(EncodedFrame frame, bool droppable, bool front_in_flight) {
  std::size_t dropped = 0;
  if (droppable) {
    const auto first = frames_.begin() + ((front_in_flight && !frames_.empty()) ? 1 : 0);
    const auto kept = std::remove_if(first, frames_.end(), [](const Entry& e) { return e.droppable; });
    dropped = static_cast<std::size_t>(frames_.end() - kept);
    frames_.erase(kept, frames_.end());
  }
  frames_.push_back({std::move(frame), droppable});
  dropped_ += dropped;
  return dropped;
}

}  // namespace tessera::client
