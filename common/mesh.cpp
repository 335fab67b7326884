// Mesh helpers: bounds and area-weighted vertex normals (each face adds its
// unnormalised cross product to its three vertices). O(triangles).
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

void computeVertexNormals(Mesh& mesh) {
  if (mesh.hasNormals()) return;
  std::vector<glm::dvec3> sum(mesh.positions.size(), glm::dvec3(0.0));
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const std::uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    const glm::dvec3 n = glm::cross(mesh.positions[b] - mesh.positions[a],
                                    mesh.positions[c] - mesh.positions[a]);
    sum[a] += n;
    sum[b] += n;
    sum[c] += n;
  }
  mesh.normals.resize(mesh.positions.size());
  for (std::size_t i = 0; i < sum.size(); ++i) {
    const double len = glm::length(sum[i]);
    if (len > 0.0 && std::isfinite(len)) {
      mesh.normals[i] = glm::vec3(sum[i] / len);
      continue;
    }
    // Coordinates near the double range overflow the length (or the sum):
    // scale a finite sum down first; anything else gets +z, as a zero sum does.
    const glm::dvec3& v = sum[i];
    const double largest = std::max({std::fabs(v.x), std::fabs(v.y), std::fabs(v.z)});
    const bool finite = std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
    mesh.normals[i] = finite && largest > 0.0 ? glm::vec3(glm::normalize(v / largest)) : glm::vec3(0.0f, 0.0f, 1.0f);
  }
}

}  // namespace tessera
