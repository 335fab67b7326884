// The client's view of the wall, folded from hub events: per-tile link state
// and newest seq, stats rows into the aggregator/CSV/labels, thumbnails into
// the mosaic. O(1) per event except the thumbnail copy.
#include "client/wall_monitor.h"

#include <algorithm>
#include <cstdio>

#include "client/client_log.h"
#include "common/thumbnail_factor.h"

namespace tessera::client {

namespace {

MosaicLayout provisionalLayout(const WallConfig& wall) {
  const int f = autoThumbFactor(wall);
  return layoutMosaic(wall, std::max(1, (wall.tile_width_px + f - 1) / f),
                      std::max(1, (wall.tile_height_px + f - 1) / f));
}

}  // namespace

WallMonitor::WallMonitor(const WallConfig& wall)
    : wall_(wall),
      tiles_(static_cast<std::size_t>(wall.tileCount())),
      mosaic_(std::make_unique<Mosaic>(provisionalLayout(wall))),
      aggregator_(std::max(1, wall.tileCount())) {}

void WallMonitor::setSentSeq(std::uint64_t seq) {
  sent_seq_ = seq;
  if (send_times_.empty()) {
    send_times_.resize(kSendTimes);
    send_seqs_.assign(kSendTimes, 0);
  }
  send_times_[seq % kSendTimes] = std::chrono::steady_clock::now();
  send_seqs_[seq % kSendTimes] = seq;
}

std::uint64_t WallMonitor::wallFrame(int t, std::uint64_t server_frame) {
  TileState& tile = tiles_[static_cast<std::size_t>(t)];
  if (tile.check_restart) {
    tile.check_restart = false;
    if (!tile.any_server_frame) {
      tile.run = run_offsets_.size() - 1;  // never drew before: it belongs to the newest run
    } else if (server_frame < tile.max_server_frame) {
      // Frame numbers never fall within one server run: this is a new one.
      // (Equal is the same run: a reconnected link repeats its last frame's
      // statistics, or its thumbnail arrives late. A run that drew only its
      // frame 0 before another run began is taken for the same run.)
      tile.run += 1;
      tile.any_server_frame = false;
      tile.max_server_frame = 0;
      if (tile.run >= run_offsets_.size()) {
        run_offsets_.push_back(any_wall_frame_ ? max_wall_frame_ + 1 : 0);
        logInfo("tile " + describeTiles(wall_, {t}) + " is a new server run (its frames count from " +
                std::to_string(server_frame) + " again): run " + std::to_string(tile.run + 1) +
                ", numbered from wall frame " + std::to_string(run_offsets_.back()) + " on");
      }
    }
  }
  tile.max_server_frame = std::max(tile.max_server_frame, server_frame);
  tile.any_server_frame = true;
  const std::uint64_t frame = run_offsets_[std::min(tile.run, run_offsets_.size() - 1)] + server_frame;
  max_wall_frame_ = any_wall_frame_ ? std::max(max_wall_frame_, frame) : frame;
  any_wall_frame_ = true;
  return frame;
}

void WallMonitor::tileConnected(int t, std::chrono::steady_clock::time_point when) {
  TileState& tile = tiles_[static_cast<std::size_t>(t)];
  if (tile.hello_seen) tile.check_restart = true;
  tile.connected = true;
  tile.hello_seen = true;
  mosaic_->setMissing(t, false);
  if (!tile.missing_since) return;
  const double away_s = std::chrono::duration<double>(when - *tile.missing_since).count();
  tile.missing_s += away_s;
  tile.missing_since.reset();
  bool whole = true;
  for (const TileState& other : tiles_) whole = whole && !other.missing_since;
  char text[160];
  std::snprintf(text, sizeof text, " is back after %.1f s (%d of %d tiles connected)", away_s, connectedCount(),
                wall_.tileCount());
  logInfo("tile " + describeTiles(wall_, {t}) + text);
  if (whole && wall_missing_since_) {
    const double outage_s = std::chrono::duration<double>(when - *wall_missing_since_).count();
    outage_s_ += outage_s;
    wall_missing_since_.reset();
    std::snprintf(text, sizeof text, "every tile is back after %.1f s: the wall resumes", outage_s);
    logInfo(text);
  }
}

void WallMonitor::tileDisconnected(int t, std::chrono::steady_clock::time_point when, const std::string& reason) {
  TileState& tile = tiles_[static_cast<std::size_t>(t)];
  const bool was_connected = tile.connected;
  tile.connected = false;
  // An empty reason: the client itself closed the link (stop()).
  if (closing_ || reason.empty() || !was_connected) return;
  mosaic_->setMissing(t, true);
  ++tile.disconnects;
  if (!tile.missing_since) tile.missing_since = when;
  if (!wall_missing_since_) {
    ++outages_;
    wall_missing_since_ = when;
  }
  const int left = connectedCount();
  logWarning("tile " + describeTiles(wall_, {t}) + " left the wall: " + reason + "; " + std::to_string(left) + " of " +
             std::to_string(wall_.tileCount()) +
             " tiles connected. The wall waits for it to come back; the mosaic keeps its last picture, marked");
  if (left == 0) {
    logWarning("every tile is gone (the server job ended?): waiting for the servers to be started again" +
               (restart_hint_.empty() ? std::string() : " (" + restart_hint_ + ")"));
  }
}

WallMonitor::Faults WallMonitor::faults(std::chrono::steady_clock::time_point now) const {
  Faults f;
  for (std::size_t t = 0; t < tiles_.size(); ++t) {
    const TileState& tile = tiles_[t];
    if (tile.disconnects == 0) continue;
    TileFaults tf;
    tf.tile = static_cast<int>(t);
    tf.disconnects = tile.disconnects;
    tf.missing_s = tile.missing_s;
    if (tile.missing_since) tf.missing_s += std::chrono::duration<double>(now - *tile.missing_since).count();
    f.tiles.push_back(tf);
  }
  f.outages = outages_;
  f.outage_s = outage_s_;
  if (wall_missing_since_) f.outage_s += std::chrono::duration<double>(now - *wall_missing_since_).count();
  f.server_runs = static_cast<int>(run_offsets_.size());
  return f;
}

int WallMonitor::connectedCount() const {
  return static_cast<int>(std::count_if(tiles_.begin(), tiles_.end(), [](const TileState& t) { return t.connected; }));
}

void WallMonitor::apply(const HubEvent& event) {
  if (event.tile < 0 || event.tile >= wall_.tileCount()) return;
  TileState& tile = tiles_[static_cast<std::size_t>(event.tile)];
  switch (event.kind) {
    case HubEvent::Kind::kTileConnected:
      if (!layout_from_hello_) {
        // The first kHello fixes the mosaic scale for the whole run.
        layout_from_hello_ = true;
        mosaic_ = std::make_unique<Mosaic>(layoutMosaic(wall_, static_cast<int>(event.hello.thumb_width_px),
                                                        static_cast<int>(event.hello.thumb_height_px)));
      }
      tileConnected(event.tile, event.received);
      ++version_;
      break;
    case HubEvent::Kind::kTileDisconnected:
      tileDisconnected(event.tile, event.received, event.reason);
      ++version_;
      break;
    case HubEvent::Kind::kFrameStats: {
      // After a reconnection a server sends its last frame's statistics
      // again (the original may have been lost with the link); a copy of a
      // row already received is dropped here.
      if (tile.any_stats && event.stats.frame == tile.last_stats_frame && event.stats.seq == tile.reported_seq) {
        break;
      }
      if (event.stats.seq > sent_seq_) {
        ++stale_rows_;
        if (!tile.warned_stale) {
          tile.warned_stale = true;
          logWarning("tile " + describeTiles(wall_, {event.tile}) + " reported camera seq " +
                     std::to_string(event.stats.seq) + ", which this client has not sent (left " +
                     "over from an earlier client?); ignoring such frame stats");
        }
        break;
      }
      const TileConfig& config = wall_.tiles[static_cast<std::size_t>(event.tile)];
      StatsRow row;
      row.tile = event.tile;
      row.column = config.column;
      row.row = config.row;
      row.stats = event.stats;
      row.stats.frame = wallFrame(event.tile, event.stats.frame);
      row.received_s = std::chrono::duration<double>(event.received - start_).count();
      if (!send_seqs_.empty() && send_seqs_[row.stats.seq % kSendTimes] == row.stats.seq) {
        row.camera_age_ms =
            std::chrono::duration<double, std::milli>(event.received - send_times_[row.stats.seq % kSendTimes]).count();
      }
      if (const std::uint64_t newer = row.stats.seq + 1;
          !send_seqs_.empty() && send_seqs_[newer % kSendTimes] == newer) {
        row.stale_ms =
            std::max(0.0, std::chrono::duration<double, std::milli>(event.received - send_times_[newer % kSendTimes])
                              .count());
      }
      aggregator_.add(row);
      if (csv_ != nullptr) csv_->write(row);
      tile.recent.add(row.received_s, row.stats.frame_ms, row.stats.barrier_ms);
      tile.reported_seq = std::max(tile.reported_seq, row.stats.seq);
      tile.refine = row.stats.refine;
      if ((row.stats.refine & proto::kRefineExact) != 0 && tile.exact_seq != row.stats.seq) {
        tile.exact_seq = row.stats.seq;
        tile.exact_at = event.received;
      }
      tile.any_stats = true;
      tile.last_stats_frame = event.stats.frame;
      if (!any_frame_ || row.stats.frame > last_frame_) last_frame_ = row.stats.frame;
      any_frame_ = true;
      if (aggregator_.tilesReported(row.stats.frame) == wall_.tileCount()) {
        completed_.push_back(row.stats.frame);
      }
      ++version_;
      break;
    }
    case HubEvent::Kind::kSceneBounds: {
      const Box3 box = proto::boxOf(event.bounds);
      const bool changed = !scene_bounds_ || scene_bounds_->min != box.min || scene_bounds_->max != box.max ||
                           scene_triangles_ != event.bounds.triangles;
      scene_bounds_ = box;
      scene_triangles_ = event.bounds.triangles;
      if (changed) {
        char text[256];
        if (box.empty()) {
          std::snprintf(text, sizeof text,
                        "tile 0 reports an empty scene (or one beyond +-1e12 m): views fit "
                        "the unit sphere at the origin");
        } else {
          std::snprintf(text, sizeof text, "scene: %llu triangles within [%.9g, %.9g, %.9g] .. [%.9g, %.9g, %.9g] m",
                        static_cast<unsigned long long>(event.bounds.triangles), box.min.x, box.min.y, box.min.z,
                        box.max.x, box.max.y, box.max.z);
        }
        logInfo(text);
      }
      break;
    }
    case HubEvent::Kind::kThumbnail: {
      const proto::Thumbnail& thumbnail = event.thumbnail;
      if (thumbnail.seq > sent_seq_) {
        ++stale_thumbnails_;
        if (!tile.warned_stale_thumbnail) {
          tile.warned_stale_thumbnail = true;
          logWarning("tile " + describeTiles(wall_, {event.tile}) + " sent a thumbnail of camera " + "seq " +
                     std::to_string(thumbnail.seq) + ", which this client has not sent " +
                     "(left over from an earlier client?); ignoring such thumbnails");
        }
        break;
      }
      RgbImage image;
      image.width = thumbnail.width;
      image.height = thumbnail.height;
      image.pixels = thumbnail.rgb;
      if (image.pixels.size() != static_cast<std::size_t>(image.width) * image.height * 3) break;
      mosaic_->setThumbnail(event.tile, std::move(image), wallFrame(event.tile, thumbnail.frame), thumbnail.seq);
      ++version_;
      break;
    }
  }
}

std::vector<int> WallMonitor::tilesBelowSeq(std::uint64_t seq) const {
  std::vector<int> tiles;
  for (std::size_t t = 0; t < tiles_.size(); ++t) {
    if (tiles_[t].reported_seq < seq) tiles.push_back(static_cast<int>(t));
  }
  return tiles;
}

std::vector<int> WallMonitor::tilesWithThumbnailBelowSeq(std::uint64_t seq) const {
  std::vector<int> tiles;
  for (int t = 0; t < wall_.tileCount(); ++t) {
    const bool current =
        mosaic_->hasThumbnail(t) && mosaic_->thumbnailSeq(t) >= seq && mosaic_->thumbnailSeq(t) <= sent_seq_;
    if (!current) tiles.push_back(t);
  }
  return tiles;
}

std::vector<std::uint64_t> WallMonitor::takeCompletedFrames() {
  std::vector<std::uint64_t> frames;
  frames.swap(completed_);
  return frames;
}

std::optional<double> WallMonitor::exactAfterS(std::uint64_t seq) const {
  if (send_seqs_.empty() || send_seqs_[seq % kSendTimes] != seq) return std::nullopt;
  std::chrono::steady_clock::time_point last = send_times_[seq % kSendTimes];
  for (const TileState& tile : tiles_) {
    if (tile.exact_seq != seq) return std::nullopt;
    last = std::max(last, tile.exact_at);
  }
  return std::chrono::duration<double>(last - send_times_[seq % kSendTimes]).count();
}

std::vector<std::vector<std::string>> WallMonitor::labels() const {
  std::vector<std::vector<std::string>> labels(tiles_.size());
  for (std::size_t t = 0; t < tiles_.size(); ++t) {
    const TileConfig& config = wall_.tiles[t];
    const TileState& tile = tiles_[t];
    char line[96];
    // A projector's area is too long a label for a thumbnail: its number alone.
    const char* proven = proven_ && tile.connected ? " proven" : "";
    if (wall_.layout == WallLayout::kAreas) {
      std::snprintf(line, sizeof line, "%zu%s", t, proven);
    } else {
      std::snprintf(line, sizeof line, "%zu (%d,%d)%s", t, config.column, config.row, proven);
    }
    labels[t].push_back(line);
    if (!tile.connected) {
      labels[t].push_back(tile.hello_seen ? "MISSING: disconnected" : "not connected");
    } else if (tile.recent.count() == 0) {
      labels[t].push_back("connected");
    } else {
      std::snprintf(line, sizeof line, "%.1f fps", tile.recent.fps());
      labels[t].push_back(line);
      std::snprintf(line, sizeof line, "bar %.2f ms", tile.recent.barrierMedianMs());
      labels[t].push_back(line);
      if ((tile.refine & proto::kRefineRest) != 0) {
        labels[t].push_back((tile.refine & proto::kRefineExact) != 0 ? "exact" : "refining");
      }
    }
  }
  return labels;
}

RgbImage WallMonitor::composeMosaic(int zoom) {
  bool labels_drawn = true;
  RgbImage image = mosaic_->compose(labels(), &labels_drawn, zoom);
  if (!labels_drawn && !warned_no_font_) {
    warned_no_font_ = true;
    logWarning(
        "no font found for the mosaic labels (install fonts-dejavu-core); "
        "mosaics are written without them");
  }
  return image;
}

}  // namespace tessera::client
