// The crease-angle normal rule against analytic normals: a box's faces, a
// cylinder's radial sides and flat caps, a sphere's radius.
#include "common/crease_normals.h"

#include <cmath>
#include <map>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

namespace tessera {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A closed unit box of 8 shared vertices, 12 triangles wound outwards,
// placed at `origin` and scaled by `size`.
Mesh box(glm::dvec3 origin, double size) {
  Mesh m;
  for (int i = 0; i < 8; ++i) m.positions.push_back(origin + size * glm::dvec3(i & 1, (i >> 1) & 1, (i >> 2) & 1));
  const std::uint32_t quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                     {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) m.indices.insert(m.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
  return m;
}

// The outward normal of the face that triangle t lies in.
glm::dvec3 faceNormal(const Mesh& m, std::size_t t) {
  const glm::dvec3 a = m.positions[m.indices[3 * t]];
  return glm::normalize(glm::cross(m.positions[m.indices[3 * t + 1]] - a, m.positions[m.indices[3 * t + 2]] - a));
}

TEST(CreaseNormals, BoxStaysFaceted) {
  for (const auto& [origin, size] : std::map<double, double>{{0.0, 1.0}, {1e7, 0.1}, {-3.0, 1e4}}) {
    Mesh m = box(glm::dvec3(origin), size);
    applyCreaseNormals(m);
    ASSERT_TRUE(m.hasNormals());
    EXPECT_EQ(m.vertexCount(), 24u);  // every corner of the box splits three ways
    for (std::size_t t = 0; t < m.triangleCount(); ++t) {
      const glm::dvec3 want = faceNormal(m, t);
      for (int k = 0; k < 3; ++k) {
        EXPECT_GT(glm::dot(glm::dvec3(m.normals[m.indices[3 * t + k]]), want), 0.99999) << "triangle " << t;
      }
    }
  }
}

TEST(CreaseNormals, BoxAt180DegreesIsSmooth) {
  Mesh m = box(glm::dvec3(0.0), 2.0);
  applyCreaseNormals(m, CreaseNormalRule(180.0));
  EXPECT_EQ(m.vertexCount(), 8u);
  for (std::size_t v = 0; v < 8; ++v) {
    // Each corner of the box: the diagonal through it, pointing outwards.
    const glm::dvec3 out = glm::normalize(m.positions[v] - glm::dvec3(1.0));
    EXPECT_GT(glm::dot(glm::dvec3(m.normals[v]), out), 0.9999) << "vertex " << v;
  }
}

// A closed cylinder of `sides` sides around z, shared vertices: rim rings at
// z = 0 and z = 1 and a centre vertex per cap.
Mesh cylinder(int sides) {
  Mesh m;
  for (int z = 0; z < 2; ++z) {
    for (int i = 0; i < sides; ++i) {
      const double a = 2 * kPi * i / sides;
      m.positions.emplace_back(std::cos(a), std::sin(a), z);
    }
  }
  const auto n = static_cast<std::uint32_t>(sides);
  m.positions.emplace_back(0, 0, 0);
  m.positions.emplace_back(0, 0, 1);
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t j = (i + 1) % n;
    m.indices.insert(m.indices.end(), {i, j, n + j, i, n + j, n + i});  // side
    m.indices.insert(m.indices.end(), {2 * n, j, i});                   // bottom, facing -z
    m.indices.insert(m.indices.end(), {2 * n + 1, n + i, n + j});       // top, facing +z
  }
  return m;
}

TEST(CreaseNormals, CylinderIsSmoothAroundAndSharpAtItsCaps) {
  Mesh m = cylinder(24);
  applyCreaseNormals(m);
  for (std::size_t t = 0; t < m.triangleCount(); ++t) {
    const glm::dvec3 face = faceNormal(m, t);
    const bool cap = std::fabs(face.z) > 0.5;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = m.indices[3 * t + k];
      const glm::dvec3 n(m.normals[v]);
      if (cap) {
        EXPECT_GT(glm::dot(n, face), 0.99999) << "cap triangle " << t;
      } else {
        // Smooth: the radius through the vertex, not the face's normal.
        const glm::dvec3 radial = glm::normalize(glm::dvec3(m.positions[v].x, m.positions[v].y, 0.0));
        EXPECT_GT(glm::dot(n, radial), 0.99999) << "side triangle " << t;
      }
    }
  }
  // The rim vertices split in two (side and cap); the cap centres do not.
  EXPECT_EQ(m.vertexCount(), 2u * 24u * 2u + 2u);
}

