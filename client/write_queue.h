// One tile connection's queue of encoded frames waiting to be written.
// Cameras supersede each other (a tile only ever draws the newest), so a
// camera that may be dropped replaces every such camera still waiting: when
// the networking thread falls behind the camera rate (a busy client, a
// server that reads slowly or not at all), the tile gets the newest camera
// next instead of working through a backlog that ages every camera behind
// it. Every other frame (kWelcome, kControl such as kQuit, cameras marked
// for capture) is kept, and so is the frame being written.
//
// Not thread-safe: the hub's networking thread owns each queue.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

namespace tessera::client {

using EncodedFrame = std::shared_ptr<const std::vector<std::uint8_t>>;

class FrameWriteQueue {
 public:
  // Appends `frame`. When `droppable` (a camera not marked for capture), the
  // droppable cameras queued before it are removed, except the front while
  // `front_in_flight`. Returns how many were removed.
  std::size_t push(EncodedFrame frame, bool droppable, bool front_in_flight);

  bool empty() const { return frames_.empty(); }
  std::size_t size() const { return frames_.size(); }
  const EncodedFrame& front() const { return frames_.front().frame; }
  void popFront() { frames_.pop_front(); }
  void clear() { frames_.clear(); }
  // Cameras dropped so far.
  std::uint64_t dropped() const { return dropped_; }

 private:
  struct Entry {
    EncodedFrame frame;
    bool droppable = false;
  };
  std::deque<Entry> frames_;
  std::uint64_t dropped_ = 0;
};

}  // namespace tessera::client
