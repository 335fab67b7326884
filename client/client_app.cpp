// tessera-client's run from start to end; see client_app.h for the exit
// statuses. The pieces (hub, monitor, player, window) live in their own files;
// this one wires them together and owns the outputs.
#include "client/client_app.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>

#include "client/client_log.h"
#include "client/client_options.h"
#include "client/interactive.h"
#include "client/path_frames.h"
#include "client/player.h"
#include "client/run_summary.h"
#include "client/start_view.h"
#include "client/stats_csv.h"
#include "client/stop_signal.h"
#include "client/tile_hub.h"
#include "client/wall_monitor.h"
#include "common/camera_fit.h"
#include "common/camera_path.h"
#include "common/wall.h"

namespace tessera::client {

namespace {

constexpr int kExitOk = 0;
constexpr int kExitBadInput = 1;
constexpr int kExitNotConnected = 2;
constexpr int kExitRunFailed = 3;
constexpr int kExitInterrupted = 130;

constexpr std::chrono::seconds kFlushTimeout{5};
constexpr std::chrono::seconds kServersExitTimeout{10};

std::string seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", s);
  return text;
}

std::chrono::milliseconds toMs(double s) {
  return std::chrono::milliseconds(static_cast<long long>(std::ceil(s * 1000.0)));
}

// Waits, in slices so that SIGINT/SIGTERM are noticed, until tile 0 has
// reported the scene's bounds, applying the hub's events to `monitor`.
// Returns false after `timeout_s` or a stop request.
bool waitForSceneBounds(TileHub& hub, WallMonitor& monitor, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + toMs(timeout_s);
  std::vector<HubEvent> events;
  while (!monitor.sceneBounds()) {
    if (stopRequested() || std::chrono::steady_clock::now() >= deadline) return false;
    events.clear();
    hub.waitEvents(events, std::chrono::milliseconds(100));
    for (const HubEvent& event : events) monitor.apply(event);
  }
  return true;
}

// kQuit to every tile, then waits for the servers to close their ends.
void quitServers(TileHub& hub, const WallConfig& wall) {
  proto::Control quit;
  quit.command = proto::ControlCommand::kQuit;
  hub.sendControl(quit);
  if (!hub.flush(kFlushTimeout)) logWarning("could not send quit to every tile in time");
  if (hub.closeGracefully(kServersExitTimeout)) return;
  std::vector<int> still_connected;
  for (int t = 0; t < wall.tileCount(); ++t) {
    if (hub.tileStatus(t).connected) still_connected.push_back(t);
  }
  logWarning("tiles still connected " + std::to_string(kServersExitTimeout.count()) +
             " s after quit: " + describeTiles(wall, still_connected));
}

// Waits for every tile, in slices so that SIGINT/SIGTERM are noticed. Returns
// false after the timeout or a stop request.
bool waitForTiles(TileHub& hub, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + toMs(timeout_s);
  for (;;) {
    if (hub.waitAllConnected(std::chrono::milliseconds(100))) return true;
    if (stopRequested() || std::chrono::steady_clock::now() >= deadline) return false;
  }
}

int fail(const std::string& message) {
  logError(message);
  return kExitBadInput;
}

}  // namespace

