// The spatial chunker: every triangle lands in exactly one chunk, chunks
// respect the size limit, are compactly re-indexed, their boxes hold their
// vertices, offsets reproduce the world positions, and the split is
// deterministic and spatial.
#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "render/chunker.h"

namespace tessera {
namespace {

// A soup of `triangles` small triangles scattered in a box of `extent_m`
// around `center`, sharing vertices with their neighbours in index order.
Mesh randomMesh(std::uint32_t triangles, std::uint32_t seed, glm::dvec3 center = glm::dvec3(0.0),
                double extent_m = 100.0) {
  std::mt19937_64 rng(seed);
  const auto unit = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  Mesh mesh;
  const std::uint32_t vertices = triangles + 2;
  for (std::uint32_t v = 0; v < vertices; ++v) {
    mesh.positions.push_back(center + extent_m * glm::dvec3(unit() - 0.5, unit() - 0.5, unit() - 0.5));
  }
  for (std::uint32_t t = 0; t < triangles; ++t) {
    // A strip in index order plus some random far-reaching triangles.
    if (t % 5 == 4) {
      mesh.indices.insert(mesh.indices.end(),
                          {static_cast<std::uint32_t>(rng() % vertices), static_cast<std::uint32_t>(rng() % vertices),
                           static_cast<std::uint32_t>(rng() % vertices)});
    } else {
      mesh.indices.insert(mesh.indices.end(), {t, t + 1, t + 2});
    }
  }
  return mesh;
}

void expectValidChunks(const Mesh& mesh, const std::vector<MeshChunk>& chunks, std::uint32_t max_triangles) {
  std::vector<std::uint32_t> all;
  for (const MeshChunk& chunk : chunks) {
    ASSERT_GT(chunk.triangleCount(), 0u);
    ASSERT_LE(chunk.triangleCount(), max_triangles);
    ASSERT_EQ(chunk.indices.size(), 3u * chunk.triangleCount());
    ASSERT_EQ(chunk.offsets.size(), chunk.source_vertices.size());
    ASSERT_TRUE(std::is_sorted(chunk.source_triangles.begin(), chunk.source_triangles.end()));
    EXPECT_EQ(chunk.origin, chunk.bounds.center());

    // Compact: every local vertex is used, and none appears twice.
    std::vector<bool> used(chunk.offsets.size(), false);
    for (std::size_t i = 0; i < chunk.indices.size(); ++i) {
      ASSERT_LT(chunk.indices[i], chunk.offsets.size());
      used[chunk.indices[i]] = true;
      // The local triangle is the mesh triangle it claims to be.
      const std::uint32_t source_triangle = chunk.source_triangles[i / 3];
      EXPECT_EQ(chunk.source_vertices[chunk.indices[i]], mesh.indices[3 * source_triangle + i % 3]);
    }
    EXPECT_TRUE(std::all_of(used.begin(), used.end(), [](bool u) { return u; }));
    std::vector<std::uint32_t> sources = chunk.source_vertices;
    std::sort(sources.begin(), sources.end());
    EXPECT_EQ(std::adjacent_find(sources.begin(), sources.end()), sources.end());

    // Boxes hold their vertices; float offsets give back the world position
    // to float precision of the chunk's own size, not of the world coordinate.
    const double tolerance = 1e-6 * std::max(1.0, glm::length(chunk.bounds.size()));
    for (std::size_t i = 0; i < chunk.offsets.size(); ++i) {
      const glm::dvec3 p = mesh.positions[chunk.source_vertices[i]];
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(p[a], chunk.bounds.min[a]);
        EXPECT_LE(p[a], chunk.bounds.max[a]);
      }
      const glm::dvec3 back = chunk.origin + glm::dvec3(chunk.offsets[i]);
      EXPECT_LE(glm::length(back - p), tolerance);
    }
    all.insert(all.end(), chunk.source_triangles.begin(), chunk.source_triangles.end());
  }
  // Every triangle exactly once.
  std::sort(all.begin(), all.end());
  ASSERT_EQ(all.size(), mesh.triangleCount());
  for (std::uint32_t t = 0; t < all.size(); ++t) ASSERT_EQ(all[t], t);
}

TEST(Chunker, EveryTriangleExactlyOnceWithinTheLimit) {
  const Mesh mesh = randomMesh(5000, 7);
  for (const std::uint32_t limit : {1u, 3u, 64u, 1000u, 4999u, 5000u, 65536u}) {
    SCOPED_TRACE("max_triangles " + std::to_string(limit));
    const std::vector<MeshChunk> chunks = splitIntoChunks(mesh, limit);
    expectValidChunks(mesh, chunks, limit);
    if (limit >= 5000) {
      EXPECT_EQ(chunks.size(), 1u);
    } else {
      // Median splits leave no chunk below half the limit.
      EXPECT_LE(chunks.size(), 2 * (5000 + limit - 1) / limit);
    }
  }
}

TEST(Chunker, Deterministic) {
  const Mesh mesh = randomMesh(3000, 11);
  const std::vector<MeshChunk> a = splitIntoChunks(mesh, 100);
  const std::vector<MeshChunk> b = splitIntoChunks(mesh, 100);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].source_triangles, b[i].source_triangles);
    EXPECT_EQ(a[i].source_vertices, b[i].source_vertices);
    EXPECT_EQ(a[i].indices, b[i].indices);
    EXPECT_EQ(a[i].origin, b[i].origin);
    ASSERT_EQ(a[i].offsets.size(), b[i].offsets.size());
    for (std::size_t v = 0; v < a[i].offsets.size(); ++v) EXPECT_EQ(a[i].offsets[v], b[i].offsets[v]);
  }
}

