// Frame statistics as the client aggregates them: one row per tile per drawn
// frame (a kFrameStats plus where and when it arrived), the run's figures
// over all rows (frame time percentiles, barrier wait, tile skew) and each
// tile's recent rate for the mosaic labels.
//
// Not thread-safe: the main thread owns these.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <vector>

#include "common/protocol.h"

namespace tessera::client {

struct StatsRow {
  int tile = 0;
  int column = 0;
  int row = 0;
  proto::FrameStats stats;
  double received_s = 0.0;  // seconds since playback start (steady clock)
  // From the moment this client sent the frame's camera to the moment the
  // row arrived, ms; negative when the send time is no longer known.
  double camera_age_ms = -1.0;
  // How long before the row arrived this client had sent a newer camera
  // (seq + 1) than the one drawn, ms; 0 when it had not (yet), or the send
  // time is no longer known. The wall owes the frame no newer camera than
  // the tiles held when the frame began, so this stays under the frame's
  // time plus the barrier wait before it (and the link's latency).
  double stale_ms = 0.0;
};

// How much one tile held the wall back: frames it reached the barrier last
// (its wait was the shortest of the frame's tiles), and the sum over those
// frames of how much longer the tile that waited most had to wait, ms.
struct TileHoldBack {
  int tile = 0;
  std::uint64_t frames_last = 0;
  double others_waited_ms = 0.0;
};

// Frames drawn at rest (refine has kRefineRest: the tiles drew the resting
// camera again, finer) are counted apart: every figure below but rows,
// rest_frames, the barrier wait, bytes, the cache and CPU time is over the
// frames drawn for cameras that moved.
struct StatsFigures {
  std::uint64_t rows = 0;
  std::uint64_t frames_drawn = 0;            // distinct `frame` values seen, rest frames left out
  std::uint64_t rest_frames = 0;             // distinct `frame` values drawn at rest
  double frame_ms_median = 0.0;              // per frame: the largest frame_ms over its tiles
  double frame_ms_p95 = 0.0;                 // nearest-rank 95th percentile of the same
  double barrier_ms_median = 0.0;            // over all rows
  std::uint64_t tile_skew = 0;               // frames whose tiles drew different seq values
  std::uint64_t frames_missing_tile = 0;     // frames not reported by every tile
  std::vector<std::uint64_t> skewed_frames;  // the first few skewed frame numbers
  // Out-of-core figures (0 for an in-memory scene).
  double triangles_median = 0.0;  // per frame: triangles drawn summed over its tiles
  // The LOD threshold the frames chose (the largest of a frame's tiles; all
  // 0 without levels of detail).
  double lod_px_median = 0.0, lod_px_min = 0.0, lod_px_max = 0.0;
  std::uint64_t stall_frames = 0;        // frames where some tile drew a node coarser than wanted, or not at all
  std::uint64_t late_draws = 0;          // wanted levels drawn at the end of their frame once they arrived, all tiles
  std::uint64_t bytes_demand = 0;        // read from disk on demand, all tiles
  std::uint64_t bytes_prefetch = 0;      // read from disk by prefetching, all tiles
  std::uint64_t resident_bytes_max = 0;  // largest geometry cache of any tile
  double cpu_ms_mean = 0.0;              // server CPU time per frame, mean over all rows
  // Over the frames every tile reported, for walls of two tiles or more; one
  // entry per tile, the one that held the wall back most (largest
  // others_waited_ms) first. Empty for one tile.
  std::vector<TileHoldBack> hold_back;
  // camera_age_ms over the rows that know it; 0 when none does.
  double camera_age_ms_max = 0.0;
  double camera_age_ms_mean = 0.0;
};

// Median of `values` (the mean of the two middle ones for an even count); 0
// for none.
double median(std::vector<double> values);
// Nearest-rank percentile, `p` in (0,100]: the smallest value with at least p%
// of the values at or below it; 0 for none.
double percentileNearestRank(std::vector<double> values, double p);

// Keeps every frame (the summary's medians and percentiles are exact over the
// whole run): about 100 bytes per frame plus 8 bytes per row. An interactive
// session at 60 fps on 16 tiles grows by about 50 MB an hour; the live labels
// do not use it (they read TileRecentStats, which is bounded). Bounding it for
// long interactive sessions needs approximate quantiles; not done yet.
class StatsAggregator {
 public:
  // `tile_count` >= 1: the tiles every frame should be reported by.
  explicit StatsAggregator(int tile_count);

  // `row.tile` must be in 0..tile_count-1.
  void add(const StatsRow& row);
  // How many distinct tiles have reported `frame` so far.
  int tilesReported(std::uint64_t frame) const;
  StatsFigures figures() const;

 private:
  struct FrameAggregate {
    double max_frame_ms = 0.0;
    std::uint64_t triangles = 0;
    bool stalled = false;
    std::uint64_t min_seq = 0, max_seq = 0;
    std::vector<bool> tiles;
    int distinct_tiles = 0;
    float min_barrier_ms = 0.0f, max_barrier_ms = 0.0f;
    int min_barrier_tile = 0;
    bool rest = false;  // some tile drew it at rest
    float lod_px = 0.0f;
  };
  int tile_count_;
  std::uint64_t rows_ = 0;
  std::map<std::uint64_t, FrameAggregate> frames_;
  std::vector<double> barrier_ms_;
  std::uint64_t bytes_demand_ = 0, bytes_prefetch_ = 0, resident_bytes_max_ = 0, late_draws_ = 0;
  double cpu_ms_sum_ = 0.0;
  double camera_age_ms_sum_ = 0.0, camera_age_ms_max_ = 0.0;
  std::uint64_t camera_age_rows_ = 0;
};

// A tile's recent frames, for the labels: the rate at which its frames
// arrived and its median barrier wait, over the last kWindow frames.
class TileRecentStats {
 public:
  static constexpr std::size_t kWindow = 16;

  void add(double received_s, float frame_ms, float barrier_ms);
  // Frames per second from arrival times; from 1000/frame_ms while fewer than
  // two frames arrived (0 when none did).
  double fps() const;
  double barrierMedianMs() const;
  std::size_t count() const { return samples_.size(); }

 private:
  struct Sample {
    double received_s;
    float frame_ms;
    float barrier_ms;
  };
  std::deque<Sample> samples_;
};

}  // namespace tessera::client
