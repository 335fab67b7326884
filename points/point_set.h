// The points of one node of a point dataset while it is built: input points
// at a leaf, cluster representatives above (pca_clusters.h). Every array
// but the optional ones holds one entry per point.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera::points {

struct PointSet {
  std::vector<glm::dvec3> positions;  // world metres
  std::vector<float> radii;           // metres, > 0: the splat's radius
  // Radiant flux per unit of splat area, relative to an input point's
  // (1): a representative keeps the flux of what it stands for, radius^2 x
  // weight, summed (seed 003 eq. 1).
  std::vector<float> weights;
  // Metres: no input point this one stands for is farther from it than
  // this (0 for an input point). A level's error is the largest.
  std::vector<float> extents;
  std::vector<glm::vec3> normals;  // optional: unit, or zero where unknown
  std::vector<Rgba8> colors;       // optional
  std::vector<float> scalars;      // optional

  std::size_t size() const { return positions.size(); }
  bool hasNormals() const { return !normals.empty(); }
  bool hasColors() const { return !colors.empty(); }
  bool hasScalars() const { return !scalars.empty(); }
  void reserve(std::size_t n, bool normals_too, bool colors_too, bool scalars_too) {
    positions.reserve(n);
    radii.reserve(n);
    weights.reserve(n);
    extents.reserve(n);
    if (normals_too) normals.reserve(n);
    if (colors_too) colors.reserve(n);
    if (scalars_too) scalars.reserve(n);
  }
  // Appends point i of `from` (which has the same optional arrays).
  void append(const PointSet& from, std::size_t i) {
    positions.push_back(from.positions[i]);
    radii.push_back(from.radii[i]);
    weights.push_back(from.weights[i]);
    extents.push_back(from.extents[i]);
    if (from.hasNormals()) normals.push_back(from.normals[i]);
    if (from.hasColors()) colors.push_back(from.colors[i]);
    if (from.hasScalars()) scalars.push_back(from.scalars[i]);
  }
};

}  // namespace tessera::points
