// Degenerate data through the whole builder, each case against exact
// expected values: zero-area and needle triangles and duplicated vertices on
// a flat model (zero extent on one axis), a million coincident triangles
// (the depth cap ends the recursion and the summary says so), a model of one
// triangle, and an empty model (refused, nothing written).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "builder/dataset_builder.h"
#include "builder/lod_simplifier.h"
#include "builder/mesh_triangle_source.h"
#include "dataset/dataset_reader.h"
#include "tests/common/test_dir.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
struct TempDir : test::TestDir {
  TempDir() : test::TestDir("tessera_degenerate_test") {}
};

BuildOptions options(const fs::path& out) {
  BuildOptions o;
  o.output_dir = out.string();
  o.max_triangles_per_leaf = 1000;
  o.memory_bytes = 512u << 20;
  o.threads = 2;
  return o;
}

std::uint32_t addTriangle(Mesh& mesh, glm::dvec3 a, glm::dvec3 b, glm::dvec3 c) {
  const auto base = static_cast<std::uint32_t>(mesh.positions.size());
  mesh.positions.insert(mesh.positions.end(), {a, b, c});
  mesh.indices.insert(mesh.indices.end(), {base, base + 1, base + 2});
  return base;
}

// Every finest-level vertex of every leaf, in world metres, and the check
// that each lies inside its node's box (to float rounding of the offsets).
std::vector<glm::dvec3> finestVertices(const dataset::DatasetReader& reader, std::uint64_t& triangles) {
  const dataset::Hierarchy& h = reader.hierarchy();
  std::vector<glm::dvec3> out;
  triangles = 0;
  for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
    const dataset::NodeRecord& n = h.nodes[i];
    if (n.child_count != 0 || n.level_count == 0) continue;
    dataset::NodeGeometry g;
    std::string error;
    EXPECT_TRUE(reader.loadLevel(i, 0, g, error)) << error;
    triangles += g.triangleCount();
    const double slack = 1e-6 * std::max(1.0, glm::length(n.box.size()));
    for (const glm::vec3& p : g.positions) {
      const glm::dvec3 w = n.origin + glm::dvec3(p);
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(w[a], n.box.min[a] - slack) << "node " << i;
        EXPECT_LE(w[a], n.box.max[a] + slack) << "node " << i;
      }
      out.push_back(w);
    }
  }
  return out;
}

// A flat 40 x 40 m sheet at z = 2 of 3200 triangles, with 500 zero-area
// triangles (three collinear corners), 500 whose corners are three copies
// of one vertex, and 300 needles 5 m long and 1e-6 m wide. Nothing is
// dropped (none repeats an index, so none is degenerate by index), every
// triangle is in the finest levels, and every vertex keeps z = 2 exactly as
// far as 16-bit quantization of a zero-height box can tell: the boxes are
// flat and the decoded z equals 2 to float rounding.
TEST(Degenerate, ZeroAreaNeedlesAndDuplicatedVerticesOnAFlatModel) {
  TempDir dir;
  Mesh mesh;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      const glm::dvec3 o(i, j, 2.0);
      addTriangle(mesh, o, o + glm::dvec3(1, 0, 0), o + glm::dvec3(1, 1, 0));
      addTriangle(mesh, o, o + glm::dvec3(1, 1, 0), o + glm::dvec3(0, 1, 0));
    }
  }
  for (int k = 0; k < 500; ++k) {
    const glm::dvec3 a(0.07 * k, 0.05 * k, 2.0);
    addTriangle(mesh, a, a + glm::dvec3(0.3, 0.2, 0), a + glm::dvec3(0.6, 0.4, 0));  // collinear
    addTriangle(mesh, a + glm::dvec3(0.1, 0, 0), a + glm::dvec3(0.1, 0, 0), a + glm::dvec3(0.1, 0, 0));
  }
  for (int k = 0; k < 300; ++k) {
    const glm::dvec3 a(1.0 + 0.1 * k, 3.0, 2.0);
    addTriangle(mesh, a, a + glm::dvec3(0.0, 5.0, 0.0), a + glm::dvec3(1e-6, 5.0, 0.0));
  }
  const std::uint64_t input = mesh.triangleCount();
  ASSERT_EQ(input, 3200u + 1000u + 300u);
  MeshTriangleSource source(mesh, "flat sheet with degenerate triangles");
  BuildSummary s;
  std::string error;
  ASSERT_TRUE(buildDataset(source, options(dir.path / "flat.tess"), s, error)) << error;
  EXPECT_EQ(s.triangles_in, input);
  EXPECT_EQ(s.triangles_finest, input);
  EXPECT_EQ(s.depth_cap_hits, 0u);
  EXPECT_GT(s.leaves, 1u);

  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open((dir.path / "flat.tess").string(), error)) << error;  // boxes, errors, checksums
  const dataset::Hierarchy& h = reader.hierarchy();
  EXPECT_EQ(h.total_triangles, input);
  for (const dataset::NodeRecord& n : h.nodes) {
    EXPECT_EQ(n.box.min.z, 2.0);
    EXPECT_EQ(n.box.max.z, 2.0);
  }
  std::uint64_t triangles = 0;
  const std::vector<glm::dvec3> vertices = finestVertices(reader, triangles);
  EXPECT_EQ(triangles, input);
  double worst_z = 0.0;
  for (const glm::dvec3& v : vertices) worst_z = std::max(worst_z, std::abs(v.z - 2.0));
  EXPECT_LE(worst_z, 1e-6);
}

