// tessera-client's run from start to end; see client_app.h for the exit
// statuses. The pieces (hub, monitor, player, window) live in their own files;
// this one wires them together and owns the outputs.
#include "client/client_app.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <optional>

#include <glm/geometric.hpp>

#include "client/client_log.h"
#include "client/client_options.h"
#include "client/interactive.h"
#include "client/path_frames.h"
#include "client/player.h"
#include "client/run_summary.h"
#include "client/stats_csv.h"
#include "client/stop_signal.h"
#include "client/tile_hub.h"
#include "client/wall_monitor.h"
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

// The interactive start: the overview, else the path's first keyframe, each
// field overridden by its option.
struct StartView {
  Camera camera;
  glm::dvec3 up{0.0, 0.0, 1.0};
  double focus_distance_m = 1.0;
};

bool startView(const ClientOptions& options, const std::optional<CameraPath>& path,
               StartView& view, std::string& error) {
  glm::dvec3 eye(-150.0, -120.0, 60.0), target(0.0, 0.0, 5.0), up(0.0, 0.0, 1.0);
  double fov_deg = 50.0;
  if (path && !path->keyframes().empty()) {
    const Keyframe& first = path->keyframes().front();
    eye = first.eye;
    target = first.target;
    up = first.up;
    fov_deg = first.fov_y_deg;
  }
  if (options.eye) eye = *options.eye;
  if (options.target) target = *options.target;
  if (options.up) up = *options.up;
  if (options.fov_deg) fov_deg = *options.fov_deg;
  const glm::dvec3 view_dir = target - eye;
  if (glm::length(view_dir) < 1e-9) {
    error = "--target must differ from --eye";
    return false;
  }
  if (glm::length(up) < 1e-12 ||
      glm::length(glm::cross(glm::normalize(view_dir), glm::normalize(up))) < 1e-6) {
    error = "--up must not be zero or parallel to the view direction (--target - --eye)";
    return false;
  }
  view.camera = lookAt(eye, target, up, fov_deg * std::numbers::pi / 180.0);
  view.camera.near_m = options.near_m;
  view.camera.far_m = options.far_m;
  view.up = up;
  view.focus_distance_m = glm::length(view_dir);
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
    frame_count = pathFrameCount(*path, options.rate_hz, options.max_frames);
    for (int k : options.capture_frames) {
      if (k >= frame_count) {
        return fail("--capture-frames " + std::to_string(k) + " is beyond the last frame; valid 0.." +
                    std::to_string(frame_count - 1) + " (" + std::to_string(frame_count) +
                    " frames at " + seconds(options.rate_hz) + " Hz)");
      }
    }
  }
  StartView start_view;
  if (!headless) {
    std::string error;
    if (!startView(options, path, start_view, error)) return fail(error);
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

  installStopSignal();
  TileHub hub(wall, sessionNow());
  WallMonitor monitor(wall);
  std::optional<InteractiveSession> interactive;
  if (!headless) {
    interactive.emplace(options, wall, start_view.camera, start_view.up,
                        start_view.focus_distance_m, hub, monitor);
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
  monitor.setRestartHint("start them with mpiexec -n " + std::to_string(wall.tileCount()) +
                         " tessera-server --wall " + options.wall_path + " --client HOST:" +
                         std::to_string(hub.port()) + "; this client keeps listening");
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
               " s: " + describeTiles(wall, missing) + "; is tessera-server running with " +
               "mpiexec -n " + std::to_string(wall.tileCount()) + " and --client HOST:" +
               std::to_string(hub.port()) + "?");
      return kExitNotConnected;
    }
    HeadlessPlayer player(options, wall, *path, hub, monitor);
    const PlaybackResult played = player.run();
    summary.status = played.status;
    summary.cameras_sent = played.cameras_sent;
    summary.elapsed_s = played.elapsed_s;
    summary.mosaics = played.mosaics;
    output_failed = played.output_failed;
  } else {
    const InteractiveResult result = interactive->run();
    interactive.reset();  // the window closes now, not after the servers quit
    summary.cameras_sent = result.cameras_sent;
    summary.elapsed_s = result.elapsed_s;
  }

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
