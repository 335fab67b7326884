// Interactive mode: the mosaic window, redrawn as thumbnails arrive, with
// per-tile fps and barrier labels and the wall's status in the title bar; the
// user flies or orbits the camera and every change goes to the wall as a new
// camera (at most 60 per second). Ends when the window closes or Esc is
// pressed. Quitting the servers afterwards is the caller's job.
//
// Threads: run() on the main thread (GLFW needs it).
#pragma once

#include <cstdint>
#include <string>

#include <glm/vec3.hpp>

#include "client/client_options.h"
#include "client/tile_hub.h"
#include "client/wall_monitor.h"
#include "client/window.h"
#include "common/camera.h"
#include "common/wall.h"

namespace tessera::client {

struct InteractiveResult {
  std::uint64_t cameras_sent = 0;
  double elapsed_s = 0.0;
};

class InteractiveSession {
 public:
  static constexpr double kMaxCamerasPerSecond = 60.0;

  // All references must outlive the session. `initial` is the first camera;
  // `world_up` and `focus_distance_m` configure the CameraController.
  InteractiveSession(const ClientOptions& options, const WallConfig& wall, const Camera& initial,
                     const glm::dvec3& world_up, double focus_distance_m, TileHub& hub,
                     WallMonitor& monitor);

  // Opens the window (before the hub starts, so that a missing display is
  // reported first). Returns false and sets `error` when none could be opened.
  bool openWindow(std::string& error);
  // Runs until the window closes, Esc, or SIGINT/SIGTERM. Call after openWindow().
  InteractiveResult run();

  std::string title(bool orbiting, std::uint64_t seq) const;

 private:

  const ClientOptions& options_;
  const WallConfig& wall_;
  Camera initial_;
  glm::dvec3 world_up_;
  double focus_distance_m_;
  TileHub& hub_;
  WallMonitor& monitor_;
  MosaicWindow window_;
};

}  // namespace tessera::client
