// The interactive loop: poll the window (at most ~8 ms asleep), move the
// camera, send it when it changed and 1/60 s passed since the last one, fold
// the hub's events into the monitor and redraw the mosaic at most 30 times a
// second when it changed.
#include "client/interactive.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>

#include "client/camera_controller.h"
#include "client/client_log.h"
#include "client/path_recorder.h"
#include "client/start_view.h"
#include "client/stop_signal.h"
#include "client/window.h"
#include "common/thumbnail_factor.h"

namespace tessera::client {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPollTimeoutS = 1.0 / 120.0;
constexpr double kRedrawIntervalS = 1.0 / 30.0;

double secondsBetween(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

}  // namespace

InteractiveSession::InteractiveSession(const ClientOptions& options, const WallConfig& wall,
                                       const std::optional<CameraPath>& path, TileHub& hub, WallMonitor& monitor)
    : options_(options), wall_(wall), path_(path), hub_(hub), monitor_(monitor) {}

std::string InteractiveSession::title(bool orbiting, std::uint64_t seq, bool started) const {
  double slowest_fps = std::numeric_limits<double>::infinity();
  for (int t = 0; t < wall_.tileCount(); ++t) {
    if (monitor_.connected(t) && monitor_.recent(t).count() > 0) {
      slowest_fps = std::min(slowest_fps, monitor_.recent(t).fps());
    }
  }
  char fps_text[32] = "no frames yet";
  if (slowest_fps != std::numeric_limits<double>::infinity()) {
    std::snprintf(fps_text, sizeof fps_text, "%.1f fps", slowest_fps);
  }
  char text[256];
  std::snprintf(text, sizeof text, "Tessera - %s - %d/%d tiles - frame %llu - %s - camera %llu - %s",
                wall_.name.empty() ? "wall" : wall_.name.c_str(), monitor_.connectedCount(), wall_.tileCount(),
                static_cast<unsigned long long>(monitor_.lastFrame()), fps_text, static_cast<unsigned long long>(seq),
                !started   ? "waiting for the scene's bounds from tile 0"
                : orbiting ? "orbit (O: fly, wheel: zoom, R: fit)"
                           : "fly (O: orbit, R: fit)");
  return text;
}

bool InteractiveSession::openWindow(std::string& error) {
  // About 1280 px wide or 800 px high, with the wall's aspect ratio: the
  // size the servers' automatic thumbnail factor fills.
  int width = 0, height = 0;
  mosaicViewSize(wall_, width, height);
  return window_.open(title(false, 0, false), width, height, error);
}

InteractiveResult InteractiveSession::run() {
  InteractiveResult result;
  MosaicWindow& window = window_;
  const Clock::time_point start = Clock::now();
  monitor_.setPlaybackStart(start);
  // Constructed with the first camera, once its start view is known.
  std::optional<CameraController> controller;
  DepthRange depth;
  const bool wait_for_bounds = needsSceneBounds(options_, path_.has_value());
  PathRecorder recorder;
  if (!options_.record_path.empty()) {
    std::string error;
    if (recorder.open(options_.record_path, 0.1, error)) {
      logInfo("recording the flight to " + options_.record_path);
    } else {
      logWarning(error + "; the flight is not recorded");
    }
  }
  std::uint64_t seq = 0;
  auto send = [&] {
    proto::CameraMsg message;
    message.seq = ++seq;
    message.camera = controller->camera();
    if (heads_) message.head = heads_->at(secondsBetween(start, Clock::now()));
    monitor_.setSentSeq(message.seq);
    hub_.sendCamera(message);
    ++result.cameras_sent;
    recorder.add(secondsBetween(start, Clock::now()), message.camera, controller->focusDistance());
  };
  // Starts the camera when what it needs is known; false while it waits.
  auto tryStart = [&]() -> bool {
    const std::optional<Box3> bounds = monitor_.sceneBounds();
    if (wait_for_bounds && !bounds) return false;
    std::string error;
    if (!resolveDepthRange(options_, bounds, depth, error)) {
      logWarning(error + "; using the scene's own depth range");
      depth = fitDepthRange(bounds.value_or(Box3{}));
    }
    StartView view;
    if (!startView(options_, wall_, path_, bounds, depth, view, error)) {
      logWarning(error + "; starting from the view that fits the whole scene");
      view = fittedStartView(wall_, bounds.value_or(Box3{}), options_.fov_deg.value_or(kFitFovYDeg), depth);
    }
    controller.emplace(view.camera, view.up, view.focus_distance_m);
    return true;
  };
  if (!tryStart()) logInfo("waiting for tile 0 to report the scene's bounds before the first camera");
  if (controller) send();
  Clock::time_point last_send = Clock::now();
  Clock::time_point last_poll = last_send;
  Clock::time_point last_draw = start - std::chrono::seconds(1);
  std::uint64_t drawn_version = std::numeric_limits<std::uint64_t>::max();
  bool camera_dirty = false;
  bool connect_warned = false;
  bool redraw = true;
  std::vector<HubEvent> events;

  for (;;) {
    WindowInput input;
    window.poll(kPollTimeoutS, input);
    if (input.close_requested || stopRequested()) break;
    const Clock::time_point now = Clock::now();
    const double dt_s = std::min(secondsBetween(last_poll, now), 0.1);
    last_poll = now;

    events.clear();
    hub_.waitEvents(events, std::chrono::milliseconds(0));
    for (const HubEvent& event : events) monitor_.apply(event);

    if (!controller) {
      if (tryStart()) {
        send();
        last_send = now;
        redraw = true;
      }
    } else {
      if (input.refit) {
        if (const std::optional<Box3> bounds = monitor_.sceneBounds()) {
          // The fitted view of the scene as it is now (a restarted server may
          // draw another), with the current field of view.
          const double fov_deg = controller->camera().fov_y_rad * 180.0 / 3.14159265358979323846;
          std::string error;
          if (!resolveDepthRange(options_, bounds, depth, error)) depth = fitDepthRange(*bounds);
          const StartView view = fittedStartView(wall_, *bounds, fov_deg, depth);
          controller->setView(view.camera, view.up, view.focus_distance_m);
          camera_dirty = true;
        } else {
          logWarning("R: tile 0 has not reported the scene's bounds yet; nothing to fit");
        }
      }
      if (controller->update(input, dt_s)) camera_dirty = true;
    }
    if (input.toggle_orbit || input.resized) redraw = true;  // the title names the mode; a new size
    if (camera_dirty && secondsBetween(last_send, now) >= 1.0 / kMaxCamerasPerSecond) {
      send();
      last_send = now;
      camera_dirty = false;
    }

    if (!connect_warned && secondsBetween(start, now) > options_.connect_timeout_s) {
      connect_warned = true;
      const std::vector<int> missing = hub_.missingTiles();
      if (!missing.empty()) {
        char seconds[32];
        std::snprintf(seconds, sizeof seconds, "%g", options_.connect_timeout_s);
        logWarning(std::string("tiles not connected after ") + seconds + " s: " + describeTiles(wall_, missing) +
                   "; the window keeps waiting");
      }
    }

    if ((redraw || monitor_.version() != drawn_version) && secondsBetween(last_draw, now) >= kRedrawIntervalS) {
      drawn_version = monitor_.version();
      redraw = false;
      last_draw = now;
      // Enlarge to about the window's size before labelling: crisp text.
      int fb_width = 0, fb_height = 0;
      window.framebufferSize(fb_width, fb_height);
      const MosaicLayout& layout = monitor_.mosaic().layout();
      const int zoom =
          std::clamp(std::min(fb_width / std::max(layout.width, 1), fb_height / std::max(layout.height, 1)), 1, 16);
      window.show(monitor_.composeMosaic(zoom));
      window.setTitle(title(controller && controller->orbiting(), seq, controller.has_value()));
    }
  }
  result.elapsed_s = secondsBetween(start, Clock::now());
  if (recorder.isOpen()) {
    std::string error;
    if (recorder.close(error)) {
      logInfo("recorded " + std::to_string(recorder.keyframes()) + " keyframes to " + options_.record_path);
    } else {
      logWarning(error);
    }
  }
  return result;
}

}  // namespace tessera::client
