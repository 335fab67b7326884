// The interactive camera: fly mode (W/A/S/D along the view and sideways, Q/E
// along the world up, left-drag turns about the world up and tilts) and orbit
// mode (left-drag orbits a pivot in front of the camera, the wheel moves
// towards or away from it). O toggles between them; R (WindowInput::refit)
// is the caller's: it hands a fitted view to setView(). Units: metres,
// seconds, screen pixels of mouse motion. Not thread-safe.
#pragma once

#include <glm/vec3.hpp>

#include "client/window.h"
#include "common/camera.h"

namespace tessera::client {

class CameraController {
 public:
  static constexpr double kLookRadPerPx = 0.004;
  static constexpr double kMaxPitchRad = 1.55;  // about 89 degrees: never looks along up
  static constexpr double kFastFactor = 5.0;
  static constexpr double kZoomPerStep = 0.9;  // orbit distance factor per wheel step

  // `initial` gives the eye, view direction, fov and depth range; `world_up`
  // (non-zero) is the axis the camera turns about; `focus_distance_m` (> 0) is
  // the distance of the orbit pivot in front of the eye and sets the flying
  // speed (half of it per second); the wheel never brings the pivot nearer
  // than the near plane.
  CameraController(const Camera& initial, const glm::dvec3& world_up, double focus_distance_m);

  // Starts again from `view` as the constructor does, keeping the mode: in
  // orbit mode the pivot becomes the point `focus_distance_m` in front of
  // the new eye (a fitted view's target).
  void setView(const Camera& view, const glm::dvec3& world_up, double focus_distance_m);

  // Applies one poll's input over `dt_s` seconds. Returns true when the camera
  // changed (a mode switch alone does not change it).
  bool update(const WindowInput& input, double dt_s);
  Camera camera() const;
  bool orbiting() const { return orbiting_; }
  // The distance of the orbit pivot in front of the eye, metres.
  double focusDistance() const { return orbit_distance_m_; }
  double speedMps() const { return speed_mps_; }

 private:
  glm::dvec3 forward() const;

  glm::dvec3 up_, e1_, e2_;  // world up and the horizontal basis yaw is measured in
  glm::dvec3 eye_;
  double yaw_rad_ = 0.0, pitch_rad_ = 0.0;
  double fov_y_rad_, near_m_, far_m_;
  double orbit_distance_m_;
  double speed_mps_;
  glm::dvec3 pivot_{0.0};
  bool orbiting_ = false;
};

}  // namespace tessera::client
