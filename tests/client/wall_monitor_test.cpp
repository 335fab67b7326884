// The client's view of the wall: stats rows advance each tile's seq and
// complete frames, stats for cameras this client never sent are ignored, the
// first kHello sets the mosaic scale, and labels name tile, column and row.
#include "client/wall_monitor.h"

#include <cstdio>
#include <fstream>
#include <sstream>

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
  // Provisional: the automatic factor, 1 for a wall this small.
  EXPECT_EQ(monitor.mosaic().layout().width, 128);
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
  EXPECT_EQ(labels[static_cast<std::size_t>(wall.tileAt(1, 0))][0], std::to_string(wall.tileAt(1, 0)) + " (1,0)");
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

HubEvent disconnected(int tile, std::chrono::steady_clock::time_point when) {
  HubEvent e;
  e.kind = HubEvent::Kind::kTileDisconnected;
  e.tile = tile;
  e.received = when;
  e.reason = "peer closed the connection";
  return e;
}

// A server run that died and was started again: its frames count from 0
// again and are renumbered after the wall's last frame; a link that merely
// reconnected keeps its numbers. The missing tile is marked in the mosaic and
// its time away counted.
TEST(WallMonitor, WithASecretTheLabelsSayWhichTilesAreProven) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  monitor.setProvenTiles(true);
  monitor.apply(connected(0));  // the hub registers a tile only once it has proved the secret
  EXPECT_EQ(monitor.labels()[0][0], "0 (0,0) proven");
  EXPECT_EQ(monitor.labels()[1][0], "1 (1,0)");
  EXPECT_EQ(monitor.labels()[1][1], "not connected");
}

TEST(WallMonitor, ServerRestartsAreNewRunsAndOutagesAreCounted) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  const auto t0 = std::chrono::steady_clock::now();
  monitor.apply(connected(0));
  monitor.apply(connected(1));
  monitor.setSentSeq(20);
  for (std::uint64_t f = 0; f < 5; ++f) {
    monitor.apply(frame(0, f, f + 1));
    monitor.apply(frame(1, f, f + 1));
  }
  EXPECT_EQ(monitor.takeCompletedFrames().size(), 5u);
  EXPECT_FALSE(monitor.missingSince());

  monitor.apply(disconnected(1, t0));
  EXPECT_FALSE(monitor.connected(1));
  EXPECT_TRUE(monitor.mosaic().missing(1));
  EXPECT_EQ(*monitor.missingSince(), t0);
  EXPECT_EQ(monitor.labels()[1][1], "MISSING: disconnected");
  monitor.apply(disconnected(0, t0 + std::chrono::seconds(1)));
  HubEvent back0 = connected(0), back1 = connected(1);
  back0.received = t0 + std::chrono::seconds(3);
  back1.received = t0 + std::chrono::seconds(4);
  monitor.apply(back0);
  EXPECT_TRUE(monitor.missingSince());
  monitor.apply(back1);
  EXPECT_FALSE(monitor.missingSince());
  EXPECT_FALSE(monitor.mosaic().missing(1));

  // The new run: frame 0 again, seq 6. It becomes wall frame 5.
  monitor.apply(thumbnail(0, 0, 6));
  EXPECT_EQ(monitor.mosaic().thumbnailFrame(0), 5u);
  monitor.apply(frame(0, 0, 6));
  monitor.apply(frame(1, 0, 6));
  EXPECT_EQ(monitor.takeCompletedFrames(), (std::vector<std::uint64_t>{5}));
  EXPECT_EQ(monitor.lastFrame(), 5u);
  const StatsFigures figures = monitor.aggregator().figures();
  EXPECT_EQ(figures.frames_drawn, 6u);
  EXPECT_EQ(figures.tile_skew, 0u);
  EXPECT_EQ(figures.frames_missing_tile, 0u);

  // A link that reconnects within one run: numbers go on.
  monitor.apply(disconnected(0, t0 + std::chrono::seconds(10)));
  HubEvent again = connected(0);
  again.received = t0 + std::chrono::seconds(12);
  monitor.apply(again);
  monitor.apply(frame(0, 1, 7));
  monitor.apply(frame(1, 1, 7));
  EXPECT_EQ(monitor.takeCompletedFrames(), (std::vector<std::uint64_t>{6}));

  const WallMonitor::Faults faults = monitor.faults(t0 + std::chrono::seconds(20));
  EXPECT_EQ(faults.server_runs, 2);
  EXPECT_EQ(faults.outages, 2u);
  EXPECT_NEAR(faults.outage_s, 4.0 + 2.0, 1e-9);
  ASSERT_EQ(faults.tiles.size(), 2u);
  EXPECT_EQ(faults.tiles[0].disconnects, 2u);
  EXPECT_NEAR(faults.tiles[0].missing_s, 2.0 + 2.0, 1e-9);
  EXPECT_EQ(faults.tiles[1].disconnects, 1u);
  EXPECT_NEAR(faults.tiles[1].missing_s, 4.0, 1e-9);

  // After setClosing() the servers leaving is the expected end.
  monitor.setClosing();
  monitor.apply(disconnected(1, t0 + std::chrono::seconds(21)));
  EXPECT_FALSE(monitor.mosaic().missing(1));
  EXPECT_EQ(monitor.faults(t0 + std::chrono::seconds(30)).outages, 2u);
}

