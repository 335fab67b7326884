// Aggregation of per-tile frame stats: per frame the slowest tile's frame
// time and the range of seq values drawn (a range wider than one value is a
// tile skew, invariant 2). Percentiles by sorting: O(n log n) at the end.
#include "client/stats.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace tessera::client {

namespace {
constexpr std::size_t kSkewedFramesListed = 16;
}

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const std::size_t n = values.size();
  std::sort(values.begin(), values.end());
  if (n % 2 == 1) return values[n / 2];
  return 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double percentileNearestRank(std::vector<double> values, double p) {
  assert(p > 0.0 && p <= 100.0);
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = std::ceil(p / 100.0 * static_cast<double>(values.size()));
  const std::size_t index = static_cast<std::size_t>(std::max(rank, 1.0)) - 1;
  return values[std::min(index, values.size() - 1)];
}

StatsAggregator::StatsAggregator(int tile_count) : tile_count_(tile_count) { assert(tile_count >= 1); }

void StatsAggregator::add(const StatsRow& row) {
  assert(row.tile >= 0 && row.tile < tile_count_);
  ++rows_;
  barrier_ms_.push_back(row.stats.barrier_ms);
  auto [it, inserted] = frames_.try_emplace(row.stats.frame);
  FrameAggregate& frame = it->second;
  if (inserted) {
    frame.tiles.assign(static_cast<std::size_t>(tile_count_), false);
    frame.min_seq = frame.max_seq = row.stats.seq;
    frame.max_frame_ms = row.stats.frame_ms;
    frame.min_barrier_ms = frame.max_barrier_ms = row.stats.barrier_ms;
    frame.min_barrier_tile = row.tile;
  } else {
    if (row.stats.barrier_ms < frame.min_barrier_ms) {
      frame.min_barrier_ms = row.stats.barrier_ms;
      frame.min_barrier_tile = row.tile;
    }
    frame.max_barrier_ms = std::max(frame.max_barrier_ms, row.stats.barrier_ms);
    frame.min_seq = std::min(frame.min_seq, row.stats.seq);
    frame.max_seq = std::max(frame.max_seq, row.stats.seq);
    frame.max_frame_ms = std::max(frame.max_frame_ms, static_cast<double>(row.stats.frame_ms));
  }
  frame.triangles += row.stats.triangles;
  frame.stalled = frame.stalled || row.stats.stalls > 0;
  frame.rest = frame.rest || (row.stats.refine & proto::kRefineRest) != 0;
  frame.lod_px = std::max(frame.lod_px, row.stats.lod_px);
  late_draws_ += row.stats.late_draws;
  bytes_demand_ += row.stats.bytes_demand;
  bytes_prefetch_ += row.stats.bytes_prefetch;
  resident_bytes_max_ = std::max(resident_bytes_max_, row.stats.resident_bytes);
  cpu_ms_sum_ += row.stats.cpu_ms;
  if (row.camera_age_ms >= 0.0) {
    camera_age_ms_sum_ += row.camera_age_ms;
    camera_age_ms_max_ = std::max(camera_age_ms_max_, row.camera_age_ms);
    ++camera_age_rows_;
  }
  if (!frame.tiles[static_cast<std::size_t>(row.tile)]) {
    frame.tiles[static_cast<std::size_t>(row.tile)] = true;
    ++frame.distinct_tiles;
  }
}

int StatsAggregator::tilesReported(std::uint64_t frame) const {
  const auto it = frames_.find(frame);
  return it == frames_.end() ? 0 : it->second.distinct_tiles;
}

StatsFigures StatsAggregator::figures() const {
  StatsFigures figures;
  figures.rows = rows_;
  for (const auto& [number, frame] : frames_) figures.rest_frames += frame.rest;
  figures.frames_drawn = frames_.size() - figures.rest_frames;
  std::vector<TileHoldBack> hold_back;
  if (tile_count_ > 1) {
    hold_back.resize(static_cast<std::size_t>(tile_count_));
    for (int t = 0; t < tile_count_; ++t) hold_back[static_cast<std::size_t>(t)].tile = t;
  }
  std::vector<double> frame_ms, triangles, lod_px;
  frame_ms.reserve(frames_.size());
  triangles.reserve(frames_.size());
  for (const auto& [number, frame] : frames_) {
    if (frame.rest) continue;
    frame_ms.push_back(frame.max_frame_ms);
    lod_px.push_back(frame.lod_px);
    triangles.push_back(static_cast<double>(frame.triangles));
    figures.stall_frames += frame.stalled;
    if (frame.min_seq != frame.max_seq) {
      ++figures.tile_skew;
      if (figures.skewed_frames.size() < kSkewedFramesListed) {
        figures.skewed_frames.push_back(number);
      }
    }
    if (frame.distinct_tiles < tile_count_) {
      ++figures.frames_missing_tile;
    } else if (!hold_back.empty()) {
      TileHoldBack& last = hold_back[static_cast<std::size_t>(frame.min_barrier_tile)];
      ++last.frames_last;
      last.others_waited_ms += frame.max_barrier_ms - frame.min_barrier_ms;
    }
  }
  std::stable_sort(hold_back.begin(), hold_back.end(), [](const TileHoldBack& a, const TileHoldBack& b) {
    return a.others_waited_ms > b.others_waited_ms;
  });
  figures.hold_back = std::move(hold_back);
  if (camera_age_rows_ > 0) {
    figures.camera_age_ms_max = camera_age_ms_max_;
    figures.camera_age_ms_mean = camera_age_ms_sum_ / static_cast<double>(camera_age_rows_);
  }
  figures.triangles_median = median(std::move(triangles));
  if (!lod_px.empty()) {
    figures.lod_px_min = *std::min_element(lod_px.begin(), lod_px.end());
    figures.lod_px_max = *std::max_element(lod_px.begin(), lod_px.end());
    figures.lod_px_median = median(std::move(lod_px));
  }
  figures.late_draws = late_draws_;
  figures.bytes_demand = bytes_demand_;
  figures.bytes_prefetch = bytes_prefetch_;
  figures.resident_bytes_max = resident_bytes_max_;
  figures.cpu_ms_mean = rows_ > 0 ? cpu_ms_sum_ / static_cast<double>(rows_) : 0.0;
  figures.frame_ms_median = median(frame_ms);
  figures.frame_ms_p95 = percentileNearestRank(std::move(frame_ms), 95.0);
  figures.barrier_ms_median = median(barrier_ms_);
  return figures;
}

void TileRecentStats::add(double received_s, float frame_ms, float barrier_ms) {
  samples_.push_back({received_s, frame_ms, barrier_ms});
  if (samples_.size() > kWindow) samples_.pop_front();
}

double TileRecentStats::fps() const {
  if (samples_.empty()) return 0.0;
  if (samples_.size() >= 2) {
    const double span_s = samples_.back().received_s - samples_.front().received_s;
    if (span_s > 0.0) return static_cast<double>(samples_.size() - 1) / span_s;
  }
  const float frame_ms = samples_.back().frame_ms;
  return frame_ms > 0.0f ? 1000.0 / frame_ms : 0.0;
}

double TileRecentStats::barrierMedianMs() const {
  std::vector<double> values;
  values.reserve(samples_.size());
  for (const Sample& sample : samples_) values.push_back(sample.barrier_ms);
  return median(std::move(values));
}

}  // namespace tessera::client
