// Mesh helpers: bounds and areas. O(triangles).
#include "common/mesh.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace tessera {

Box3 bounds(const Mesh& mesh) {
  Box3 box;
  for (const glm::dvec3& p : mesh.positions) box.extend(p);
  return box;
}

double triangleArea(const Mesh& mesh, std::size_t t) {
  const glm::dvec3& a = mesh.positions[mesh.indices[3 * t]];
  return 0.5 * glm::length(glm::cross(mesh.positions[mesh.indices[3 * t + 1]] - a,
                                      mesh.positions[mesh.indices[3 * t + 2]] - a));
}

double surfaceArea(const Mesh& mesh) {
  double area = 0.0;
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) area += triangleArea(mesh, t);
  return area;
}

}  // namespace tessera