TEST(WallMonitor, CameraAgeIsFromSendToReport) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  monitor.apply(connected(0));
  monitor.apply(connected(1));
  monitor.setSentSeq(1);
  HubEvent e = frame(0, 0, 1);
  e.received = std::chrono::steady_clock::now() + std::chrono::milliseconds(40);
  monitor.apply(e);
  const StatsFigures figures = monitor.aggregator().figures();
  EXPECT_GE(figures.camera_age_ms_max, 40.0);
  EXPECT_LT(figures.camera_age_ms_max, 1000.0);

  // stale_ms: how long a newer camera had been out when the row arrived.
  StatsCsvWriter csv;
  const std::string path = ::testing::TempDir() + "/monitor_stale.csv";
  std::string error;
  ASSERT_TRUE(csv.open(path, error)) << error;
  monitor.setCsv(&csv);
  monitor.setSentSeq(2);
  HubEvent late = frame(1, 0, 1);
  late.received = std::chrono::steady_clock::now() + std::chrono::milliseconds(30);
  monitor.apply(late);
  HubEvent newest = frame(0, 1, 2);
  newest.received = std::chrono::steady_clock::now();
  monitor.apply(newest);
  ASSERT_TRUE(csv.close(error)) << error;
  std::ifstream in(path);
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  // The stale_ms column, by its place in the header.
  const auto column = [&header](const std::string& line) {
    std::stringstream names(header), values(line);
    std::string name, value;
    while (std::getline(names, name, ',') && std::getline(values, value, ',')) {
      if (name == "stale_ms") return value;
    }
    return std::string("(no stale_ms)");
  };
  const double stale_first = std::stod(column(first));
  EXPECT_GE(stale_first, 30.0);
  EXPECT_LT(stale_first, 1000.0);
  EXPECT_EQ(column(second), "0.000");  // seq 3 was never sent
  std::remove(path.c_str());
}

TEST(WallMonitor, TheExactImageOfARestIsTimedFromItsCamera) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  monitor.apply(connected(0));
  monitor.apply(connected(1));
  monitor.setSentSeq(1);
  const auto sent = std::chrono::steady_clock::now();
  // Camera 1 drawn moving on both tiles, then again at rest: tile 0 exact
  // first, tile 1 a frame later.
  for (int t = 0; t < 2; ++t) monitor.apply(frame(t, 0, 1));
  EXPECT_FALSE(monitor.exactAfterS(1));
  EXPECT_EQ(monitor.labels()[0].size(), 3u) << "a moving frame says nothing of rest";
  HubEvent exact0 = frame(0, 1, 1), refining1 = frame(1, 1, 1), exact1 = frame(1, 2, 1);
  exact0.stats.refine = proto::kRefineRest | proto::kRefineExact;
  refining1.stats.refine = proto::kRefineRest;
  exact1.stats.refine = proto::kRefineRest | proto::kRefineExact;
  exact1.received = sent + std::chrono::milliseconds(1500);
  monitor.apply(exact0);
  monitor.apply(refining1);
  EXPECT_FALSE(monitor.exactAfterS(1)) << "tile 1 is still refining";
  EXPECT_EQ(monitor.labels()[0].back(), "exact");
  EXPECT_EQ(monitor.labels()[1].back(), "refining");
  monitor.apply(exact1);
  ASSERT_TRUE(monitor.exactAfterS(1));
  EXPECT_GE(*monitor.exactAfterS(1), 1.5);
  EXPECT_LT(*monitor.exactAfterS(1), 10.0);
  EXPECT_FALSE(monitor.exactAfterS(2)) << "a camera never sent";
  EXPECT_EQ(monitor.aggregator().figures().rest_frames, 2u);
  EXPECT_EQ(monitor.aggregator().figures().frames_drawn, 1u);
}

TEST(WallMonitor, KeepsTheSceneBoundsTileZeroReports) {
  const WallConfig wall = wall2x1();
  WallMonitor monitor(wall);
  EXPECT_FALSE(monitor.sceneBounds().has_value());
  HubEvent e;
  e.kind = HubEvent::Kind::kSceneBounds;
  e.tile = 0;
  e.bounds.triangles = 5;
  e.bounds.min = {0.0, 0.0, 0.0};
  e.bounds.max = {0.1, 0.2, 0.3};
  monitor.apply(e);
  ASSERT_TRUE(monitor.sceneBounds().has_value());
  EXPECT_EQ(monitor.sceneBounds()->max, glm::dvec3(0.1, 0.2, 0.3));
  EXPECT_EQ(monitor.sceneTriangles(), 5u);
  // An empty scene is known too: its box is empty.
  e.bounds = proto::SceneBounds{};
  monitor.apply(e);
  ASSERT_TRUE(monitor.sceneBounds().has_value());
  EXPECT_TRUE(monitor.sceneBounds()->empty());
}

}  // namespace
}  // namespace tessera::client
