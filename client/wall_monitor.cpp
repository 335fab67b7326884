// The client's view of the wall, folded from hub events: per-tile link state
// and newest seq, stats rows into the aggregator/CSV/labels, thumbnails into
// the mosaic. O(1) per event except the thumbnail copy.
#include "client/wall_monitor.h"

#include <algorithm>
#include <cstdio>

#include "client/client_log.h"

namespace tessera::client {

namespace {

MosaicLayout provisionalLayout(const WallConfig& wall) {
  return layoutMosaic(wall, std::max(1, wall.tile_width_px / 8),
                      std::max(1, wall.tile_height_px / 8));
}

}  // namespace

WallMonitor::WallMonitor(const WallConfig& wall)
    : wall_(wall),
      tiles_(static_cast<std::size_t>(wall.tileCount())),
      mosaic_(std::make_unique<Mosaic>(provisionalLayout(wall))),
      aggregator_(std::max(1, wall.tileCount())) {}

int WallMonitor::connectedCount() const {
  return static_cast<int>(
      std::count_if(tiles_.begin(), tiles_.end(), [](const TileState& t) { return t.connected; }));
}

void WallMonitor::apply(const HubEvent& event) {
  if (event.tile < 0 || event.tile >= wall_.tileCount()) return;
  TileState& tile = tiles_[static_cast<std::size_t>(event.tile)];
  switch (event.kind) {
    case HubEvent::Kind::kTileConnected:
      tile.connected = true;
      tile.hello_seen = true;
      if (!layout_from_hello_) {
        // The first kHello fixes the mosaic scale for the whole run.
        layout_from_hello_ = true;
        mosaic_ = std::make_unique<Mosaic>(
            layoutMosaic(wall_, static_cast<int>(event.hello.thumb_width_px),
                         static_cast<int>(event.hello.thumb_height_px)));
      }
      ++version_;
      break;
    case HubEvent::Kind::kTileDisconnected:
      tile.connected = false;
      ++version_;
      break;
    case HubEvent::Kind::kFrameStats: {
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
      row.received_s = std::chrono::duration<double>(event.received - start_).count();
      aggregator_.add(row);
      if (csv_ != nullptr) csv_->write(row);
      tile.recent.add(row.received_s, row.stats.frame_ms, row.stats.barrier_ms);
      tile.reported_seq = std::max(tile.reported_seq, row.stats.seq);
      if (!any_frame_ || row.stats.frame > last_frame_) last_frame_ = row.stats.frame;
      any_frame_ = true;
      if (aggregator_.tilesReported(row.stats.frame) == wall_.tileCount()) {
        completed_.push_back(row.stats.frame);
      }
      ++version_;
      break;
    }
    case HubEvent::Kind::kThumbnail: {
      const proto::Thumbnail& thumbnail = event.thumbnail;
      if (thumbnail.seq > sent_seq_) {
        ++stale_thumbnails_;
        if (!tile.warned_stale_thumbnail) {
          tile.warned_stale_thumbnail = true;
          logWarning("tile " + describeTiles(wall_, {event.tile}) + " sent a thumbnail of camera " +
                     "seq " + std::to_string(thumbnail.seq) + ", which this client has not sent " +
                     "(left over from an earlier client?); ignoring such thumbnails");
        }
        break;
      }
      RgbImage image;
      image.width = thumbnail.width;
      image.height = thumbnail.height;
      image.pixels = thumbnail.rgb;
      if (image.pixels.size() != static_cast<std::size_t>(image.width) * image.height * 3) break;
      mosaic_->setThumbnail(event.tile, std::move(image), thumbnail.frame, thumbnail.seq);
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
    const bool current = mosaic_->hasThumbnail(t) && mosaic_->thumbnailSeq(t) >= seq &&
                         mosaic_->thumbnailSeq(t) <= sent_seq_;
    if (!current) tiles.push_back(t);
  }
  return tiles;
}

std::vector<std::uint64_t> WallMonitor::takeCompletedFrames() {
  std::vector<std::uint64_t> frames;
  frames.swap(completed_);
  return frames;
}

std::vector<std::vector<std::string>> WallMonitor::labels() const {
  std::vector<std::vector<std::string>> labels(tiles_.size());
  for (std::size_t t = 0; t < tiles_.size(); ++t) {
    const TileConfig& config = wall_.tiles[t];
    const TileState& tile = tiles_[t];
    char line[96];
    std::snprintf(line, sizeof line, "%zu (%d,%d)", t, config.column, config.row);
    labels[t].push_back(line);
    if (!tile.connected) {
      labels[t].push_back(tile.hello_seen ? "disconnected" : "not connected");
    } else if (tile.recent.count() == 0) {
      labels[t].push_back("connected");
    } else {
      std::snprintf(line, sizeof line, "%.1f fps", tile.recent.fps());
      labels[t].push_back(line);
      std::snprintf(line, sizeof line, "bar %.2f ms", tile.recent.barrierMedianMs());
      labels[t].push_back(line);
    }
  }
  return labels;
}

RgbImage WallMonitor::composeMosaic(int zoom) {
  bool labels_drawn = true;
  RgbImage image = mosaic_->compose(labels(), &labels_drawn, zoom);
  if (!labels_drawn && !warned_no_font_) {
    warned_no_font_ = true;
    logWarning("no font found for the mosaic labels (install fonts-dejavu-core); "
               "mosaics are written without them");
  }
  return image;
}

}  // namespace tessera::client
