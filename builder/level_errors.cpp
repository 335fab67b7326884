// Measured level errors (see the header).
#include "builder/level_errors.h"

#include <algorithm>
#include <bit>

#include "common/surface_distance.h"

namespace tessera::builder {

namespace {

constexpr std::size_t kLevelVertices = 64;     // at most this many of a level's vertices are measured
constexpr std::size_t kLevelTriangles = 2048;  // points in a level's triangles picked uniformly
constexpr std::size_t kPartVertices = 4;       // at most this many vertices of each connected part

// Appends up to kPartVertices vertices of each connected part of `mesh`:
// triangles sharing vertices or vertex positions (a box whose faces have
// normals of their own is one part, not six), found by union-find, the
// vertices spread over the part's vertex order.
void appendPartVertices(const Mesh& mesh, std::vector<glm::dvec3>& out) {
  // Vertices at one position start in one set, the first of them its root.
  std::vector<std::uint32_t> parent = firstAtPosition(mesh);
  const auto root = [&](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (std::size_t i = 0; i + 2 < mesh.indices.size(); i += 3) {
    const std::uint32_t a = root(mesh.indices[i]);
    for (int k = 1; k < 3; ++k) {
      const std::uint32_t b = root(mesh.indices[i + k]);
      if (a != b) parent[b] = a;
    }
  }
  // Each part's vertices in index order; every stride-th of them, the stride
  // from the part's size.
  std::vector<std::uint32_t> size(parent.size(), 0), seen(parent.size(), 0);
  for (std::uint32_t v = 0; v < parent.size(); ++v) ++size[root(v)];
  for (std::uint32_t v = 0; v < parent.size(); ++v) {
    const std::uint32_t r = root(v);
    const std::uint32_t stride = (size[r] + kPartVertices - 1) / kPartVertices;
    if (seen[r]++ % stride == 0) out.push_back(mesh.positions[v]);
  }
}

}  // namespace

std::uint64_t boxSeed(const Box3& box) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const glm::dvec3* corner : {&box.min, &box.max}) {
    for (int a = 0; a < 3; ++a) h = (h ^ std::bit_cast<std::uint64_t>((*corner)[a])) * 0x100000001b3ull;
  }
  return h;
}

void measureLevelErrors(std::vector<LodLevel>& levels, std::size_t first, const std::vector<const Mesh*>& finest,
                        float base_error_m, std::uint64_t seed) {
  if (first >= levels.size()) return;
  // Each distinct triangle once (a million copies of one triangle would
  // each be tested by every query near it).
  const auto corners = [](const Mesh& m, TriangleCorners& out) {
    for (const std::uint32_t i : distinctTriangles(m.indices)) out.push_back(m.positions[i]);
  };
  TriangleCorners fine;
  for (const Mesh* m : finest) corners(*m, fine);
  if (fine.empty()) return;
  const TriangleGrid fine_grid(fine);
  // The finer side's points once for every level: by area, by triangle, and
  // a few vertices of every connected part (a level that drops a small part
  // is furthest from the finest there, and a part of a few dozen triangles
  // among thousands may get no sample by area or by triangle). Mostly by
  // area: with 512 by area a leaf level of the 100k plant stored half its
  // error (1.07 m against 2.17 m sampled densely).
  std::vector<glm::dvec3> fine_points = samplePoints(fine, SampleCounts{false, 2048, 512}, seed);
  for (const Mesh* m : finest) appendPartVertices(*m, fine_points);
  float floor = first > 0 ? levels[first - 1].error_m : 0.f;
  for (std::size_t l = first; l < levels.size(); ++l) {
    TriangleCorners level;
    corners(levels[l].mesh, level);
    double deviation_m = 0.0;  // the larger side: away (the level from the finer) or missing (the finer from the level)
    if (!level.empty()) {
      const TriangleGrid level_grid(level);
      // By area, and in kLevelTriangles triangles picked uniformly (several
      // in each triangle of a coarse level): a coarse triangle is furthest
      // from the finer surface inside it, its vertices being the finer
      // surface's own. (One point a triangle of a coarse level let a level of
      // the seam test's isosurface store two thirds of its error.)
      std::vector<glm::dvec3> points = samplePoints(level, SampleCounts{false, 256, kLevelTriangles}, seed + l);
      const std::vector<glm::dvec3>& vertices = levels[l].mesh.positions;
      const std::size_t stride = (vertices.size() + kLevelVertices - 1) / kLevelVertices;
      for (std::size_t v = 0; v < vertices.size(); v += stride) points.push_back(vertices[v]);
      // Distances under what the level will be raised to anyway need not
      // be found, and the second side need only be searched above the first.
      const double enough = std::max(0.0, static_cast<double>(floor) - static_cast<double>(base_error_m));
      const double missing = largestDistance(fine_points, level_grid, enough);
      deviation_m = largestDistance(points, fine_grid, missing);
    }
    const float measured = base_error_m + static_cast<float>(deviation_m);
    levels[l].error_m = std::max(floor, measured);
    floor = levels[l].error_m;
  }
}

}  // namespace tessera::builder
