// Exact box-frustum classification by the separating axis theorem for two
// convex polyhedra: candidate axes are both solids' face normals and the cross
// products of their edge directions (Gottschalk, Lin, Manocha, OBBTree, 1996).
// Cost: 6 plane tests, then, for boxes not wholly inside, 21 projections of
// the frustum's 8 corners.
#include "selection/box_frustum.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

namespace tessera::selection {

FrustumCuller::FrustumCuller(const Camera& camera, const Frustum& frustum)
    : eye_(camera.position),
      world_to_camera_(glm::mat3_cast(glm::conjugate(glm::normalize(camera.orientation)))),
      frustum_(frustum),
      planes_(frustumPlanes(frustum)) {
  const double n = frustum.near_m, scale = frustum.far_m / frustum.near_m;
  const glm::dvec3 near_corners[4] = {{frustum.left, frustum.bottom, -n},
                                      {frustum.right, frustum.bottom, -n},
                                      {frustum.left, frustum.top, -n},
                                      {frustum.right, frustum.top, -n}};
  for (int i = 0; i < 4; ++i) {
    corners_[i] = near_corners[i];
    corners_[4 + i] = near_corners[i] * scale;
    edges_[2 + i] = near_corners[i];  // side edges run from the eye through the near corners
  }
  edges_[0] = {1.0, 0.0, 0.0};
  edges_[1] = {0.0, 1.0, 0.0};
}

glm::dvec3 FrustumCuller::toCamera(const glm::dvec3& world) const { return world_to_camera_ * (world - eye_); }

bool FrustumCuller::reachesNearPlane(const Box3& box) const {
  const glm::dvec3 c = toCamera(box.center());
  const glm::dvec3 h = box.size() * 0.5;
  const double reach = h.x * std::abs(world_to_camera_[0].z) + h.y * std::abs(world_to_camera_[1].z) +
                       h.z * std::abs(world_to_camera_[2].z);
  return c.z + reach > -frustum_.near_m;
}

BoxFrustum FrustumCuller::classify(const Box3& box) const {
  const glm::dvec3 c = toCamera(box.center());
  const glm::dvec3 h = box.size() * 0.5;
  // Columns of the rotation: the world axes, i.e. the box's edges, in camera space.
  const glm::dvec3 axes[3] = {world_to_camera_[0], world_to_camera_[1], world_to_camera_[2]};
  const auto radius = [&](const glm::dvec3& l) {
    return h.x * std::abs(glm::dot(l, axes[0])) + h.y * std::abs(glm::dot(l, axes[1])) +
           h.z * std::abs(glm::dot(l, axes[2]));
  };
  // Rounding must never cull a box that touches the frustum, nor a parent
  // that touches it where its child does (boxes of an octree share faces
  // with planes through the eye): gaps below `slack` metres count as contact.
  const double slack = 1e-9 * (1.0 + glm::length(c) + glm::length(h));
  const auto separated = [&](const glm::dvec3& l) {
    double lo = glm::dot(l, corners_[0]), hi = lo;
    for (int i = 1; i < 8; ++i) {
      const double p = glm::dot(l, corners_[i]);
      lo = std::min(lo, p);
      hi = std::max(hi, p);
    }
    const double mid = glm::dot(l, c), r = radius(l) + slack * glm::length(l);
    return hi < mid - r || lo > mid + r;
  };

  bool inside = true;
  for (const glm::dvec4& pl : planes_.planes) {
    const glm::dvec3 n(pl);
    const double dist = glm::dot(n, c) + pl.w;
    const double r = radius(n);
    if (dist < -r - slack) return BoxFrustum::kOutside;
    if (dist < r) inside = false;
  }
  if (inside) return BoxFrustum::kInside;
  for (const glm::dvec3& a : axes) {
    if (separated(a)) return BoxFrustum::kOutside;
  }
  for (const glm::dvec3& a : axes) {
    for (const glm::dvec3& e : edges_) {
      const glm::dvec3 l = glm::cross(a, e);
      if (glm::dot(l, l) < 1e-24 * glm::dot(e, e)) continue;  // parallel: covered by the face axes
      if (separated(l)) return BoxFrustum::kOutside;
    }
  }
  return BoxFrustum::kIntersect;
}

}  // namespace tessera::selection
