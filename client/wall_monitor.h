// What the client knows about the running wall, built from the hub's events:
// which tiles are connected, the newest seq each tile drew, the frame stats
// (aggregated, streamed to stats.csv, and kept per tile for the labels) and
// the mosaic of the newest thumbnails. The headless player and the
// interactive window both feed their events through one of these.
//
// Faults: a tile that leaves the wall is logged (with how many are left, and
// a hint on restarting the servers once none is), marked missing in the
// mosaic (its last picture stays), and its time away is counted. A server
// that comes back as a new run (its frame numbers start again from 0: the
// MPI job was started anew) is told apart from a link that reconnected
// (frame numbers go on): the new run's frames are renumbered to follow the
// wall's last frame, so frame numbers in stats.csv, the summary and the
// mosaic names keep growing over restarts.
//
// Not thread-safe: the main thread owns it.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "client/mosaic.h"
#include "client/stats.h"
#include "client/stats_csv.h"
#include "client/tile_hub.h"
#include "common/wall.h"

namespace tessera::client {

class WallMonitor {
 public:
  // `wall` must outlive the monitor. Until a tile's kHello gives the
  // thumbnail size, the mosaic assumes the servers' automatic factor
  // (common/thumbnail_factor.h).
  explicit WallMonitor(const WallConfig& wall);

  // Zero of the stats rows' received_s.
  void setPlaybackStart(std::chrono::steady_clock::time_point start) { start_ = start; }
  // Rows also go to `csv` (not owned; may be null).
  void setCsv(StatsCsvWriter* csv) { csv_ = csv; }

  // The newest seq this client has sent. Frame stats and thumbnails naming a
  // larger seq cannot be about this client's cameras (a server's leftover from
  // an earlier client): they are ignored, with one warning per tile and kind,
  // so that a restarted client's mosaic never shows the dead client's view.
  // Also remembers when `seq` was sent (now), for the rows' camera_age_ms;
  // the last kSendTimes seqs are kept.
  void setSentSeq(std::uint64_t seq);
  static constexpr std::size_t kSendTimes = 1 << 16;

  // Appended to the log line that says every tile is gone, e.g. "start them
  // with --client HOST:7450".
  void setRestartHint(std::string hint) { restart_hint_ = std::move(hint); }
  // From now on disconnections are the expected end of the run (the servers
  // were told to quit): neither logged nor counted as faults.
  void setClosing() { closing_ = true; }
  // The client requires a shared secret: a connected tile has proved it,
  // and its label says so.
  void setProvenTiles(bool proven) { proven_ = proven; }

  void apply(const HubEvent& event);
  // kFrameStats and kThumbnail ignored by the rule above.
  std::uint64_t staleRows() const { return stale_rows_; }
  std::uint64_t staleThumbnails() const { return stale_thumbnails_; }

  bool connected(int tile) const { return tiles_[static_cast<std::size_t>(tile)].connected; }
  int connectedCount() const;
  // Since when some tile has been missing (left the wall and not back);
  // nullopt while every tile that ever connected is connected.
  std::optional<std::chrono::steady_clock::time_point> missingSince() const { return wall_missing_since_; }

  // Faults seen so far. `now` closes the intervals still open.
  struct TileFaults {
    int tile = 0;
    std::uint64_t disconnects = 0;  // times it left the wall
    double missing_s = 0.0;         // time it was away
  };
  struct Faults {
    std::vector<TileFaults> tiles;  // tiles that left the wall at least once, ascending
    std::uint64_t outages = 0;      // times the wall went from whole to missing a tile
    double outage_s = 0.0;          // time with some tile missing
    int server_runs = 1;            // server runs seen: 1 + the restarts told apart from reconnections
  };
  Faults faults(std::chrono::steady_clock::time_point now) const;
  std::uint64_t outages() const { return outages_; }
  // Highest seq the tile reported in a kFrameStats; 0 before its first.
  std::uint64_t reportedSeq(int tile) const { return tiles_[static_cast<std::size_t>(tile)].reported_seq; }
  // Tiles whose reportedSeq() is below `seq`, ascending.
  std::vector<int> tilesBelowSeq(std::uint64_t seq) const;
  // Tiles whose newest thumbnail is older than `seq`, absent, or newer than
  // any camera sent (see setSentSeq()).
  std::vector<int> tilesWithThumbnailBelowSeq(std::uint64_t seq) const;
  // Refinement at rest: once every tile has reported an exact frame of camera
  // `seq`, the seconds from sending `seq` to the last of those reports (the
  // time from the stop to the exact image); nullopt before, or when the send
  // time of `seq` is no longer known.
  std::optional<double> exactAfterS(std::uint64_t seq) const;
  // The largest frame number reported by any tile; 0 before any.
  std::uint64_t lastFrame() const { return last_frame_; }
  bool anyFrame() const { return any_frame_; }
  // Frame numbers that every tile has now reported, in the order they
  // completed, since the previous call.
  std::vector<std::uint64_t> takeCompletedFrames();
  // The box of the scene's triangles, as tile 0 last reported it (empty for
  // an empty scene); nullopt before its first kSceneBounds.
  const std::optional<Box3>& sceneBounds() const { return scene_bounds_; }
  std::uint64_t sceneTriangles() const { return scene_triangles_; }