// A million copies of one triangle and a few triangles elsewhere: no split
// separates the copies, so the cell shrinks towards them until the depth cap
// and stays one leaf of a million triangles; the build ends and counts it.
TEST(Degenerate, AMillionCoincidentTrianglesEndAtTheDepthCap) {
  TempDir dir;
  Mesh mesh;
  mesh.positions = {{5.0, 5.0, 5.0}, {5.25, 5.0, 5.0}, {5.0, 5.25, 5.0}};
  mesh.indices.reserve(3 * 1000010);
  for (int i = 0; i < 1000000; ++i) mesh.indices.insert(mesh.indices.end(), {0u, 1u, 2u});
  for (int i = 0; i < 10; ++i) addTriangle(mesh, {100.0 + i, 0, 0}, {100.5 + i, 0, 0}, {100.0 + i, 0.5, 0});
  MeshTriangleSource source(mesh, "coincident");
  BuildOptions o = options(dir.path / "c.tess");
  o.max_triangles_per_leaf = 32768;
  o.max_cell_depth = 24;
  BuildSummary s;
  std::string error;
  ASSERT_TRUE(buildDataset(source, o, s, error)) << error;
  EXPECT_EQ(s.triangles_finest, 1000010u);
  EXPECT_EQ(s.depth_cap_hits, 1u);
  EXPECT_EQ(s.largest_leaf, 1000000u);
  EXPECT_LE(s.max_depth, 24);
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open((dir.path / "c.tess").string(), error)) << error;
  EXPECT_EQ(reader.hierarchy().total_triangles, 1000010u);
}

