// The tile link's write queue: a droppable camera replaces the droppable
// cameras still waiting; kWelcome, control frames, capture cameras and the
// frame in flight stay, in order.
#include "client/write_queue.h"

#include <gtest/gtest.h>

namespace tessera::client {
namespace {

// A one-byte frame holding `tag`, so that tests can tell frames apart.
EncodedFrame tagged(std::uint8_t tag) { return std::make_shared<const std::vector<std::uint8_t>>(1, tag); }

std::vector<std::uint8_t> tags(FrameWriteQueue queue) {
  std::vector<std::uint8_t> out;
  while (!queue.empty()) {
    out.push_back((*queue.front())[0]);
    queue.popFront();
  }
  return out;
}

TEST(FrameWriteQueue, ACameraReplacesTheCamerasStillWaiting) {
  FrameWriteQueue queue;
  EXPECT_EQ(queue.push(tagged(0), false, false), 0u);  // kWelcome
  EXPECT_EQ(queue.push(tagged(1), true, false), 0u);
  EXPECT_EQ(queue.push(tagged(2), true, false), 1u);
  for (std::uint8_t seq = 3; seq <= 10; ++seq) EXPECT_EQ(queue.push(tagged(seq), true, false), 1u);
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{0, 10}));
  EXPECT_EQ(queue.dropped(), 9u);
}

TEST(FrameWriteQueue, TheFrameInFlightStays) {
  FrameWriteQueue queue;
  queue.push(tagged(1), true, false);
  queue.push(tagged(2), true, true);  // camera 1 is being written
  queue.push(tagged(3), true, true);
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{1, 3}));
  EXPECT_EQ(queue.dropped(), 1u);
}

TEST(FrameWriteQueue, ControlFramesAndCaptureCamerasStayInOrder) {
  FrameWriteQueue queue;
  queue.push(tagged(0), false, false);  // kWelcome
  queue.push(tagged(1), true, false);   // camera
  queue.push(tagged(2), false, false);  // camera marked for capture
  queue.push(tagged(3), false, false);  // kControl
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{0, 1, 2, 3}));
  queue.push(tagged(4), true, false);  // camera 1 is superseded now
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{0, 2, 3, 4}));
  EXPECT_EQ(queue.dropped(), 1u);
}

TEST(FrameWriteQueue, AnEmptyQueueInFlightFlagChangesNothing) {
  FrameWriteQueue queue;
  EXPECT_EQ(queue.push(tagged(7), true, true), 0u);
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{7}));
}

}  // namespace
}  // namespace tessera::client