  // Grows with every event that changes what the mosaic shows.
  std::uint64_t version() const { return version_; }

  const StatsAggregator& aggregator() const { return aggregator_; }
  const Mosaic& mosaic() const { return *mosaic_; }
  const TileRecentStats& recent(int tile) const { return tiles_[static_cast<std::size_t>(tile)].recent; }

  // Label parts of every tile, e.g. {"2 (0,1)", "14.2 fps", "bar 0.05 ms"},
  // and "refining" or "exact" while the tile draws a resting camera again
  // (see Mosaic::compose).
  std::vector<std::vector<std::string>> labels() const;
  // The mosaic with labels, enlarged `zoom` times (see Mosaic::compose). The
  // first time no font is found, a warning is logged.
  RgbImage composeMosaic(int zoom = 1);

 private:
  struct TileState {
    bool connected = false;
    bool hello_seen = false;
    bool warned_stale = false;
    bool warned_stale_thumbnail = false;
    std::uint64_t reported_seq = 0;
    TileRecentStats recent;
    // Refinement at rest: the newest row's refine bits, and the first exact
    // frame of the newest camera drawn exact (seq, when it arrived).
    std::uint32_t refine = 0;
    std::uint64_t exact_seq = 0;
    std::chrono::steady_clock::time_point exact_at;
    // Server run bookkeeping (see the file comment).
    bool check_restart = false;          // reconnected: the next frame number tells run from link
    bool any_stats = false;              // a stats row was taken from this tile
    std::uint64_t last_stats_frame = 0;  // its frame, as the server numbers it
    bool any_server_frame = false;
    std::uint64_t max_server_frame = 0;  // as the server numbers it, this run
    std::size_t run = 0;
    // Faults.
    std::uint64_t disconnects = 0;
    double missing_s = 0.0;
    std::optional<std::chrono::steady_clock::time_point> missing_since;
  };
  // The wall frame of `server_frame` reported by `tile` (stats or thumbnail).
  std::uint64_t wallFrame(int tile, std::uint64_t server_frame);
  void tileConnected(int tile, std::chrono::steady_clock::time_point when);
  void tileDisconnected(int tile, std::chrono::steady_clock::time_point when, const std::string& reason);
  const WallConfig& wall_;
  std::vector<TileState> tiles_;
  std::unique_ptr<Mosaic> mosaic_;
  bool layout_from_hello_ = false;
  StatsAggregator aggregator_;
  StatsCsvWriter* csv_ = nullptr;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::uint64_t last_frame_ = 0;
  bool any_frame_ = false;
  std::vector<std::uint64_t> completed_;
  std::uint64_t version_ = 0;
  std::uint64_t sent_seq_ = 0;
  std::uint64_t stale_rows_ = 0;
  std::uint64_t stale_thumbnails_ = 0;
  bool warned_no_font_ = false;
  std::vector<std::chrono::steady_clock::time_point> send_times_;
  std::vector<std::uint64_t> send_seqs_;
  std::vector<std::uint64_t> run_offsets_{0};  // wall frame of each server run's frame 0
  std::uint64_t max_wall_frame_ = 0;
  bool any_wall_frame_ = false;
  std::string restart_hint_;
  bool proven_ = false;
  bool closing_ = false;
  std::optional<Box3> scene_bounds_;
  std::uint64_t scene_triangles_ = 0;
  std::uint64_t outages_ = 0;
  double outage_s_ = 0.0;
  std::optional<std::chrono::steady_clock::time_point> wall_missing_since_;
};

}  // namespace tessera::client