TEST(Degenerate, DistinctTrianglesDropsRepeatsAndDegeneratesWhateverTheIndexRange) {
  // Repeats (also rotated), a reversed copy (another triangle: its winding
  // differs), triangles that use a vertex twice, in a scrambled order.
  const std::vector<std::uint32_t> small{7, 3, 5, 3, 5, 7, 5, 7, 3, 7, 5, 3, 1, 1, 2, 4, 9, 4,
                                         0, 1, 2, 2, 0, 1, 9, 8, 6, 6, 9, 8, 3, 3, 3, 0, 2, 1};
  const std::vector<std::uint32_t> expected{0, 1, 2, 0, 2, 1, 3, 5, 7, 3, 7, 5, 6, 9, 8};
  EXPECT_EQ(distinctTriangles(small), expected);
  // Up to 2^21 - 1 (the largest index: 9 + offset) the triangles sort as
  // packed keys; past it, as index triples. The same triangles either way.
  for (const std::uint32_t offset : {(1u << 21) - 10, (1u << 21) - 9, 0xfffffff0u}) {
    std::vector<std::uint32_t> shifted = small, shifted_expected = expected;
    for (auto& i : shifted) i += offset;
    for (auto& i : shifted_expected) i += offset;
    EXPECT_EQ(distinctTriangles(shifted), shifted_expected) << "offset " << offset;
  }
  EXPECT_TRUE(distinctTriangles({}).empty());
  // Random triangles with many repeats, their largest index just under and
  // at each power of two (keys of 1 to 21 bits an index, and past them):
  // the same as rotating and sorting the triples.
  std::mt19937 rng(11);
  for (int bits = 1; bits <= 22; ++bits) {
    for (const std::uint32_t largest : {(1u << bits) - 1, 1u << bits}) {
      std::vector<std::uint32_t> tris;
      for (int t = 0; t < 600; ++t) {
        for (int c = 0; c < 3; ++c)
          tris.push_back(t % 50 == 0 ? largest : static_cast<std::uint32_t>(rng() % (largest + 1)));
        if (t % 3 == 0) tris.insert(tris.end(), tris.end() - 3, tris.end());  // a repeat
      }
      std::vector<std::array<std::uint32_t, 3>> reference;
      for (std::size_t t = 0; t + 2 < tris.size(); t += 3) {
        std::array<std::uint32_t, 3> r{tris[t], tris[t + 1], tris[t + 2]};
        if (r[0] == r[1] || r[1] == r[2] || r[0] == r[2]) continue;
        std::rotate(r.begin(), std::min_element(r.begin(), r.end()), r.end());
        reference.push_back(r);
      }
      std::sort(reference.begin(), reference.end());
      reference.erase(std::unique(reference.begin(), reference.end()), reference.end());
      std::vector<std::uint32_t> want;
      for (const auto& r : reference) want.insert(want.end(), r.begin(), r.end());
      EXPECT_EQ(distinctTriangles(tris), want) << "largest index " << largest;
    }
  }
}

// One triangle: one node, no children, holding that triangle; its corners
// come back within the 16-bit quantization step of its box.
TEST(Degenerate, AModelOfOneTriangle) {
  TempDir dir;
  Mesh mesh;
  const glm::dvec3 a(-3.5, 1.25, 7.0), b(2.0, 1.5, 7.5), c(-1.0, 4.0, 6.0);
  addTriangle(mesh, a, b, c);
  MeshTriangleSource source(mesh, "one triangle");
  BuildSummary s;
  std::string error;
  ASSERT_TRUE(buildDataset(source, options(dir.path / "one.tess"), s, error)) << error;
  EXPECT_EQ(s.nodes, 1u);
  EXPECT_EQ(s.leaves, 1u);
  EXPECT_EQ(s.triangles_finest, 1u);
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open((dir.path / "one.tess").string(), error)) << error;
  const dataset::Hierarchy& h = reader.hierarchy();
  ASSERT_EQ(h.nodes.size(), 1u);
  EXPECT_EQ(h.nodes[0].child_count, 0u);
  ASSERT_GE(h.nodes[0].level_count, 1u);
  EXPECT_EQ(h.nodes[0].levels[0].triangle_count, 1u);
  std::uint64_t triangles = 0;
  const std::vector<glm::dvec3> got = finestVertices(reader, triangles);
  ASSERT_EQ(triangles, 1u);
  ASSERT_EQ(got.size(), 3u);
  const glm::dvec3 step = h.nodes[0].box.size() / 65535.0;
  for (const glm::dvec3& want : {a, b, c}) {
    const bool found = std::any_of(got.begin(), got.end(), [&](const glm::dvec3& v) {
      return std::abs(v.x - want.x) <= step.x + 1e-6 && std::abs(v.y - want.y) <= step.y + 1e-6 &&
             std::abs(v.z - want.z) <= step.z + 1e-6;
    });
    EXPECT_TRUE(found) << want.x << "," << want.y << "," << want.z;
  }
}

// An empty model: refused with the reason, and nothing is left in the
// output's directory.
TEST(Degenerate, AnEmptyModelIsRefusedAndWritesNothing) {
  TempDir dir;
  Mesh empty;
  MeshTriangleSource source(empty, "empty.obj");
  BuildSummary s;
  std::string error;
  EXPECT_FALSE(buildDataset(source, options(dir.path / "e.tess"), s, error));
  EXPECT_NE(error.find("empty.obj: no usable triangles"), std::string::npos) << error;
  EXPECT_TRUE(dir.entries().empty());
}

}  // namespace
}  // namespace tessera::builder
