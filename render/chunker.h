// Splits an in-memory Mesh into spatial chunks that the renderer culls and
// draws one by one. Each chunk holds whole triangles of the mesh (none is
// clipped or duplicated), re-indexed onto its own compact vertex list, with a
// world-space box and a double-precision origin at the box centre; positions
// are float offsets from that origin (invariant 7: render relative to the eye).
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera {

struct MeshChunk {
  Box3 bounds;             // world metres, exactly the box of the chunk's vertices
  glm::dvec3 origin{0.0};  // bounds.center()
  // Per local vertex: its offset from `origin` in metres, and the index of the
  // mesh vertex it copies (for normals and colours).
  std::vector<glm::vec3> offsets;
  std::vector<std::uint32_t> source_vertices;
  // Three local vertex indices per triangle, each < offsets.size().
  std::vector<std::uint32_t> indices;
  // Per triangle: its index in the mesh (indices[3*t .. 3*t+2] there),
  // ascending, so a chunk draws its triangles in the mesh's order.
  std::vector<std::uint32_t> source_triangles;

  std::uint32_t triangleCount() const { return static_cast<std::uint32_t>(source_triangles.size()); }
};

// Splits `mesh` into chunks of at most `max_triangles` (>= 1) triangles by a
// recursive median split of the triangle centroids along the longest axis of
// their bounds. Every triangle of the mesh lies in exactly one chunk. The
// result depends only on the mesh and `max_triangles` (deterministic on every
// platform). An empty mesh gives no chunks. The mesh's indices must be in
// range (Mesh's contract).
std::vector<MeshChunk> splitIntoChunks(const Mesh& mesh, std::uint32_t max_triangles);

}  // namespace tessera