TEST(Chunker, EqualCentroidsStillSplit) {
  // Ties everywhere: the triangle index breaks them.
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  for (int t = 0; t < 100; ++t) mesh.indices.insert(mesh.indices.end(), {0u, 1u, 2u});
  const std::vector<MeshChunk> chunks = splitIntoChunks(mesh, 8);
  expectValidChunks(mesh, chunks, 8);
}

TEST(Chunker, SplitsSpatially) {
  // Two clusters 1 km apart, 500 triangles each: chunks of 500 must not mix them.
  Mesh left = randomMesh(500, 3, {-500.0, 0.0, 0.0}, 10.0);
  const Mesh right = randomMesh(500, 4, {500.0, 0.0, 0.0}, 10.0);
  const std::uint32_t base = static_cast<std::uint32_t>(left.positions.size());
  left.positions.insert(left.positions.end(), right.positions.begin(), right.positions.end());
  for (const std::uint32_t i : right.indices) left.indices.push_back(base + i);
  const std::vector<MeshChunk> chunks = splitIntoChunks(left, 500);
  expectValidChunks(left, chunks, 500);
  ASSERT_EQ(chunks.size(), 2u);
  EXPECT_LT(chunks[0].bounds.max.x, 0.0);
  EXPECT_GT(chunks[1].bounds.min.x, 0.0);
}

TEST(Chunker, FarFromTheOriginOffsetsStaySmall) {
  // At 1e7 m a float has a spacing of 1 m; offsets from a double origin keep
  // the chunk's detail (invariant 7).
  const Mesh mesh = randomMesh(2000, 5, {1e7, -1e7, 3e6}, 2.0);
  const std::vector<MeshChunk> chunks = splitIntoChunks(mesh, 300);
  expectValidChunks(mesh, chunks, 300);
  for (const MeshChunk& chunk : chunks) {
    for (const glm::vec3& o : chunk.offsets) EXPECT_LE(glm::length(o), 2.0f);
  }
}

TEST(Chunker, EmptyMeshGivesNoChunks) { EXPECT_TRUE(splitIntoChunks(Mesh{}, 10).empty()); }

}  // namespace
}  // namespace tessera
