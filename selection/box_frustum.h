// Exact classification of a world-space axis-aligned box against a camera's
// off-axis frustum (a tile's skewed sub-frustum, common/wall.h).
#pragma once

#include <cstdint>

#include <glm/mat3x3.hpp>

#include "common/camera.h"
#include "common/mesh.h"

namespace tessera::selection {

enum class BoxFrustum : std::uint8_t {
  kOutside,    // box and frustum share no point
  kIntersect,  // they share a point, but part of the box is outside
  kInside,     // the whole box is inside the frustum
};

// A frustum prepared for many box tests: the camera's position and rotation
// (world metres, double) and the camera-space planes and corners of `frustum`.
// Built once per selection; const afterwards, so several threads may test
// boxes against one instance.
class FrustumCuller {
 public:
  FrustumCuller(const Camera& camera, const Frustum& frustum);

  // Exact up to rounding: kOutside exactly when a separating axis exists
  // among the frustum's six plane normals, the box's three axes and the 18
  // cross products of a box axis with a frustum edge direction, so a box
  // that misses the frustum beside a corner or an edge is culled too (the
  // plane-only test of common/camera.h keeps those). Touching counts as
  // intersecting, and so do gaps below 1e-9 of the box's distance and size,
  // so that rounding cannot cull a node whose child would be kept.
  BoxFrustum classify(const Box3& box) const;

  // The box's centre in camera space: rotation applied to (centre - eye),
  // both differences taken in double precision.
  glm::dvec3 toCamera(const glm::dvec3& world) const;
  // True when part of the box lies nearer than the near plane (camera depth
  // < near_m, or behind the eye): an image-space test of such a box cannot be
  // trusted because the near plane clips its faces away.
  bool reachesNearPlane(const Box3& box) const;

  const Frustum& frustum() const { return frustum_; }

 private:
  glm::dvec3 eye_;
  glm::dmat3 world_to_camera_;
  Frustum frustum_;
  FrustumPlanes planes_;
  glm::dvec3 corners_[8];  // near l-b, r-b, l-t, r-t, then the same on the far plane
  glm::dvec3 edges_[6];    // camera x, camera y, the four side edges
};

}  // namespace tessera::selection
