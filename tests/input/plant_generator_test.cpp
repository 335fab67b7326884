// The procedural plant: bit-identical output per seed (pinned by a stored
// hash), triangle count within 5% of the target, geometry inside the site,
// unit normals, colours, and the documented open corridors kept clear.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "input/plant_generator.h"

namespace tessera {
namespace {

// FNV-1a over the bytes of every array, in a fixed order.
std::uint64_t hashMesh(const Mesh& mesh) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  auto add = [&](const void* data, std::size_t bytes) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  };
  add(mesh.positions.data(), mesh.positions.size() * sizeof(glm::dvec3));
  add(mesh.normals.data(), mesh.normals.size() * sizeof(glm::vec3));
  add(mesh.colors.data(), mesh.colors.size() * sizeof(Rgba8));
  add(mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));
  return h;
}

Mesh timedPlant(std::uint64_t target, std::uint64_t seed = 1) {
  const auto start = std::chrono::steady_clock::now();
  const Mesh mesh = generatePlant({target, seed});
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("plant target %llu seed %llu: %zu triangles (%+.3f%%), %zu vertices, %.3f s\n",
              static_cast<unsigned long long>(target), static_cast<unsigned long long>(seed), mesh.triangleCount(),
              100.0 * (static_cast<double>(mesh.triangleCount()) / target - 1.0), mesh.vertexCount(), s);
  return mesh;
}

void expectWellFormed(const Mesh& mesh) {
  ASSERT_EQ(mesh.normals.size(), mesh.positions.size());
  ASSERT_EQ(mesh.colors.size(), mesh.positions.size());
  ASSERT_EQ(mesh.indices.size() % 3, 0u);
  const Box3 site = plantSiteBounds();
  const double tol = 1e-6;
  std::size_t outside = 0, bad_normals = 0, bad_triangles = 0;
  for (const glm::dvec3& p : mesh.positions) {
    for (int a = 0; a < 3; ++a) {
      if (!(p[a] >= site.min[a] - tol && p[a] <= site.max[a] + tol)) ++outside;
    }
  }
  for (const glm::vec3& n : mesh.normals) {
    if (!(std::fabs(glm::length(n) - 1.0f) < 1e-4f)) ++bad_normals;
  }
  std::size_t inverted = 0;
  for (std::size_t t = 0; t < mesh.indices.size(); t += 3) {
    const std::uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    if (a >= mesh.vertexCount() || b >= mesh.vertexCount() || c >= mesh.vertexCount() || a == b || b == c || a == c) {
      ++bad_triangles;
      continue;
    }
    // Counter-clockwise seen from the side the normals point to.
    const glm::dvec3 g = glm::cross(mesh.positions[b] - mesh.positions[a], mesh.positions[c] - mesh.positions[a]);
    const glm::dvec3 n = glm::dvec3(mesh.normals[a]) + glm::dvec3(mesh.normals[b]) + glm::dvec3(mesh.normals[c]);
    if (glm::dot(g, n) < 0.0) ++inverted;
  }
  EXPECT_EQ(inverted, 0u) << "triangles wound against their normals";
  EXPECT_EQ(outside, 0u) << "coordinates outside plantSiteBounds()";
  EXPECT_EQ(bad_normals, 0u) << "normals not of unit length";
  EXPECT_EQ(bad_triangles, 0u) << "triangles with a bad or repeated index";
}

void expectCountNear(const Mesh& mesh, std::uint64_t target) {
  const double ratio = static_cast<double>(mesh.triangleCount()) / static_cast<double>(target);
  EXPECT_GT(ratio, 0.95) << mesh.triangleCount() << " for target " << target;
  EXPECT_LT(ratio, 1.05) << mesh.triangleCount() << " for target " << target;
}

