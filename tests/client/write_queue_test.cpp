// The tile link's bounded write queue: past the cap the oldest cameras go, the
// kWelcome, control frames, the frame in flight and the newest camera stay.
#include "client/write_queue.h"

#include <gtest/gtest.h>

namespace tessera::client {
namespace {

// A one-byte frame holding `tag`, so that tests can tell frames apart.
EncodedFrame tagged(std::uint8_t tag) {
  return std::make_shared<const std::vector<std::uint8_t>>(1, tag);
}

std::vector<std::uint8_t> tags(FrameWriteQueue queue) {
  std::vector<std::uint8_t> out;
  while (!queue.empty()) {
    out.push_back((*queue.front())[0]);
    queue.popFront();
  }
  return out;
}

TEST(FrameWriteQueue, KeepsEverythingUpToTheCap) {
  FrameWriteQueue queue(3);
  EXPECT_EQ(queue.push(tagged(0), false, false), 0u);
  EXPECT_EQ(queue.push(tagged(1), true, false), 0u);
  EXPECT_EQ(queue.push(tagged(2), true, false), 0u);
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{0, 1, 2}));
  EXPECT_EQ(queue.dropped(), 0u);
}

TEST(FrameWriteQueue, DropsTheOldestCamerasButNotTheWelcome) {
  FrameWriteQueue queue(3);
  queue.push(tagged(0), false, false);  // kWelcome
  for (std::uint8_t seq = 1; seq <= 10; ++seq) queue.push(tagged(seq), true, false);
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{0, 9, 10}));
  EXPECT_EQ(queue.dropped(), 8u);
}

TEST(FrameWriteQueue, TheFrameInFlightStays) {
  FrameWriteQueue queue(2);
  queue.push(tagged(1), true, false);
  queue.push(tagged(2), true, true);  // camera 1 is being written
  queue.push(tagged(3), true, true);
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{1, 3}));
}

TEST(FrameWriteQueue, ControlFramesAndTheNewestCameraStayPastTheCap) {
  FrameWriteQueue queue(2);
  queue.push(tagged(0), false, false);  // kWelcome
  queue.push(tagged(1), true, false);   // camera
  queue.push(tagged(2), false, false);  // kControl: camera 1 is the newest, it stays
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{0, 1, 2}));
  queue.push(tagged(3), true, false);   // camera 1 is superseded now
  EXPECT_EQ(tags(queue), (std::vector<std::uint8_t>{0, 2, 3}));
  EXPECT_EQ(queue.dropped(), 1u);
}

}  // namespace
}  // namespace tessera::client
