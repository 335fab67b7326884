// One tile connection's queue of encoded frames waiting to be written, bounded
// so that a server that stops reading cannot pile up every camera in the
// client's memory. Cameras supersede each other (a tile only ever draws the
// newest), so past the cap the oldest queued cameras are dropped; every other
// frame (kWelcome, kControl such as kQuit) is kept, as is the newest camera.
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
  // At 1000 cameras a second, 32 ms of cameras: more would only make a busy
  // tile draw older ones (the newest is always kept).
  static constexpr std::size_t kDefaultMaxFrames = 32;

  // `max_frames` >= 1: the length past which cameras are dropped.
  explicit FrameWriteQueue(std::size_t max_frames = kDefaultMaxFrames);

  // Appends `frame`; when the queue is then longer than max_frames, drops the
  // oldest cameras (never the front while `front_in_flight`, never the newest
  // camera) until it fits or only frames that must stay are left. Returns how
  // many frames were dropped.
  std::size_t push(EncodedFrame frame, bool is_camera, bool front_in_flight);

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
    bool is_camera = false;
  };
  std::size_t max_frames_;
  std::deque<Entry> frames_;
  std::uint64_t dropped_ = 0;
};

}  // namespace tessera::client
