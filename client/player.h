// Headless playback: sends the camera path frame by frame (lockstep or at the
// wall-clock rate), folds the wall's answers into a WallMonitor, writes the
// periodic and final mosaic PNGs, and waits until every tile drew the last
// camera. Connecting the tiles before, and quitting the servers after, is the
// caller's job (client_app.cpp).
//
// Threads: run() on the main thread; the hub's networking thread feeds it.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "client/client_options.h"
#include "client/head_source.h"
#include "client/run_summary.h"
#include "client/tile_hub.h"
#include "client/wall_monitor.h"
#include "common/camera_fit.h"
#include "common/camera_path.h"
#include "common/wall.h"

namespace tessera::client {

struct PlaybackResult {
  // "ok", "stalled" (tiles stopped answering), "lost" (tiles that left the
  // wall did not come back within --reconnect-timeout), "interrupted"
  std::string status = "ok";
  bool lost = false;
  std::uint64_t cameras_sent = 0;
  std::vector<std::string> mosaics;  // files written, in order
  bool output_failed = false;        // a mosaic could not be written
  double elapsed_s = 0.0;
  std::vector<RestOutcome> rests;  // with --rest-s: each rest of the camera
};

// The name of the mosaic of `frame` in `out_dir`: mosaic_<frame, 6 digits>.png.
std::string mosaicPath(const std::string& out_dir, std::uint64_t frame);
// The mosaic written once per outage (the wall lost a tile), as soon as the
// player sees it begin: outage_<n, from 1>.png. It shows the tiles missing by
// then marked over their last pictures, the others as they were.
std::string outageMosaicPath(const std::string& out_dir, std::uint64_t outage);

class HeadlessPlayer {
 public:
  // All references must outlive the player. Every tile should be connected.
  // `path_name` names the path in the log (its file, or "the generated
  // orbit"); every camera gets the depth range `depth`.
  HeadlessPlayer(const ClientOptions& options, const WallConfig& wall, const CameraPath& path, std::string path_name,
                 DepthRange depth, TileHub& hub, WallMonitor& monitor);

  // The tracked head sent with each camera (none: untracked); must outlive the player.
  void setHeads(HeadSource* heads) { heads_ = heads; }

  PlaybackResult run();

 private:
  using Clock = std::chrono::steady_clock;
  struct PendingMosaic {
    std::uint64_t frame;
    Clock::time_point since;
  };

  // Applies the hub's events until `deadline` (at least one wait).
  void pumpUntil(Clock::time_point deadline);
  // Waits until every tile reported `seq`; false (logged) after the stall timeout.
  bool waitForSeq(std::uint64_t seq, const char* what);
  void scheduleMosaics();
  // With --rest-s: after path frame `frame` (camera `seq`, which every tile
  // drew), waits while the camera rests for the wall's exact image (up to
  // --rest-s), then for the thumbnails drawn by then.
  void rest(int frame, std::uint64_t seq);
  void writeDueMosaics(bool force);
  void writeMosaic(std::uint64_t frame);
  void writeOutageMosaic();
  void writeMosaicFile(const std::string& path);
  void logProgress(int sent, int total);

  const ClientOptions& options_;
  const WallConfig& wall_;
  const CameraPath& path_;
  std::string path_name_;
  DepthRange depth_;
  TileHub& hub_;
  WallMonitor& monitor_;
  PlaybackResult result_;
  std::deque<PendingMosaic> pending_mosaics_;
  Clock::time_point last_progress_;
  bool interrupted_ = false;          // SIGINT/SIGTERM (stop_signal.h)
  std::uint64_t outage_mosaics_ = 0;  // outages whose mosaic was written
  HeadSource* heads_ = nullptr;
};

}  // namespace tessera::client
