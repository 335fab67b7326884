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
#include "client/stop_signal.h"
#include "client/window.h"

namespace tessera::client {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPollTimeoutS = 1.0 / 120.0;
constexpr double kRedrawIntervalS = 1.0 / 30.0;

double secondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

InteractiveSession::InteractiveSession(const ClientOptions& options, const WallConfig& wall,
                                       const Camera& initial, const glm::dvec3& world_up,
                                       double focus_distance_m, TileHub& hub,
                                       WallMonitor& monitor)
    : options_(options),
      wall_(wall),
      initial_(initial),
      world_up_(world_up),
      focus_distance_m_(focus_distance_m),
      hub_(hub),
      monitor_(monitor) {}

std::string InteractiveSession::title(bool orbiting, std::uint64_t seq) const {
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
                wall_.name.empty() ? "wall" : wall_.name.c_str(), monitor_.connectedCount(),
                wall_.tileCount(), static_cast<unsigned long long>(monitor_.lastFrame()), fps_text,
                static_cast<unsigned long long>(seq),
                orbiting ? "orbit (O: fly, wheel: zoom)" : "fly (O: orbit)");
  return text;
}

bool InteractiveSession::openWindow(std::string& error) {
  // About 1280 px wide or 800 px high, with the wall's aspect ratio.
  const double aspect = static_cast<double>(wall_.wallWidthPx()) / wall_.wallHeightPx();
  int width = 1280;
  int height = static_cast<int>(1280.0 / aspect);
  if (height > 800) {
    height = 800;
    width = static_cast<int>(800.0 * aspect);
  }
  return window_.open(title(false, 0), width, height, error);
}

InteractiveResult InteractiveSession::run() {
  InteractiveResult result;
  MosaicWindow& window = window_;
  const Clock::time_point start = Clock::now();
  monitor_.setPlaybackStart(start);
  CameraController controller(initial_, world_up_, focus_distance_m_);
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
    message.camera = controller.camera();
    monitor_.setSentSeq(message.seq);
    hub_.sendCamera(message);
    ++result.cameras_sent;
    recorder.add(secondsBetween(start, Clock::now()), message.camera, controller.focusDistance());
  };
  send();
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

    if (controller.update(input, dt_s)) camera_dirty = true;
    if (input.toggle_orbit || input.resized) redraw = true;  // the title names the mode; a new size
    if (camera_dirty && secondsBetween(last_send, now) >= 1.0 / kMaxCamerasPerSecond) {
      send();
      last_send = now;
      camera_dirty = false;
    }

    events.clear();
    hub_.waitEvents(events, std::chrono::milliseconds(0));
    for (const HubEvent& event : events) monitor_.apply(event);

    if (!connect_warned && secondsBetween(start, now) > options_.connect_timeout_s) {
      connect_warned = true;
      const std::vector<int> missing = hub_.missingTiles();
      if (!missing.empty()) {
        char seconds[32];
        std::snprintf(seconds, sizeof seconds, "%g", options_.connect_timeout_s);
        logWarning(std::string("tiles not connected after ") + seconds +
                   " s: " + describeTiles(wall_, missing) + "; the window keeps waiting");
      }
    }

    if ((redraw || monitor_.version() != drawn_version) &&
        secondsBetween(last_draw, now) >= kRedrawIntervalS) {
      drawn_version = monitor_.version();
      redraw = false;
      last_draw = now;
      // Enlarge to about the window's size before labelling: crisp text.
      int fb_width = 0, fb_height = 0;
      window.framebufferSize(fb_width, fb_height);
      const MosaicLayout& layout = monitor_.mosaic().layout();
      const int zoom = std::clamp(std::min(fb_width / std::max(layout.width, 1),
                                           fb_height / std::max(layout.height, 1)),
                                  1, 16);
      window.show(monitor_.composeMosaic(zoom));
      window.setTitle(title(controller.orbiting(), seq));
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
