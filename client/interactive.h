// Interactive mode: the mosaic window, redrawn as thumbnails arrive, with
// per-tile fps and barrier labels and the wall's status in the title bar; the
// user flies or orbits the camera and every change goes to the wall as a new
// camera (at most 60 per second). The first camera starts from the path's
// first keyframe or from the view that fits the whole scene (client/
// start_view.h); when that needs the scene's bounds, it waits for tile 0 to
// report them. R returns to the fitted view. Ends when the window closes or
// Esc is pressed. Quitting the servers afterwards is the caller's job.
//
// Threads: run() on the main thread (GLFW needs it).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <glm/vec3.hpp>

#include "client/client_options.h"
#include "client/head_source.h"
#include "client/tile_hub.h"
#include "client/wall_monitor.h"
#include "client/window.h"
#include "common/camera.h"
#include "common/camera_path.h"
#include "common/wall.h"

namespace tessera::client {

struct InteractiveResult {
  std::uint64_t cameras_sent = 0;
  double elapsed_s = 0.0;
};

class InteractiveSession {
 public:
  static constexpr double kMaxCamerasPerSecond = 60.0;

  // All references must outlive the session. `path` (may be empty) gives
  // the start view when present.
  InteractiveSession(const ClientOptions& options, const WallConfig& wall, const std::optional<CameraPath>& path,
                     TileHub& hub, WallMonitor& monitor);

  // Opens the window (before the hub starts, so that a missing display is
  // reported first). Returns false and sets `error` when none could be opened.
  bool openWindow(std::string& error);
  // Runs until the window closes, Esc, or SIGINT/SIGTERM. Call after openWindow().
  InteractiveResult run();
  // The tracked head sent with each camera (none: untracked); must outlive the session.
  void setHeads(HeadSource* heads) { heads_ = heads; }

  // `started` false: the first camera still waits for the scene's bounds.
  std::string title(bool orbiting, std::uint64_t seq, bool started = true) const;

 private:
  const ClientOptions& options_;
  const WallConfig& wall_;
  const std::optional<CameraPath>& path_;
  TileHub& hub_;
  WallMonitor& monitor_;
  MosaicWindow window_;
  HeadSource* heads_ = nullptr;
};

}  // namespace tessera::client
