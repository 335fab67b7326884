// Stats aggregation with hand-made rows: median and nearest-rank p95 of the
// per-frame slowest tile, the barrier median over all rows, and tile skew
// (a frame whose tiles drew different cameras) and missing tiles; the CSV
// lines and the summary's text and JSON.
#include "client/stats.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "client/run_summary.h"
#include "client/stats_csv.h"

namespace tessera::client {
namespace {

StatsRow row(int tile, std::uint64_t frame, std::uint64_t seq, float frame_ms, float barrier_ms) {
  StatsRow r;
  r.tile = tile;
  r.stats.tile = static_cast<std::uint32_t>(tile);
  r.stats.frame = frame;
  r.stats.seq = seq;
  r.stats.frame_ms = frame_ms;
  r.stats.barrier_ms = barrier_ms;
  return r;
}

TEST(Percentiles, MedianOfOddAndEvenCounts) {
  EXPECT_DOUBLE_EQ(median({}), 0.0);
  EXPECT_DOUBLE_EQ(median({3.0}), 3.0);
  EXPECT_DOUBLE_EQ(median({5.0, 1.0, 3.0}), 3.0);
  EXPECT_DOUBLE_EQ(median({4.0, 1.0, 3.0, 2.0}), 2.5);
}

TEST(Percentiles, NearestRank) {
  std::vector<double> values;
  for (int i = 1; i <= 20; ++i) values.push_back(i);
  EXPECT_DOUBLE_EQ(percentileNearestRank(values, 95.0), 19.0);  // ceil(0.95*20) = 19th
  EXPECT_DOUBLE_EQ(percentileNearestRank(values, 100.0), 20.0);
  EXPECT_DOUBLE_EQ(percentileNearestRank({7.0}, 95.0), 7.0);
  EXPECT_DOUBLE_EQ(percentileNearestRank({}, 95.0), 0.0);
}

TEST(StatsAggregator, FrameTimeIsTheSlowestTileOfEachFrame) {
  StatsAggregator aggregator(2);
  // Frame f: tile 0 takes 10+f ms, tile 1 takes 20+f ms; barrier = tile.
  for (std::uint64_t f = 0; f < 20; ++f) {
    aggregator.add(row(0, f, f + 1, 10.0f + f, 0.0f));
    aggregator.add(row(1, f, f + 1, 20.0f + f, 1.0f));
  }
  const StatsFigures figures = aggregator.figures();
  EXPECT_EQ(figures.rows, 40u);
  EXPECT_EQ(figures.frames_drawn, 20u);
  EXPECT_DOUBLE_EQ(figures.frame_ms_median, 29.5);  // median of 20..39
  EXPECT_DOUBLE_EQ(figures.frame_ms_p95, 38.0);     // 19th of 20..39
  EXPECT_DOUBLE_EQ(figures.barrier_ms_median, 0.5);
  EXPECT_EQ(figures.tile_skew, 0u);
  EXPECT_EQ(figures.frames_missing_tile, 0u);
}

TEST(StatsAggregator, DetectsSkewAndMissingTiles) {
  StatsAggregator aggregator(3);
  for (std::uint64_t f = 0; f < 5; ++f) {
    for (int t = 0; t < 3; ++t) {
      // Frame 2: tile 1 drew another camera. Frame 4: tile 2 never reported.
      const std::uint64_t seq = (f == 2 && t == 1) ? 99 : f + 1;
      if (f == 4 && t == 2) continue;
      aggregator.add(row(t, f, seq, 10.0f, 0.1f));
    }
  }
  EXPECT_EQ(aggregator.tilesReported(0), 3);
  EXPECT_EQ(aggregator.tilesReported(4), 2);
  EXPECT_EQ(aggregator.tilesReported(17), 0);
  const StatsFigures figures = aggregator.figures();
  EXPECT_EQ(figures.frames_drawn, 5u);
  EXPECT_EQ(figures.tile_skew, 1u);
  ASSERT_EQ(figures.skewed_frames.size(), 1u);
  EXPECT_EQ(figures.skewed_frames[0], 2u);
  EXPECT_EQ(figures.frames_missing_tile, 1u);
}

TEST(StatsAggregator, CountsStallFramesAndLateDraws) {
  StatsAggregator aggregator(2);
  // Frame 0: tile 1 stalls. Frame 1: both draw late, neither stalls.
  StatsRow a = row(0, 0, 1, 10.0f, 0.0f), b = row(1, 0, 1, 10.0f, 0.0f);
  b.stats.stalls = 3;
  aggregator.add(a);
  aggregator.add(b);
  a = row(0, 1, 2, 10.0f, 0.0f), b = row(1, 1, 2, 10.0f, 0.0f);
  a.stats.late_draws = 4, b.stats.late_draws = 5;
  aggregator.add(a);
  aggregator.add(b);
  const StatsFigures figures = aggregator.figures();
  EXPECT_EQ(figures.stall_frames, 1u);
  EXPECT_EQ(figures.late_draws, 9u);
}

TEST(StatsAggregator, RestFramesAreCountedApartFromTheMovingOnes) {
  StatsAggregator aggregator(2);
  // Frames 0..2 follow moving cameras (10 ms, 20 ms, 30 ms); frames 3..4
  // draw camera 3 again at rest, slower, one tile stalling, and frame 4
  // reaches the client from one tile only.
  for (std::uint64_t f = 0; f < 3; ++f) {
    for (int t = 0; t < 2; ++t) aggregator.add(row(t, f, f + 1, 10.0f * static_cast<float>(f + 1), 0.0f));
  }
  StatsRow a = row(0, 3, 3, 900.0f, 0.0f), b = row(1, 3, 3, 900.0f, 0.0f), c = row(0, 4, 3, 800.0f, 0.0f);
  for (StatsRow* r : {&a, &b, &c}) r->stats.refine = proto::kRefineRest, r->stats.triangles = 1000000;
  b.stats.stalls = 2;
  c.stats.refine |= proto::kRefineExact;
  aggregator.add(a);
  aggregator.add(b);
  aggregator.add(c);
  const StatsFigures figures = aggregator.figures();
  EXPECT_EQ(figures.frames_drawn, 3u);
  EXPECT_EQ(figures.rest_frames, 2u);
  EXPECT_EQ(figures.rows, 9u);
  EXPECT_EQ(figures.frame_ms_median, 20.0);
  EXPECT_EQ(figures.frame_ms_p95, 30.0);
  EXPECT_EQ(figures.stall_frames, 0u);
  EXPECT_EQ(figures.frames_missing_tile, 0u);
  EXPECT_LT(figures.triangles_median, 1000000.0);
}

TEST(StatsAggregator, ADuplicateRowDoesNotCountAsAnotherTile) {
  StatsAggregator aggregator(2);
  aggregator.add(row(0, 3, 4, 1.0f, 0.0f));
  aggregator.add(row(0, 3, 4, 1.0f, 0.0f));
  EXPECT_EQ(aggregator.tilesReported(3), 1);
  EXPECT_EQ(aggregator.figures().frames_missing_tile, 1u);
}

TEST(TileRecentStats, FpsFromArrivalsAndBarrierMedian) {
  TileRecentStats recent;
  EXPECT_DOUBLE_EQ(recent.fps(), 0.0);
  recent.add(0.0, 50.0f, 0.2f);
  EXPECT_DOUBLE_EQ(recent.fps(), 20.0);  // one frame: from frame_ms
  for (int i = 1; i <= 30; ++i) recent.add(i * 0.1, 50.0f, i <= 20 ? 0.2f : 0.4f);
  EXPECT_EQ(recent.count(), TileRecentStats::kWindow);
  EXPECT_NEAR(recent.fps(), 10.0, 1e-9);  // one frame per 0.1 s
  EXPECT_NEAR(recent.barrierMedianMs(), 0.4, 1e-6);
}

TEST(RunSummary, TextAndJsonCarryTheFigures) {
  RunSummary summary;
  summary.mode = "headless";
  summary.pace = "lockstep";
  summary.tiles = 4;
  summary.cameras_sent = 12;
  summary.thumbnails_received = 40;
  summary.figures.frames_drawn = 12;
  summary.figures.frame_ms_median = 31.25;
  summary.figures.frame_ms_p95 = 40.5;
  summary.figures.barrier_ms_median = 0.05;
  summary.mosaics = {"out/mosaic_000000.png", "out/mosaic_000010.png"};
  summary.output_files = {"out/stats.csv", "out/mosaic_000000.png", "out/mosaic_000010.png", "out/summary.txt"};
  const std::string text = summaryText(summary);
  for (const char* word : {"frames drawn", "cameras sent", "median 31.25 ms", "p95 40.50 ms", "barrier", "tile skew",
                           "missing", "thumbnails received", "out/stats.csv", "2 mosaic PNGs"}) {
    EXPECT_NE(text.find(word), std::string::npos) << word << " in\n" << text;
  }
  const nlohmann::json json = summaryJson(summary);
  EXPECT_EQ(json["frames_drawn"], 12);
  EXPECT_EQ(json["cameras_sent"], 12);
  EXPECT_EQ(json["tile_skew"], 0);
  EXPECT_DOUBLE_EQ(json["frame_ms_p95"].get<double>(), 40.5);
  EXPECT_EQ(json["output_files"].size(), 4u);
  EXPECT_EQ(json["status"], "ok");
}

TEST(StatsCsvWriter, HeaderAndOneLinePerRowVisibleAtOnce) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("tessera_stats_test_" + std::to_string(::getpid()) + ".csv")).string();
  StatsCsvWriter csv;
  std::string error;
  ASSERT_TRUE(csv.open(path, error)) << error;
  StatsRow r = row(3, 17, 18, 33.5f, 0.125f);
  r.column = 1;
  r.row = 1;
  r.stats.triangles = 123456;
  r.stats.chunks_drawn = 7;
  r.stats.chunks_total = 9;
  r.stats.draw_ms = 30.25f;
  r.stats.nodes_visible = 40, r.stats.nodes_drawn = 38, r.stats.stalls = 2, r.stats.late_draws = 5;
  r.stats.cache_hits = 36, r.stats.cache_misses = 4;
  r.stats.bytes_demand = 1000, r.stats.bytes_prefetch = 2000, r.stats.resident_bytes = 3000000;
  r.stats.visibility_ms = 1.5f, r.stats.fetch_wait_ms = 0.25f, r.stats.cpu_ms = 40.0f;
  r.stats.back_pixels = 12, r.stats.back_pass = proto::kBackPassDrawn;
  r.stats.refine = proto::kRefineRest, r.stats.lod_px = 0.25f;
  r.received_s = 1.5;
  csv.write(r);
  // Readable before close: each row is flushed whole.
  auto readAll = [&] {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  };
  const std::string expected =
      std::string(StatsCsvWriter::header()) + "\n" +
      "3,1,1,17,18,123456,7,9,0.000,0.000,30.250,0.000,0.125,33.500,"
      "1.500000,40,38,2,5,36,4,1000,2000,3000000,1.500,0.250,40.000,12,3,-1.000,0.000,refining,0.25\n";
  EXPECT_EQ(readAll(), expected);
  ASSERT_TRUE(csv.close(error)) << error;
  EXPECT_EQ(readAll(), expected);
  EXPECT_EQ(std::string(StatsCsvWriter::header()),
            "tile,column,row,frame,seq,triangles,chunks_drawn,chunks_total,sync_ms,cull_ms,"
            "draw_ms,readback_ms,barrier_ms,frame_ms,received_s,nodes_visible,nodes_drawn,stalls,late_draws,"
            "cache_hits,cache_misses,bytes_demand,bytes_prefetch,resident_bytes,visibility_ms,fetch_wait_ms,cpu_ms,"
            "back_pixels,back_pass,camera_age_ms,stale_ms,refine,lod_px");
  std::remove(path.c_str());
}

