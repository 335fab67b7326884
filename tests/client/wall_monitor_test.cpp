// The client's view of the wall: stats rows advance each tile's seq and
// complete frames, stats for cameras this client never sent are ignored, the
// first kHello sets the mosaic scale, and labels name tile, column and row.
#include "client/wall_monitor.h"

#include <gtest/gtest.h>

#include "tests/client/test_walls.h"

namespace tessera::client {
namespace {

using test::wall2x1;

HubEvent connected(int tile) {
  HubEvent e;
  e.kind = HubEvent::Kind::kTileConnected;
  e.tile = tile;
  e.hello.tile = static_cast<std::uint32_t>(tile);
  e.hello.tile_count = 2;
  e.hello.tile_width_px = 64;
  e.hello.tile_height_px = 32;
  e.hello.thumb_width_px = 16;
  e.hello.thumb_height_px = 8;
  return e;
}

HubEvent frame(int tile, std::uint64_t number, std::uint64_t seq) {
  HubEvent e;
  e.kind = HubEvent::Kind::kFrameStats;
  e.tile = tile;
  e.received = std::chrono::steady_clock::now();
  e.stats.tile = static_cast<std::uint32_t>(tile);
  e.stats.frame = number;
  e.stats.seq = seq;
  e.stats.frame_ms = 20.0f;
  return e;
}

TEST(WallMonitor, TracksSeqsCompletedFramesAndTheLayout) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  EXPECT_EQ(monitor.mosaic().layout().width, 16);  // provisional: 1/8 of 128 px
  monitor.apply(connected(0));
  monitor.apply(connected(1));
  EXPECT_EQ(monitor.connectedCount(), 2);
  EXPECT_EQ(monitor.mosaic().layout().width, 32);  // 16 px thumbnails: factor 4
  monitor.setSentSeq(2);
  monitor.apply(frame(0, 0, 1));
  EXPECT_EQ(monitor.tilesBelowSeq(1), (std::vector<int>{1}));
  EXPECT_TRUE(monitor.takeCompletedFrames().empty());
  monitor.apply(frame(1, 0, 1));
  EXPECT_TRUE(monitor.tilesBelowSeq(1).empty());
  EXPECT_EQ(monitor.takeCompletedFrames(), (std::vector<std::uint64_t>{0}));
  EXPECT_TRUE(monitor.takeCompletedFrames().empty());
  EXPECT_EQ(monitor.lastFrame(), 0u);
  EXPECT_EQ(monitor.aggregator().figures().rows, 2u);

  // A seq this client never sent: left over from an earlier client.
  monitor.apply(frame(0, 1, 50));
  EXPECT_EQ(monitor.staleRows(), 1u);
  EXPECT_EQ(monitor.reportedSeq(0), 1u);
  EXPECT_EQ(monitor.aggregator().figures().rows, 2u);

  const auto labels = monitor.labels();
  ASSERT_EQ(labels.size(), 2u);
  EXPECT_EQ(labels[static_cast<std::size_t>(wall.tileAt(1, 0))][0],
            std::to_string(wall.tileAt(1, 0)) + " (1,0)");
  ASSERT_EQ(labels[0].size(), 3u);
  EXPECT_NE(labels[0][1].find(" fps"), std::string::npos);
  EXPECT_NE(labels[0][2].find("bar "), std::string::npos);
}

HubEvent thumbnail(int tile, std::uint64_t number, std::uint64_t seq) {
  HubEvent e;
  e.kind = HubEvent::Kind::kThumbnail;
  e.tile = tile;
  e.thumbnail.tile = static_cast<std::uint32_t>(tile);
  e.thumbnail.frame = number;
  e.thumbnail.seq = seq;
  e.thumbnail.width = 16;
  e.thumbnail.height = 8;
  e.thumbnail.rgb.assign(16 * 8 * 3, 200);
  return e;
}

TEST(WallMonitor, ThumbnailsGoToTheMosaic) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  monitor.apply(connected(0));
  monitor.setSentSeq(5);
  monitor.apply(thumbnail(1, 4, 5));
  EXPECT_TRUE(monitor.mosaic().hasThumbnail(1));
  EXPECT_EQ(monitor.tilesWithThumbnailBelowSeq(5), (std::vector<int>{0}));
  EXPECT_EQ(monitor.staleThumbnails(), 0u);
}

// A restarted client: the servers still send the dead client's view, with
// seqs this client has not reached. They must not show in the mosaic nor
// count as the newest camera's thumbnail.
TEST(WallMonitor, ThumbnailsOfCamerasNeverSentAreIgnored) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  monitor.apply(connected(0));
  monitor.apply(connected(1));
  monitor.setSentSeq(3);
  const std::uint64_t before = monitor.version();
  monitor.apply(thumbnail(0, 900, 1000));
  EXPECT_FALSE(monitor.mosaic().hasThumbnail(0));
  EXPECT_EQ(monitor.staleThumbnails(), 1u);
  EXPECT_EQ(monitor.version(), before);
  EXPECT_EQ(monitor.tilesWithThumbnailBelowSeq(3), (std::vector<int>{0, 1}));

  monitor.apply(thumbnail(0, 2, 3));
  monitor.apply(thumbnail(1, 2, 3));
  EXPECT_TRUE(monitor.tilesWithThumbnailBelowSeq(3).empty());
  monitor.apply(thumbnail(1, 901, 1001));  // stale again: tile 1 keeps seq 3
  EXPECT_EQ(monitor.mosaic().thumbnailSeq(1), 3u);
  EXPECT_EQ(monitor.staleThumbnails(), 2u);
  EXPECT_TRUE(monitor.tilesWithThumbnailBelowSeq(3).empty());
}

}  // namespace
}  // namespace tessera::client
