// Camera construction, reversed-Z off-axis projection and frustum/box tests.
// Plane-box test: an oriented box is outside when its projected radius on a
// plane normal is smaller than the centre's distance behind it (Akenine-Moller,
// Real-Time Rendering, sec. 22.10). Cost: 6 planes x 3 axes per box.
#include "common/camera.h"

#include <cassert>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

namespace tessera {

Camera lookAt(const glm::dvec3& eye, const glm::dvec3& target, const glm::dvec3& up, double fov_y_rad) {
  const glm::dvec3 f = glm::normalize(target - eye);
  glm::dvec3 r = glm::cross(f, up);
  assert(glm::length(r) > 1e-12 && "up must not be parallel to the view direction");
  r = glm::normalize(r);
  const glm::dvec3 u = glm::cross(r, f);
  // Columns: camera +X, +Y, +Z (= -forward) expressed in world coordinates.
  glm::dmat3 basis(r, u, -f);
  Camera c;
  c.position = eye;
  c.orientation = glm::normalize(glm::quat_cast(basis));
  c.fov_y_rad = fov_y_rad;
  return c;
}

glm::dmat4 viewRotation(const Camera& camera) {
  return glm::dmat4(glm::mat3_cast(glm::conjugate(glm::normalize(camera.orientation))));
}

glm::dmat4 projectionReversedZ(const Frustum& f) {
  const double n = f.near_m, fa = f.far_m;
  glm::dmat4 m(0.0);
  m[0][0] = 2.0 * n / (f.right - f.left);
  m[1][1] = 2.0 * n / (f.top - f.bottom);
  m[2][0] = (f.right + f.left) / (f.right - f.left);
  m[2][1] = (f.top + f.bottom) / (f.top - f.bottom);
  // z_clip = n*fa/(fa-n) + z_eye * n/(fa-n); w_clip = -z_eye.
  // At z_eye = -n: depth = 1; at z_eye = -fa: depth = 0.
  m[2][2] = n / (fa - n);
  m[2][3] = -1.0;
  m[3][2] = n * fa / (fa - n);
  return m;
}

FrustumPlanes frustumPlanes(const Frustum& f) {
  FrustumPlanes p;
  const double n = f.near_m;
  // Side planes pass through the eye; their inward normals.
  p.planes[0] = glm::dvec4(glm::normalize(glm::dvec3(n, 0.0, f.left)), 0.0);     // left
  p.planes[1] = glm::dvec4(glm::normalize(glm::dvec3(-n, 0.0, -f.right)), 0.0);  // right
  p.planes[2] = glm::dvec4(glm::normalize(glm::dvec3(0.0, n, f.bottom)), 0.0);   // bottom
  p.planes[3] = glm::dvec4(glm::normalize(glm::dvec3(0.0, -n, -f.top)), 0.0);    // top
  p.planes[4] = glm::dvec4(0.0, 0.0, -1.0, -n);                                  // near: z <= -n
  p.planes[5] = glm::dvec4(0.0, 0.0, 1.0, f.far_m);                              // far: z >= -far
  return p;
}

BoxPlaneCuller::BoxPlaneCuller(const Camera& camera, const Frustum& frustum)
    : eye_(camera.position),
      rotation_(viewRotation(camera)),
      axes_cam_{rotation_[0], rotation_[1], rotation_[2]},
      planes_(frustumPlanes(frustum)) {}

bool boxMayBeVisible(const FrustumPlanes& planes, const glm::dvec3& center_cam, const glm::dvec3 axes_cam[3],
                     const glm::dvec3& half_extent) {
  for (const glm::dvec4& pl : planes.planes) {
    const glm::dvec3 n(pl);
    const double dist = glm::dot(n, center_cam) + pl.w;
    const double radius = half_extent.x * std::abs(glm::dot(n, axes_cam[0])) +
                          half_extent.y * std::abs(glm::dot(n, axes_cam[1])) +
                          half_extent.z * std::abs(glm::dot(n, axes_cam[2]));
    if (dist < -radius) return false;
  }
  return true;
}

}  // namespace tessera
