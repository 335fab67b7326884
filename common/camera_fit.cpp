// Fitting a view to a scene's bounding sphere, as ParaView's Reset Camera
// does (vtkRenderer::ResetCamera: distance = radius / sin(half the view
// angle)), here with the narrower of the wall's two angles, and an orbit of
// that view. Cost: O(triangles) for triangleBounds(), O(1) for the rest.
#include "common/camera_fit.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include <glm/geometric.hpp>

namespace tessera {
namespace {

constexpr double kPi = 3.14159265358979323846;

double radians(double degrees) { return degrees * kPi / 180.0; }

// The front (where the eye sits at azimuth 0) and the right of a view that
// keeps `up` up; right = cross(-front, up), so the view is not mirrored.
void horizontalBasis(const glm::dvec3& up, glm::dvec3& front, glm::dvec3& right) {
  if (up.z != 0.0) {
    front = {0.0, -1.0, 0.0};  // Z up: the front view looks along +Y
  } else {
    front = {0.0, 0.0, 1.0};  // Y (or X) up: looking down -Z, as ParaView starts
  }
  right = glm::cross(-front, up);
}

}  // namespace

Box3 triangleBounds(const Mesh& mesh) {
  Box3 box;
  const std::size_t n = mesh.positions.size();
  const auto first = std::find_if(mesh.indices.begin(), mesh.indices.end(), [n](std::uint32_t i) { return i < n; });
  if (first == mesh.indices.end()) return box;
  // As the builder's spill records hold the corners (builder/
  // spill_file.h): floats relative to the first corner of the first triangle.
  const glm::dvec3 origin = mesh.positions[*first];
  for (std::uint32_t i : mesh.indices) {
    if (i >= n) continue;
    const glm::dvec3 offset = mesh.positions[i] - origin;
    box.extend(origin + glm::dvec3(static_cast<double>(static_cast<float>(offset.x)),
                                   static_cast<double>(static_cast<float>(offset.y)),
                                   static_cast<double>(static_cast<float>(offset.z))));
  }
  return box;
}

FitSphere fitSphere(const Box3& bounds) {
  FitSphere s;
  if (bounds.empty()) return s;
  // Halves first: no overflow for boxes near the largest doubles.
  s.center = bounds.min * 0.5 + bounds.max * 0.5;
  const glm::dvec3 half = bounds.max * 0.5 - bounds.min * 0.5;
  s.radius_m = std::hypot(half.x, half.y, half.z);
  if (!(s.radius_m > 0.0)) s.radius_m = 1.0;
  return s;
}

DepthRange fitDepthRange(const Box3& bounds) {
  const double r = fitSphere(bounds).radius_m;
  return {kNearPerRadius * r, kFarPerRadius * r};
}

glm::dvec3 fitUpAxis(const Box3& bounds) {
  if (bounds.empty()) return {0.0, 1.0, 0.0};
  const glm::dvec3 e = bounds.size();
  std::array<int, 3> axes = {0, 1, 2};
  // Stable: of two equally thin axes the first (x before y before z) leads.
  std::stable_sort(axes.begin(), axes.end(), [&](int a, int b) { return e[a] < e[b]; });
  glm::dvec3 up(0.0);
  if (e[axes[0]] < 0.5 * e[axes[1]]) {
    up[axes[0]] = 1.0;
  } else {
    up.y = 1.0;
  }
  return up;
}

Camera ViewFit::camera() const {
  Camera c = lookAt(eye, target, up, radians(fov_y_deg));
  c.near_m = depth.near_m;
  c.far_m = depth.far_m;
  return c;
}

double wallAspect(const WallConfig& wall) { return wall.widthM() / wall.heightM(); }

ViewFit fitView(const Box3& bounds, double aspect, double fov_y_deg, double azimuth_deg) {
  const FitSphere sphere = fitSphere(bounds);
  ViewFit v;
  v.fov_y_deg = fov_y_deg;
  v.up = fitUpAxis(bounds);
  v.target = sphere.center;
  v.depth = fitDepthRange(bounds);
  // The sphere is inside a cone of half-angle asin(r / d) around the view
  // direction; it fits when that angle is at most the smaller half field of
  // view, vertical or horizontal.
  const double half_v = radians(fov_y_deg) * 0.5;
  const double half_h = std::atan(std::tan(half_v) * aspect);
  const double half = std::min(half_v, half_h);
  v.distance_m = kFitMargin * sphere.radius_m / std::sin(half);
  glm::dvec3 front, right;
  horizontalBasis(v.up, front, right);
  const double az = radians(azimuth_deg), el = radians(kFitElevationDeg);
  const glm::dvec3 dir = std::cos(el) * (std::cos(az) * front + std::sin(az) * right) + std::sin(el) * v.up;
  v.eye = v.target + v.distance_m * dir;
  return v;
}

ViewFit fitView(const Box3& bounds, const WallConfig& wall, double fov_y_deg) {
  return fitView(bounds, wallAspect(wall), fov_y_deg);
}

CameraPath orbitPath(const Box3& bounds, double aspect, double fov_y_deg) {
  std::vector<Keyframe> keys;
  keys.reserve(kOrbitKeyframes + 1);
  for (int i = 0; i <= kOrbitKeyframes; ++i) {
    const double turn = static_cast<double>(i) / kOrbitKeyframes;
    const ViewFit v = fitView(bounds, aspect, fov_y_deg, kFitAzimuthDeg + 360.0 * turn);
    Keyframe k;
    k.time_s = kOrbitPeriodS * turn;
    k.eye = v.eye;
    k.target = v.target;
    k.up = v.up;
    k.fov_y_deg = v.fov_y_deg;
    keys.push_back(k);
  }
  std::ostringstream source;
  source.precision(17);
  source << "the orbit of the scene bounds [" << bounds.min.x << ", " << bounds.min.y << ", " << bounds.min.z
         << "] .. [" << bounds.max.x << ", " << bounds.max.y << ", " << bounds.max.z << "] m";
  return CameraPath::fromKeyframes(std::move(keys), source.str());
}

CameraPath orbitPath(const Box3& bounds, const WallConfig& wall, double fov_y_deg) {
  return orbitPath(bounds, wallAspect(wall), fov_y_deg);
}

}  // namespace tessera