TEST(CreaseNormals, FlatDrawsEveryFaceFlat) {
  Mesh m = cylinder(24);
  applyCreaseNormals(m, CreaseNormalRule(0.0));
  for (std::size_t t = 0; t < m.triangleCount(); ++t) {
    const glm::dvec3 face = faceNormal(m, t);
    for (int k = 0; k < 3; ++k) {
      // A side's two triangles are coplanar; a fourth group at the rim is
      // shared by the nearest faces once four are open, so allow a slant.
      EXPECT_GT(glm::dot(glm::dvec3(m.normals[m.indices[3 * t + k]]), face), 0.95) << "triangle " << t;
    }
  }
}

// An icosahedron subdivided `levels` times onto the unit sphere.
Mesh sphere(int levels) {
  const double p = (1 + std::sqrt(5.0)) / 2;
  Mesh m;
  for (const glm::dvec3& v : {glm::dvec3(-1, p, 0), glm::dvec3(1, p, 0), glm::dvec3(-1, -p, 0), glm::dvec3(1, -p, 0),
                              glm::dvec3(0, -1, p), glm::dvec3(0, 1, p), glm::dvec3(0, -1, -p), glm::dvec3(0, 1, -p),
                              glm::dvec3(p, 0, -1), glm::dvec3(p, 0, 1), glm::dvec3(-p, 0, -1), glm::dvec3(-p, 0, 1)}) {
    m.positions.push_back(glm::normalize(v));
  }
  m.indices = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4,  11, 10, 2,  10, 7, 6, 7, 1, 8,
               3, 9,  4, 3, 4, 2, 3, 2, 6, 3, 6, 8,  3, 8,  9,  4, 9, 5, 2, 4,  11, 6,  2,  10, 8,  6, 7, 9, 8, 1};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto middle = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      const auto [it, added] = mid.try_emplace(key, static_cast<std::uint32_t>(m.positions.size()));
      if (added) m.positions.push_back(glm::normalize(m.positions[a] + m.positions[b]));
      return it->second;
    };
    std::vector<std::uint32_t> next;
    for (std::size_t t = 0; t < m.indices.size(); t += 3) {
      const std::uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
      const std::uint32_t ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
      next.insert(next.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    m.indices = std::move(next);
  }
  return m;
}

TEST(CreaseNormals, SphereIsSmoothAndPointsOutwards) {
  Mesh m = sphere(3);
  const std::size_t vertices = m.vertexCount();
  applyCreaseNormals(m);
  EXPECT_EQ(m.vertexCount(), vertices);  // nothing split
  for (std::size_t v = 0; v < vertices; ++v) {
    EXPECT_GT(glm::dot(glm::dvec3(m.normals[v]), m.positions[v]), 0.999) << "vertex " << v;
  }
}

TEST(CreaseNormals, ColoursFollowSplitVerticesAndMeshesWithNormalsStayAsTheyAre) {
  Mesh m = box(glm::dvec3(0.0), 1.0);
  for (std::size_t v = 0; v < 8; ++v) m.colors.push_back({static_cast<std::uint8_t>(v * 30), 0, 0, 255});
  const Mesh before = m;
  applyCreaseNormals(m);
  ASSERT_EQ(m.colors.size(), m.vertexCount());
  for (std::size_t k = 0; k < m.indices.size(); ++k) {
    EXPECT_EQ(m.colors[m.indices[k]].r, before.colors[before.indices[k]].r);
    EXPECT_EQ(m.positions[m.indices[k]], before.positions[before.indices[k]]);
  }
  Mesh again = m;
  again.normals[0] = glm::vec3(1, 0, 0);
  applyCreaseNormals(again);
  EXPECT_EQ(again.normals[0], glm::vec3(1, 0, 0));
  EXPECT_EQ(again.vertexCount(), m.vertexCount());
}

TEST(CreaseNormals, FacesWithoutAreaAddNothing) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}};
  m.indices = {0, 1, 2, 0, 1, 3};  // the second is a line
  applyCreaseNormals(m);
  for (std::uint32_t i : m.indices) EXPECT_EQ(m.normals[i], glm::vec3(0, 0, 1));
}

}  // namespace
}  // namespace tessera
