// The end-of-run summary: printed to stdout, written to <out>/summary.txt and,
// on request, as JSON (--summary-json) for tests and scripts.
//
// JSON keys: mode, pace, status ("ok", "stalled", "lost", "failed",
// "interrupted"), tiles, session, elapsed_s, frames_drawn, cameras_sent,
// frame_ms_median, frame_ms_p95, barrier_ms_median, tile_skew, skewed_frames,
// lod_px_median, lod_px_min, lod_px_max, rest_frames, rests (per rest:
// frame, seq, exact_after_s, null when not exact within --rest-s),
// frames_missing_tile, held_back (per tile: tile, frames_last,
// others_waited_ms; the tile that held the wall back most first),
// slowest_tile (-1: one tile), camera_age_ms_max, camera_age_ms_mean, faults
// (outages, outage_s, server_runs, tiles: [{tile, disconnects, missing_s}]),
// thumbnails_received, stats_rows, mosaics, output_files.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "client/stats.h"
#include "client/wall_monitor.h"

namespace tessera::client {

// One rest of the camera (tessera-client --rest-s): after path frame `frame`
// (camera `seq`), the seconds from sending that camera to the wall's exact
// image; nullopt: not exact within --rest-s.
struct RestOutcome {
  int frame = 0;
  std::uint64_t seq = 0;
  std::optional<double> exact_after_s;
};

struct RunSummary {
  std::string mode;           // "headless" or "interactive"
  std::string pace;           // "lockstep", "realtime" or "" (interactive)
  std::string status = "ok";  // "ok", "stalled", "lost" (see PlaybackResult), "failed"
  int tiles = 0;
  std::uint64_t session = 0;
  double elapsed_s = 0.0;  // playback start to the end of the run
  std::uint64_t cameras_sent = 0;
  std::uint64_t thumbnails_received = 0;
  // Headless with --rest-s: each time the camera rested, and --rest-s.
  std::vector<RestOutcome> rests;
  double rest_s = 0.0;
  StatsFigures figures;
  WallMonitor::Faults faults;
  std::vector<std::string> tile_names;    // "2 (column 0, row 1)" per tile
  std::vector<std::string> mosaics;       // the mosaic PNGs written, in order
  std::vector<std::string> output_files;  // every file written (mosaics included)
};

std::string summaryText(const RunSummary& summary);
nlohmann::json summaryJson(const RunSummary& summary);

// Writes `text` to `path` through `path.tmp` and a rename. Returns false and
// sets `error` (naming the file and the reason) on failure.
bool writeFileAtomically(const std::string& path, const std::string& text, std::string& error);

}  // namespace tessera::client