int runClient(int argc, const char* const* argv) {
  ClientOptions options;
  if (const int status = parseClientOptions(argc, argv, options); status >= 0) return status;

  WallConfig wall;
  std::optional<CameraPath> path;
  try {
    wall = loadWallConfig(options.wall_path);
    if (!options.path_file.empty()) path = CameraPath::load(options.path_file);
  } catch (const ConfigError& e) {
    return fail(e.what());
  } catch (const std::exception& e) {
    return fail(std::string("cannot load the configuration: ") + e.what());
  }
  if (wall.tileCount() < 1) return fail(options.wall_path + ": the wall has no tiles");
  if (path && path->keyframes().empty()) {
    return fail(options.path_file + ": the camera path has no keyframes");
  }

  const bool headless = options.headless();
  int frame_count = 0;
  if (headless) {
    // The orbit's duration does not depend on the bounds it is fitted to.
    frame_count = pathFrameCount(path ? *path : orbitPath(Box3{}, wall), options.rate_hz, options.max_frames);
    for (int k : options.capture_frames) {
      if (k >= frame_count) {
        return fail("--capture-frames " + std::to_string(k) + " is beyond the last frame; valid 0.." +
                    std::to_string(frame_count - 1) + " (" + std::to_string(frame_count) + " frames at " +
                    seconds(options.rate_hz) + " Hz)");
      }
    }
  }
  if (!headless) {
    std::string error;
    if (!checkViewOptions(options, error)) return fail(error);
  }

  std::error_code fs_error;
  std::filesystem::create_directories(options.out_dir, fs_error);
  if (fs_error || !std::filesystem::is_directory(options.out_dir)) {
    return fail("cannot create the output folder --out " + options.out_dir + ": " +
                (fs_error ? fs_error.message() : "not a directory"));
  }
  const std::string csv_path = options.out_dir + "/stats.csv";
  StatsCsvWriter csv;
  {
    std::string error;
    if (!csv.open(csv_path, error)) return fail(error);
  }

  auth::SharedSecret secret;
  if (!options.secret_path.empty()) {
    std::string error;
    if (!secret.load(options.secret_path, error)) {
      csv.discard();
      return fail("--secret " + error);
    }
  }
  HeadSource heads;
  {
    std::string error;
    if (!heads.open(options, error)) {
      csv.discard();
      return fail(error);
    }
    if (!heads.address().empty()) logInfo("head poses: listening for UDP datagrams on " + heads.address());
  }
  installStopSignal();
  TileHub hub(wall, sessionNow());
  WallMonitor monitor(wall);
  if (secret.loaded()) {
    hub.requireSecret(&secret);
    monitor.setProvenTiles(true);
  }
  std::optional<InteractiveSession> interactive;
  if (!headless) {
    interactive.emplace(options, wall, path, hub, monitor);
    if (heads.active()) interactive->setHeads(&heads);
    std::string error;
    if (!interactive->openWindow(error)) {
      csv.discard();
      return fail(error);
    }
  }
  {
    std::string error;
    if (!hub.start(options.bind_address, static_cast<std::uint16_t>(options.port), error)) {
      csv.discard();
      return fail(error);
    }
  }
  logInfo("listening on " + options.bind_address + ":" + std::to_string(hub.port()) + " for " +
          std::to_string(wall.tileCount()) + " tiles of wall '" + wall.name + "' (session " +
          std::to_string(hub.session()) + ")");

  monitor.setCsv(&csv);
  monitor.setRestartHint("start them with mpiexec -n " + std::to_string(wall.tileCount()) + " tessera-server --wall " +
                         options.wall_path + " --client HOST:" + std::to_string(hub.port()) +
                         "; this client keeps listening");
  RunSummary summary;
  summary.mode = headless ? "headless" : "interactive";
  summary.pace = headless ? (options.pace == Pace::kLockstep ? "lockstep" : "realtime") : "";
  summary.tiles = wall.tileCount();
  summary.session = hub.session();
  bool output_failed = false;

  if (headless) {
    if (!waitForTiles(hub, options.connect_timeout_s)) {
      const std::vector<int> missing = hub.missingTiles();
      hub.stop();
      csv.discard();
      if (stopRequested()) return kExitInterrupted;
      logError("tiles not connected after " + seconds(options.connect_timeout_s) +
               " s: " + describeTiles(wall, missing) + "; is tessera-server running with " + "mpiexec -n " +
               std::to_string(wall.tileCount()) + " and --client HOST:" + std::to_string(hub.port()) + "?");
      return kExitNotConnected;
    }
    // What the cameras need of the scene: tile 0 reports its bounds right
    // after its kHello.
    if (needsSceneBounds(options, path.has_value()) && !waitForSceneBounds(hub, monitor, options.stall_timeout_s)) {
      const bool interrupted = stopRequested();
      if (!interrupted) {
        logError("tile 0 did not report the scene's bounds within " + seconds(options.stall_timeout_s) +
                 " s (--stall-timeout); they set the " + (options.orbit ? "orbit and the " : "") +
                 "depth range (or give --near and --far)");
      }
      if (!options.keep_servers) quitServers(hub, wall);
      hub.stop();
      csv.discard();
      return interrupted ? kExitInterrupted : kExitRunFailed;
    }
    DepthRange depth;
    std::string error;
    try {
      if (options.orbit) path = orbitPath(*monitor.sceneBounds(), wall, options.fov_deg.value_or(kFitFovYDeg));
    } catch (const ConfigError& e) {
      error = e.what();
    }
    if (error.empty()) resolveDepthRange(options, monitor.sceneBounds(), depth, error);
    if (!error.empty()) {
      logError(error);
      if (!options.keep_servers) quitServers(hub, wall);
      hub.stop();
      csv.discard();
      return kExitBadInput;
    }
    if (!options.write_path.empty()) {
      if (path->save(options.write_path, error)) {
        logInfo("wrote the camera path played to " + options.write_path);
        summary.output_files.push_back(options.write_path);
      } else {
        logError(error);
        output_failed = true;
      }
    }
    HeadlessPlayer player(options, wall, *path, options.orbit ? "the generated orbit" : options.path_file, depth, hub,
                          monitor);
    if (heads.active()) player.setHeads(&heads);
    const PlaybackResult played = player.run();
    summary.status = played.status;
    summary.cameras_sent = played.cameras_sent;
    summary.elapsed_s = played.elapsed_s;
    summary.rests = played.rests;
    summary.rest_s = options.rest_s;
    summary.mosaics = played.mosaics;
    output_failed = output_failed || played.output_failed;
  } else {
    const InteractiveResult result = interactive->run();
    interactive.reset();  // the window closes now, not after the servers quit
    summary.cameras_sent = result.cameras_sent;
    summary.elapsed_s = result.elapsed_s;
  }

  if (heads.active()) logInfo(heads.summary());
  const bool quit_servers = headless ? !options.keep_servers : options.quit_servers_on_exit;
  summary.faults = monitor.faults(std::chrono::steady_clock::now());
  monitor.setClosing();
  if (quit_servers) {
    quitServers(hub, wall);
  } else {
    hub.flush(kFlushTimeout);
  }
  // Interactive runs end by the window or by a signal; one that arrived while
  // the servers were quitting still makes the exit status 130.
  if (!headless && stopRequested()) summary.status = "interrupted";
  // Frames drawn while the servers finished count too.
  std::vector<HubEvent> events;
  hub.waitEvents(events, std::chrono::milliseconds(0));
  for (const HubEvent& event : events) monitor.apply(event);
  summary.thumbnails_received = hub.thumbnailsReceived();
  hub.stop();

  {
    std::string error;
    if (csv.close(error)) {
      summary.output_files.push_back(csv_path);
    } else {
      logError(error);
      output_failed = true;
    }
  }
  for (const std::string& mosaic : summary.mosaics) summary.output_files.push_back(mosaic);
  const std::string summary_path = options.out_dir + "/summary.txt";
  summary.output_files.push_back(summary_path);
  if (!options.summary_json.empty()) summary.output_files.push_back(options.summary_json);
  summary.figures = monitor.aggregator().figures();
  for (int t = 0; t < wall.tileCount(); ++t) summary.tile_names.push_back(describeTiles(wall, {t}));
  if (output_failed && summary.status == "ok") summary.status = "failed";

  const std::string text = summaryText(summary);
  std::cout << text << std::flush;
  std::string error;
  if (!writeFileAtomically(summary_path, text, error)) {
    logError(error);
    output_failed = true;
  }
  if (!options.summary_json.empty() &&
      !writeFileAtomically(options.summary_json, summaryJson(summary).dump(2) + "\n", error)) {
    logError(error);
    output_failed = true;
  }

  if (summary.status == "interrupted") return kExitInterrupted;
  if (summary.status != "ok" || output_failed) return kExitRunFailed;
  return kExitOk;
}

}  // namespace tessera::client