TEST(StatsAggregator, NamesTheTileThatHeldTheWallBack) {
  StatsAggregator aggregator(3);
  // Frames 0..9: tile 2 arrives last at the barrier by 40 ms; frames 10..19:
  // tile 0 by 1 ms; frame 20 lacks tile 1 and counts for nobody.
  for (std::uint64_t f = 0; f < 10; ++f) {
    aggregator.add(row(0, f, f + 1, 50.0f, 40.0f));
    aggregator.add(row(1, f, f + 1, 50.0f, 35.0f));
    aggregator.add(row(2, f, f + 1, 50.0f, 0.1f));
  }
  for (std::uint64_t f = 10; f < 20; ++f) {
    aggregator.add(row(0, f, f + 1, 10.0f, 0.5f));
    aggregator.add(row(1, f, f + 1, 10.0f, 1.5f));
    aggregator.add(row(2, f, f + 1, 10.0f, 1.0f));
  }
  aggregator.add(row(0, 20, 21, 10.0f, 0.0f));
  aggregator.add(row(2, 20, 21, 10.0f, 9.0f));
  const StatsFigures figures = aggregator.figures();
  ASSERT_EQ(figures.hold_back.size(), 3u);
  EXPECT_EQ(figures.hold_back[0].tile, 2);
  EXPECT_EQ(figures.hold_back[0].frames_last, 10u);
  EXPECT_NEAR(figures.hold_back[0].others_waited_ms, 10 * 39.9, 1e-3);
  EXPECT_EQ(figures.hold_back[1].tile, 0);
  EXPECT_EQ(figures.hold_back[1].frames_last, 10u);
  EXPECT_NEAR(figures.hold_back[1].others_waited_ms, 10.0, 1e-4);
  EXPECT_EQ(figures.hold_back[2].tile, 1);
  EXPECT_EQ(figures.hold_back[2].frames_last, 0u);
  EXPECT_TRUE(StatsAggregator(1).figures().hold_back.empty());
}

TEST(StatsCsvWriter, UnwritablePathIsAnError) {
  StatsCsvWriter csv;
  std::string error;
  EXPECT_FALSE(csv.open("/nonexistent-dir/stats.csv", error));
  EXPECT_NE(error.find("/nonexistent-dir/stats.csv"), std::string::npos);
}

}  // namespace
}  // namespace tessera::client
