// Back-face culling of a whole node by its normal cone (Guthe et al.,
// seeds/001 sec. 6.2; Shirman and Abi-Ezzi's cone of normals).
#pragma once

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera::selection {

// True when every face that the cone bounds is back-facing from `eye`: for
// every normal n with dot(n, axis) >= cone_cos and every point p of `box`,
// dot(n, p - eye) > 0. Conservative: it may answer false for a node that is
// wholly back-facing, never true for one with a face turned to the eye. The
// box is bounded by its circumscribed sphere; the test is then
//   half-angle(cone) + angle(axis, centre - eye) + asin(radius / distance) < 90 deg.
// cone_cos <= 0 (a half-angle of 90 degrees or more, including the dataset's
// "no cone" value -1) and an eye inside the sphere never cull. `axis` need not
// be unit length; a zero axis never culls. World metres, double precision.
bool coneFacesAway(const Box3& box, const glm::vec3& axis, float cone_cos, const glm::dvec3& eye);

}  // namespace tessera::selection
