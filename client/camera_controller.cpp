// Fly and orbit camera control. The view direction is kept as yaw about the
// world up and pitch above the horizontal plane (clamped short of the poles),
// so lookAt() is never degenerate. O(1) per update.
#include "client/camera_controller.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include <glm/geometric.hpp>

namespace tessera::client {

CameraController::CameraController(const Camera& initial, const glm::dvec3& world_up, double focus_distance_m) {
  setView(initial, world_up, focus_distance_m);
}

void CameraController::setView(const Camera& initial, const glm::dvec3& world_up, double focus_distance_m) {
  assert(glm::length(world_up) > 0.0 && focus_distance_m > 0.0);
  up_ = glm::normalize(world_up);
  eye_ = initial.position;
  fov_y_rad_ = initial.fov_y_rad;
  near_m_ = initial.near_m;
  far_m_ = initial.far_m;
  orbit_distance_m_ = focus_distance_m;
  // Scale-free: half the focus distance per second, for a 10 cm model as for
  // a 10 km one.
  speed_mps_ = 0.5 * focus_distance_m;
  const glm::dvec3 f = glm::normalize(initial.forward());
  glm::dvec3 horizontal = f - glm::dot(f, up_) * up_;
  if (glm::length(horizontal) < 1e-6) {
    // Looking along the up axis: take the camera's own up as "ahead".
    const glm::dvec3 u = initial.up();
    horizontal = u - glm::dot(u, up_) * up_;
    if (glm::length(horizontal) < 1e-6) horizontal = glm::dvec3(1.0, 0.0, 0.0);
  }
  e1_ = glm::normalize(horizontal);
  e2_ = glm::cross(up_, e1_);
  yaw_rad_ = 0.0;
  pitch_rad_ = std::clamp(std::asin(std::clamp(glm::dot(f, up_), -1.0, 1.0)), -kMaxPitchRad, kMaxPitchRad);
  pivot_ = eye_ + forward() * orbit_distance_m_;
}

glm::dvec3 CameraController::forward() const {
  return std::cos(pitch_rad_) * (std::cos(yaw_rad_) * e1_ + std::sin(yaw_rad_) * e2_) + std::sin(pitch_rad_) * up_;
}

bool CameraController::update(const WindowInput& input, double dt_s) {
  bool changed = false;
  if (input.toggle_orbit) {
    orbiting_ = !orbiting_;
    if (orbiting_) pivot_ = eye_ + forward() * orbit_distance_m_;
  }

  if (input.look_dx_px != 0.0 || input.look_dy_px != 0.0) {
    yaw_rad_ -= input.look_dx_px * kLookRadPerPx;
    pitch_rad_ = std::clamp(pitch_rad_ - input.look_dy_px * kLookRadPerPx, -kMaxPitchRad, kMaxPitchRad);
    changed = true;
  }

  const glm::dvec3 f = forward();
  const glm::dvec3 right = glm::normalize(glm::cross(f, up_));
  glm::dvec3 move(0.0);
  if (input.move_forward) move += f;
  if (input.move_back) move -= f;
  if (input.move_right) move += right;
  if (input.move_left) move -= right;
  if (input.move_up) move += up_;
  if (input.move_down) move -= up_;
  if (glm::length(move) > 0.0 && dt_s > 0.0) {
    const double speed = speed_mps_ * (input.fast ? kFastFactor : 1.0);
    const glm::dvec3 step = glm::normalize(move) * speed * dt_s;
    eye_ += step;
    pivot_ += step;
    changed = true;
  }

  if (orbiting_) {
    if (input.scroll != 0.0) {
      // Never closer than the near plane, whatever the scene's size.
      orbit_distance_m_ = std::max(orbit_distance_m_ * std::pow(kZoomPerStep, input.scroll), near_m_);
      changed = true;
    }
    if (changed) eye_ = pivot_ - f * orbit_distance_m_;
  }
  return changed;
}

Camera CameraController::camera() const {
  Camera camera = lookAt(eye_, eye_ + forward(), up_, fov_y_rad_);
  camera.near_m = near_m_;
  camera.far_m = far_m_;
  return camera;
}

}  // namespace tessera::client
