// The one rule that gives a mesh without normals its normals, shared by the
// in-memory path (applyCreaseNormals on a whole Mesh) and the dataset
// builder's streaming sources (the same CreaseNormalRule fed face by face),
// so that a mesh drawn in memory and its dataset drawn out of core are lit
// alike.
//
// The rule: every vertex keeps up to kNormalSlots smoothing groups. Faces are
// taken in the order of the input; each adds its unit normal, weighted by its
// area times its angle at the corner, to the group of the vertex whose
// direction is nearest its own when that is within the crease angle, or
// opens a new group (with every group taken, the nearest takes it). A
// corner's normal is then the direction of the group nearest its face's
// normal. So a box stays faceted (its faces meet at 90 degrees), a cylinder
// is smooth around and sharp at its caps, and a scan stays smooth. The
// groups depend only on the faces around a vertex and their order, which
// both paths see alike.
#pragma once

#include <array>
#include <cstdint>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera {

// Default crease angle in degrees: below the 45-degree chamfers common in
// CAD models, above the angle between neighbouring faces of a scan or of a
// cylinder with 12 or more sides.
inline constexpr double kDefaultCreaseAngleDeg = 40.0;
inline constexpr int kNormalSlots = 4;

// The smoothing groups of one vertex: weighted sums of face normals, a zero
// sum for a group not yet opened. 48 bytes, a fixed-size record (the builder
// spills them as such).
struct NormalSlots {
  std::array<glm::vec3, kNormalSlots> sum{};
};

class CreaseNormalRule {
 public:
  // `crease_angle_deg` in [0, 180]: faces whose normals differ by more than
  // this do not share a normal at a vertex. 180 smooths everything.
  explicit CreaseNormalRule(double crease_angle_deg = kDefaultCreaseAngleDeg);

  double creaseAngleDeg() const { return angle_deg_; }

  // Adds the triangle (a, b, c) to the groups of its three vertices. A
  // triangle without area (or with coordinates whose differences overflow)
  // adds nothing.
  void addFace(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, NormalSlots& sa, NormalSlots& sb,
               NormalSlots& sc) const;

  // Index of the group of `slots` that the corner of the face (a, b, c) at
  // that vertex takes, and its unit normal in `out`. A vertex with no group
  // (only faces without area) gives the face's normal, or +z.
  int cornerNormal(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const NormalSlots& slots,
                   glm::vec3& out) const;

 private:
  double angle_deg_;
  float cos_crease_;
};

// Gives `mesh` normals by the rule when it has none: a vertex whose corners
// take more than one group is split into one vertex per group (positions and
// colours copied), so vertex counts grow along creases; triangles keep their
// order. O(triangles). A mesh that has normals is left as it is.
void applyCreaseNormals(Mesh& mesh, const CreaseNormalRule& rule = CreaseNormalRule());

}  // namespace tessera
