// Conservative normal-cone back-face test for a box of faces: the angle
// between any face normal and any view vector is at most the cone's
// half-angle plus the angle from the cone axis to the box centre plus the
// angular radius of the box's bounding sphere (seeds/001 sec. 6.2). Cost: O(1).
#include "selection/normal_cone.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

namespace tessera::selection {

bool coneFacesAway(const Box3& box, const glm::vec3& axis, float cone_cos, const glm::dvec3& eye) {
  if (!(cone_cos > 0.0f)) return false;
  const glm::dvec3 a(axis);
  const double a_len = glm::length(a);
  if (!(a_len > 0.0)) return false;
  const glm::dvec3 w = box.center() - eye;
  const double dist = glm::length(w);
  const double radius = glm::length(box.size()) * 0.5;
  if (!(dist > radius)) return false;
  const double half_angle = std::acos(std::min(1.0, static_cast<double>(cone_cos)));
  const double to_centre = std::acos(std::clamp(glm::dot(a, w) / (a_len * dist), -1.0, 1.0));
  const double spread = std::asin(radius / dist);
  // A small margin keeps faces that are edge-on within rounding.
  return half_angle + to_centre + spread < std::numbers::pi / 2 - 1e-9;
}

}  // namespace tessera::selection
