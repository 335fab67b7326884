// An indexed triangle mesh held in memory: the form every reader and generator
// produces and the in-memory ("draw everything") renderer consumes.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/common.hpp>
#include <glm/vec3.hpp>

namespace tessera {

// Colour of one vertex, 8 bits per channel, linear 0..255.
struct Rgba8 {
  std::uint8_t r = 255, g = 255, b = 255, a = 255;
};

// Positions are in metres, in world coordinates, in double precision so that a
// model placed 10^7 m from the origin keeps millimetre detail (invariant 7).
// `normals` and `colors` are either empty (the input has none) or exactly
// positions.size() long; normals are unit length. `indices` holds three
// entries per triangle, each < positions.size().
struct Mesh {
  std::vector<glm::dvec3> positions;
  std::vector<glm::vec3> normals;
  std::vector<Rgba8> colors;
  std::vector<std::uint32_t> indices;

  std::size_t vertexCount() const { return positions.size(); }
  std::size_t triangleCount() const { return indices.size() / 3; }
  bool hasNormals() const { return !normals.empty(); }
  bool hasColors() const { return !colors.empty(); }
};

// Axis-aligned box in world metres. An empty box has min > max.
struct Box3 {
  glm::dvec3 min{1e300, 1e300, 1e300};
  glm::dvec3 max{-1e300, -1e300, -1e300};

  bool empty() const { return min.x > max.x; }
  // Inline: the builder's partition extends boxes once per triangle and
  // octree level.
  void extend(const glm::dvec3& p) {
    min = glm::min(min, p);
    max = glm::max(max, p);
  }
  void extend(const Box3& b) {
    if (b.empty()) return;
    extend(b.min);
    extend(b.max);
  }
  glm::dvec3 center() const { return (min + max) * 0.5; }
  glm::dvec3 size() const { return max - min; }
};

Box3 bounds(const Mesh& mesh);

// Area of triangle t, and the sum over the mesh's triangles in order (m^2).
double triangleArea(const Mesh& mesh, std::size_t t);
double surfaceArea(const Mesh& mesh);

// Normals for a mesh without them: applyCreaseNormals (common/crease_normals.h).

}  // namespace tessera