TEST(PlantGenerator, SmallPlantIsWellFormed) {
  const Mesh mesh = timedPlant(20'000);
  expectCountNear(mesh, 20'000);
  expectWellFormed(mesh);
  EXPECT_TRUE(mesh.hasColors());
  EXPECT_TRUE(mesh.hasNormals());
}

TEST(PlantGenerator, MediumPlantIsWellFormed) {
  const Mesh mesh = timedPlant(200'000);
  expectCountNear(mesh, 200'000);
  expectWellFormed(mesh);
}

TEST(PlantGenerator, DefaultSizePlant) {
  const Mesh mesh = timedPlant(2'000'000);
  expectCountNear(mesh, 2'000'000);
  expectWellFormed(mesh);
  // The plant fills the site: its bounds reach near every side.
  const Box3 box = bounds(mesh);
  EXPECT_LT(box.min.x, -99.0);
  EXPECT_GT(box.max.x, 99.0);
  EXPECT_LT(box.min.y, -99.0);
  EXPECT_GT(box.max.y, 99.0);
  EXPECT_GT(box.max.z, 20.0);
}

TEST(PlantGenerator, SameSeedSameBytes) {
  const Mesh a = generatePlant({150'000, 5});
  const Mesh b = generatePlant({150'000, 5});
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(hashMesh(a), hashMesh(b));
}

TEST(PlantGenerator, OutputIsPinned) {
  // Bit-identical on every platform: own PRNG, own sine. When the generator
  // is changed on purpose, replace the value with the one printed here.
  const Mesh mesh = generatePlant({20'000, 1});
  const std::uint64_t h = hashMesh(mesh);
  std::printf("plant 20000 seed 1: hash 0x%016llx\n", static_cast<unsigned long long>(h));
  EXPECT_EQ(h, 0x847ac4e1b3add4a4ull);
}

TEST(PlantGenerator, DifferentSeedsDiffer) {
  const Mesh a = generatePlant({50'000, 1});
  const Mesh b = generatePlant({50'000, 2});
  EXPECT_NE(hashMesh(a), hashMesh(b));
  expectCountNear(b, 50'000);
}

TEST(PlantGenerator, CountWithinFivePercentAcrossTargets) {
  for (std::uint64_t target : {20'000ull, 35'000ull, 80'000ull, 400'000ull, 1'000'000ull}) {
    for (std::uint64_t seed : {1ull, 9ull}) {
      const Mesh mesh = generatePlant({target, seed});
      expectCountNear(mesh, target);
    }
  }
}

// The corridors documented in plant_generator.h: nothing but the ground and
// road markings (z <= 0.03) may reach into them for 0.05 <= z <= 12, and
// above them only bridges, with 12.5 <= z <= 14 and the coordinate along the
// road c in 14 < |c| < 48 or 72 < |c| < 93.
TEST(PlantGenerator, RoadCorridorsAreClear) {
  struct Band {
    int axis;  // 0: the band limits x, 1: it limits y
    double lo, hi;
  };
  const Band bands[] = {{1, -7.0, 7.0},    {0, -7.0, 7.0},  {1, 55.0, 65.0},
                        {1, -65.0, -55.0}, {0, 55.0, 65.0}, {0, -65.0, -55.0}};
  const PlantOptions cases[] = {{20'000, 1}, {20'000, 2}, {400'000, 1}, {2'000'000, 2}};
  for (const PlantOptions& options : cases) {
    const Mesh mesh = generatePlant(options);
    auto inBridgeZone = [](double lo, double hi) {
      const double zones[4][2] = {{-93.0, -72.0}, {-48.0, -14.0}, {14.0, 48.0}, {72.0, 93.0}};
      for (const auto& z : zones) {
        if (lo >= z[0] && hi <= z[1]) return true;
      }
      return false;
    };
    std::size_t blocked = 0, misplaced_bridges = 0;
    for (std::size_t t = 0; t < mesh.indices.size(); t += 3) {
      Box3 box;
      for (int k = 0; k < 3; ++k) box.extend(mesh.positions[mesh.indices[t + k]]);
      if (box.max.z <= 0.03) continue;
      for (const Band& band : bands) {
        if (!(box.max[band.axis] > band.lo && box.min[band.axis] < band.hi)) continue;
        if (box.min.z < 12.0) {
          ++blocked;
        } else {
          const int along = 1 - band.axis;
          if (box.min.z < 12.5 || box.max.z > 14.0 || !inBridgeZone(box.min[along], box.max[along])) {
            ++misplaced_bridges;
          }
        }
      }
    }
    EXPECT_EQ(blocked, 0u) << "target " << options.target_triangles << " seed " << options.seed;
    EXPECT_EQ(misplaced_bridges, 0u) << "target " << options.target_triangles << " seed " << options.seed;
  }
}

}  // namespace
}  // namespace tessera
