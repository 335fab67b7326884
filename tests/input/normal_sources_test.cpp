// The builder's streamed normals against the in-memory path's: a mesh file
// without normals, read whole (readMesh + applyCreaseNormals, what
// tessera-server --mesh draws) and streamed (openTriangleSource, what
// tessera-build stores), must give every corner the same normal, bit for
// bit, in OBJ, PLY and STL, in one window or several.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "common/crease_normals.h"
#include "input/sources.h"
#include "source_testing.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::TempDir;

constexpr double kPi = 3.14159265358979323846;

// A CAD-like part: a box with a cylinder standing on it, shared vertices,
// at `origin`, `scale` metres a unit.
Mesh part(glm::dvec3 origin, double scale, int sides) {
  Mesh m;
  auto add = [&](glm::dvec3 p) {
    m.positions.push_back(origin + scale * p);
    return static_cast<std::uint32_t>(m.positions.size() - 1);
  };
  std::uint32_t b[8];
  for (int i = 0; i < 8; ++i)
    b[i] = add(glm::dvec3(2.0 * (i & 1) - 1, 2.0 * ((i >> 1) & 1) - 1, -((i >> 2) & 1) * 0.5));
  const int quads[6][4] = {{4, 6, 7, 5}, {0, 1, 3, 2}, {0, 4, 5, 1}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& q : quads) m.indices.insert(m.indices.end(), {b[q[0]], b[q[1]], b[q[2]], b[q[0]], b[q[2]], b[q[3]]});
  std::vector<std::uint32_t> lo, hi;
  for (int i = 0; i < sides; ++i) {
    const double a = 2 * kPi * i / sides;
    lo.push_back(add({0.5 * std::cos(a), 0.5 * std::sin(a), 0.0}));
    hi.push_back(add({0.5 * std::cos(a), 0.5 * std::sin(a), 1.5}));
  }
  const std::uint32_t top = add({0, 0, 1.5});
  for (int i = 0; i < sides; ++i) {
    const int j = (i + 1) % sides;
    m.indices.insert(m.indices.end(), {lo[i], lo[j], hi[j], lo[i], hi[j], hi[i], top, hi[i], hi[j]});
  }
  return m;
}

std::string objText(const Mesh& m) {
  std::string s = "# no normals\n";
  char line[128];
  for (const glm::dvec3& p : m.positions) {
    std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", p.x, p.y, p.z);
    s += line;
  }
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    std::snprintf(line, sizeof line, "f %u %u %u\n", m.indices[t] + 1, m.indices[t + 1] + 1, m.indices[t + 2] + 1);
    s += line;
  }
  return s;
}

std::string plyBinary(const Mesh& m) {
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(m.vertexCount()) +
                  "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
                  std::to_string(m.triangleCount()) + "\nproperty list uchar uint vertex_indices\nend_header\n";
  for (const glm::dvec3& p : m.positions) {
    for (int a = 0; a < 3; ++a) test::put<double>(s, p[a], false);
  }
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    s += '\3';
    for (int k = 0; k < 3; ++k) test::put<std::uint32_t>(s, m.indices[t + k], false);
  }
  return s;
}

// Binary STL; corners exactly representable in float, so welding is exact.
std::string stlBinary(const Mesh& m) {
  std::string s(80, ' ');
  test::put<std::uint32_t>(s, static_cast<std::uint32_t>(m.triangleCount()), false);
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    for (int a = 0; a < 3; ++a) test::put<float>(s, 0.0f, false);  // facet normal: not used
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) test::put<float>(s, static_cast<float>(m.positions[m.indices[t + k]][a]), false);
    }
    s += std::string(2, '\0');
  }
  return s;
}

// Every corner's normal as the in-memory path gives it.
std::vector<glm::vec3> inMemory(const std::string& path, const CreaseNormalRule& rule) {
  Mesh mesh = readMesh(path);
  EXPECT_FALSE(mesh.hasNormals());
  applyCreaseNormals(mesh, rule);
  std::vector<glm::vec3> corners;
  for (std::uint32_t i : mesh.indices) corners.push_back(mesh.normals[i]);
  return corners;
}

void expectSameNormals(const std::string& path, const VertexStoreOptions& store, NormalOptions normals) {
  auto source = openTriangleSource(path, store, normals);
  ASSERT_TRUE(source->hasNormals());
  const test::Drained d = test::drain(*source, 1000);
  const std::vector<glm::vec3> want = inMemory(path, CreaseNormalRule(normals.crease_angle_deg));
  ASSERT_EQ(d.normals.size(), want.size()) << path;
  std::size_t differ = 0;
  for (std::size_t k = 0; k < want.size(); ++k) differ += d.normals[k] != want[k];
  EXPECT_EQ(differ, 0u) << path << ": corners whose streamed normal is not the in-memory one";
  EXPECT_NE(source->normalsNote().find("computed (crease angle"), std::string::npos) << source->normalsNote();
}

