// The client's start view and depth range from its options and the scene's
// bounds (client/start_view.h): field by field overrides of a keyframe or of
// common/camera_fit.h's fitted view. O(1).
#include "client/start_view.h"

#include <cmath>
#include <cstdio>

#include <glm/geometric.hpp>

namespace tessera::client {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

bool validView(const glm::dvec3& eye, const glm::dvec3& target, const glm::dvec3& up, std::string& error) {
  const glm::dvec3 view_dir = target - eye;
  if (!(glm::length(view_dir) >= 1e-12 * (1.0 + glm::length(eye)))) {
    error = "--target must differ from --eye";
    return false;
  }
  if (!(glm::length(up) >= 1e-12) || !(glm::length(glm::cross(glm::normalize(view_dir), glm::normalize(up))) >= 1e-6)) {
    error = "--up must not be zero or parallel to the view direction (--target - --eye)";
    return false;
  }
  return true;
}

}  // namespace

bool needsSceneBounds(const ClientOptions& options, bool have_path) {
  if (options.orbit) return true;
  if (!options.near_m || !options.far_m) return true;
  return !options.headless() && !have_path && !(options.eye && options.target);
}

bool resolveDepthRange(const ClientOptions& options, const std::optional<Box3>& bounds, DepthRange& depth,
                       std::string& error) {
  if (!bounds && !(options.near_m && options.far_m)) {
    error = "no depth range: the scene's bounds are not known and --near and --far are not both given";
    return false;
  }
  const DepthRange fitted = bounds ? fitDepthRange(*bounds) : DepthRange{};
  depth.near_m = options.near_m.value_or(fitted.near_m);
  depth.far_m = options.far_m.value_or(fitted.far_m);
  if (!(depth.far_m > depth.near_m)) {
    error = "the far plane " + number(depth.far_m) + " m" + (options.far_m ? " (--far)" : " (from the scene's size)") +
            " must lie beyond the near plane " + number(depth.near_m) + " m" +
            (options.near_m ? " (--near)" : " (from the scene's size)") + "; give both --near and --far";
    return false;
  }
  return true;
}

bool checkViewOptions(const ClientOptions& options, std::string& error) {
  if (options.up && !(glm::length(*options.up) >= 1e-12)) {
    error = "--up must not be zero";
    return false;
  }
  if (!options.eye || !options.target) return true;
  // Without --up the up of the path or the fit is taken: any that is not
  // along the view is fine, so only an --up given can be wrong here.
  const glm::dvec3 view_dir = *options.target - *options.eye;
  const glm::dvec3 up = options.up.value_or(
      std::abs(view_dir.z) < 0.9 * glm::length(view_dir) ? glm::dvec3(0.0, 0.0, 1.0) : glm::dvec3(0.0, 1.0, 0.0));
  return validView(*options.eye, *options.target, up, error);
}

StartView fittedStartView(const WallConfig& wall, const Box3& bounds, double fov_y_deg, const DepthRange& depth) {
  ViewFit fit = fitView(bounds, wall, fov_y_deg);
  fit.depth = depth;
  StartView view;
  view.camera = fit.camera();
  view.up = fit.up;
  view.focus_distance_m = fit.distance_m;
  return view;
}

bool startView(const ClientOptions& options, const WallConfig& wall, const std::optional<CameraPath>& path,
               const std::optional<Box3>& bounds, const DepthRange& depth, StartView& view, std::string& error) {
  glm::dvec3 eye(0.0), target(0.0), up(0.0, 0.0, 1.0);
  double fov_deg = options.fov_deg.value_or(kFitFovYDeg);
  if (path && !path->keyframes().empty()) {
    const Keyframe& first = path->keyframes().front();
    eye = first.eye;
    target = first.target;
    up = first.up;
    fov_deg = options.fov_deg.value_or(first.fov_y_deg);
  } else if (bounds) {
    const ViewFit fit = fitView(*bounds, wall, fov_deg);
    eye = fit.eye;
    target = fit.target;
    up = fit.up;
  } else if (!(options.eye && options.target)) {
    error = "no start view: no path, no --eye with --target, and the scene's bounds are not known";
    return false;
  }
  if (options.eye) eye = *options.eye;
  if (options.target) target = *options.target;
  if (options.up) up = *options.up;
  if (!path && !bounds && !options.up) up = glm::dvec3(0.0, 0.0, 1.0);
  if (!validView(eye, target, up, error)) return false;
  view.camera = lookAt(eye, target, up, fov_deg * kPi / 180.0);
  view.camera.near_m = depth.near_m;
  view.camera.far_m = depth.far_m;
  view.up = up;
  view.focus_distance_m = glm::length(target - eye);
  return true;
}

}  // namespace tessera::client
