// The 20 fixed sample directions of the visibility coefficients: the vertices
// of a regular dodecahedron (iWalk, seeds/000 ch. 3.2, stores 20 per node).
// Cost: O(1); the table is built once.
#include <cmath>

#include <glm/geometric.hpp>

#include "dataset/dataset_format.h"

namespace tessera::dataset {

const std::array<glm::vec3, kVisibilitySamples>& sampleDirections() {
  static const std::array<glm::vec3, kVisibilitySamples> table = [] {
    const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
    const double inv = 1.0 / phi;
    std::array<glm::dvec3, kVisibilitySamples> d{};
    std::size_t k = 0;
    for (double x : {-1.0, 1.0})
      for (double y : {-1.0, 1.0})
        for (double z : {-1.0, 1.0}) d[k++] = {x, y, z};
    for (double a : {-1.0, 1.0})
      for (double b : {-1.0, 1.0}) d[k++] = {0.0, a * inv, b * phi};
    for (double a : {-1.0, 1.0})
      for (double b : {-1.0, 1.0}) d[k++] = {a * inv, b * phi, 0.0};
    for (double a : {-1.0, 1.0})
      for (double b : {-1.0, 1.0}) d[k++] = {a * phi, 0.0, b * inv};
    std::array<glm::vec3, kVisibilitySamples> out{};
    for (std::size_t i = 0; i < kVisibilitySamples; ++i) out[i] = glm::vec3(d[i] / std::sqrt(3.0));
    return out;
  }();
  return table;
}

std::size_t nearestSampleDirection(const glm::vec3& direction) {
  const auto& dirs = sampleDirections();
  std::size_t best = 0;
  float best_dot = -2.0f;
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const float d = glm::dot(dirs[i], direction);
    if (d > best_dot) best_dot = d, best = i;
  }
  return best;
}

}  // namespace tessera::dataset