TEST(NormalSources, StreamedNormalsAreTheInMemoryOnes) {
  TempDir dir;
  // Millimetres far from the origin, and centimetres at it.
  const Mesh far_part = part({4.2e6, -1.3e6, 512.0}, 1e-3, 20);
  const Mesh small_part = part({0.0, 0.0, 0.0}, 0.05, 32);
  for (const double angle : {kDefaultCreaseAngleDeg, 10.0, 180.0}) {
    NormalOptions normals;
    normals.crease_angle_deg = angle;
    expectSameNormals(dir.write("far.obj", objText(far_part)), {}, normals);
    expectSameNormals(dir.write("far.ply", plyBinary(far_part)), {}, normals);
    expectSameNormals(dir.write("small.stl", stlBinary(small_part)), {}, normals);
  }
}

TEST(NormalSources, ANormalPassInSeveralWindowsGivesTheSameNormals) {
  TempDir dir;
  // A height field of 300 x 300 vertices: more than one window (2^16
  // vertices) at the smallest budget.
  Mesh grid;
  const int side = 300;
  for (int j = 0; j < side; ++j) {
    for (int i = 0; i < side; ++i) grid.positions.emplace_back(i, j, 3.0 * std::sin(0.2 * i) * std::cos(0.13 * j));
  }
  for (int j = 0; j + 1 < side; ++j) {
    for (int i = 0; i + 1 < side; ++i) {
      const auto a = static_cast<std::uint32_t>(j * side + i), b = a + 1, c = a + side + 1, d = a + side;
      grid.indices.insert(grid.indices.end(), {a, b, c, a, c, d});
    }
  }
  const std::string path = dir.write("grid.obj", objText(grid));
  VertexStoreOptions store;
  store.memory_bytes = 1 << 20;  // the vertices spill, too
  store.spill_dir = dir.path("spill");
  NormalOptions normals;
  normals.memory_bytes = 1 << 20;
  expectSameNormals(path, store, normals);
  auto source = openTriangleSource(path, store, normals);
  EXPECT_NE(source->normalsNote().find("in 2 passes"), std::string::npos) << source->normalsNote();
}

TEST(NormalSources, NoneStoresNoNormals) {
  TempDir dir;
  const Mesh m = part({0, 0, 0}, 1.0, 12);
  NormalOptions none;
  none.mode = NormalOptions::Mode::kNone;
  for (const std::string& path : {dir.write("p.obj", objText(m)), dir.write("p.stl", stlBinary(m))}) {
    auto source = openTriangleSource(path, {}, none);
    EXPECT_FALSE(source->hasNormals()) << path;
    const test::Drained d = test::drain(*source, 100);
    EXPECT_EQ(d.triangles.size(), m.triangleCount());
    EXPECT_TRUE(d.normals.empty());
  }
}

TEST(NormalSources, ThePassReportsItsProgressInBytes) {
  TempDir dir;
  const std::string path = dir.write("p.ply", plyBinary(part({0, 0, 0}, 1.0, 12)));
  std::uint64_t last = 0, size = 0;
  NormalOptions normals;
  normals.progress = [&](std::uint64_t done, std::uint64_t total) { last = done, size = total; };
  auto source = openTriangleSource(path, {}, normals);
  EXPECT_EQ(std::string(source->progressUnit()), "B");
  EXPECT_GT(size, 0u);
  EXPECT_EQ(last, size);
}

// OBJ vertex colours ("v x y z r g b", as MeshLab writes them) stream as the
// Mesh reader keeps them, in 0..1 and in 0..255, and a file where one vertex
// has none streams none, as the reader keeps none.
TEST(NormalSources, ObjVertexColoursStreamAsTheMeshReaderKeepsThem) {
  TempDir dir;
  const Mesh m = part({0, 0, 0}, 1.0, 12);
  for (const double top : {1.0, 255.0}) {
    std::string text;
    char line[160];
    for (std::size_t v = 0; v < m.vertexCount(); ++v) {
      const glm::dvec3& p = m.positions[v];
      std::snprintf(line, sizeof line, "v %.17g %.17g %.17g %.4f %.4f %.4f\n", p.x, p.y, p.z,
                    top * static_cast<double>(v % 7) / 6.0, top * 0.5, top * static_cast<double>(v % 3) / 2.0);
      text += line;
    }
    const std::string obj = objText(m);
    text += obj.substr(obj.find("f "));
    const std::string path = dir.write("coloured.obj", text);
    const Mesh whole = readMesh(path);
    ASSERT_TRUE(whole.hasColors());
    auto source = openTriangleSource(path);
    ASSERT_TRUE(source->hasColors()) << top;
    const test::Drained d = test::drain(*source, 7);
    ASSERT_EQ(d.colors.size(), whole.indices.size());
    for (std::size_t k = 0; k < whole.indices.size(); ++k) {
      const Rgba8 want = whole.colors[whole.indices[k]];
      EXPECT_TRUE(d.colors[k].r == want.r && d.colors[k].g == want.g && d.colors[k].b == want.b) << "corner " << k;
    }
    // One vertex without a colour, after the others (found by the scan):
    // neither path keeps any.
    const std::string partial = dir.write("partial.obj", text + "v 0 0 0\n");
    EXPECT_FALSE(readMesh(partial).hasColors());
    EXPECT_FALSE(openTriangleSource(partial)->hasColors());
  }
}

}  // namespace
}  // namespace tessera
