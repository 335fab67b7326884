// Point sources: the PLY point-cloud reader (values, attributes, refusals
// that name the file and the reason) and the built-in point generators
// (exact counts, independent of the batch size, where the points lie).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "input/plant_generator.h"
#include "input/point_generators.h"
#include "input/point_source.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::errorOf;
using test::put;
using test::TempDir;

PointBatch readAll(PointSource& source, std::size_t batch) {
  PointBatch all, part;
  while (source.next(part, batch)) {
    EXPECT_LE(part.size(), batch);
    all.positions.insert(all.positions.end(), part.positions.begin(), part.positions.end());
    all.normals.insert(all.normals.end(), part.normals.begin(), part.normals.end());
    all.colors.insert(all.colors.end(), part.colors.begin(), part.colors.end());
    all.scalars.insert(all.scalars.end(), part.scalars.begin(), part.scalars.end());
    all.radii.insert(all.radii.end(), part.radii.begin(), part.radii.end());
  }
  return all;
}

// Three points: x y z (float), nx ny nz (float), red green blue (uchar),
// intensity (ushort), radius (double); the second has a NaN x.
std::string binaryCloud(bool big_endian) {
  std::string s = std::string("ply\nformat ") + (big_endian ? "binary_big_endian" : "binary_little_endian") +
                  " 1.0\ncomment written by hand\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty ushort intensity\n"
                  "property double radius\nend_header\n";
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float xs[3] = {1.5f, nan, -2.0f};
  for (int i = 0; i < 3; ++i) {
    put<float>(s, xs[i], big_endian);
    put<float>(s, 10.0f + i, big_endian);
    put<float>(s, 100.0f, big_endian);
    put<float>(s, 0.0f, big_endian);
    put<float>(s, 0.0f, big_endian);
    put<float>(s, i == 2 ? 0.0f : 2.0f, big_endian);  // the third's normal is zero: unusable
    put<std::uint8_t>(s, static_cast<std::uint8_t>(10 * i), big_endian);
    put<std::uint8_t>(s, 200, big_endian);
    put<std::uint8_t>(s, 7, big_endian);
    put<std::uint16_t>(s, static_cast<std::uint16_t>(1000 + i), big_endian);
    put<double>(s, i == 2 ? -1.0 : 0.25, big_endian);  // the third's radius is negative
  }
  return s;
}

TEST(PlyPoints, ReadsEveryAttributeOfABinaryCloudInBothByteOrders) {
  TempDir dir;
  for (bool big : {false, true}) {
    const std::string path = dir.write(big ? "big.ply" : "little.ply", binaryCloud(big));
    EXPECT_TRUE(isPointCloudPly(path));
    auto source = openPlyPointSource(path);
    EXPECT_TRUE(source->hasNormals());
    EXPECT_TRUE(source->hasColors());
    EXPECT_TRUE(source->hasRadii());
    EXPECT_EQ(source->scalarName(), "intensity");
    EXPECT_EQ(source->expectedPoints(), 3u);
    const PointBatch all = readAll(*source, 1);
    ASSERT_EQ(all.size(), 2u);  // the NaN one dropped
    EXPECT_EQ(all.positions[0], glm::dvec3(1.5, 10.0, 100.0));
    EXPECT_EQ(all.positions[1], glm::dvec3(-2.0, 12.0, 100.0));
    EXPECT_EQ(all.normals[0], glm::vec3(0.0f, 0.0f, 1.0f));  // made unit
    EXPECT_EQ(all.normals[1], glm::vec3(0.0f));              // zero stays zero: none usable
    EXPECT_EQ(all.colors[1].r, 20);
    EXPECT_EQ(all.colors[1].g, 200);
    EXPECT_EQ(all.scalars[0], 1000.0f);
    EXPECT_EQ(all.scalars[1], 1002.0f);
    EXPECT_EQ(all.radii[0], 0.25f);
    EXPECT_EQ(all.radii[1], 0.0f);  // negative: the default radius
    EXPECT_EQ(source->report().points, 2u);
    EXPECT_EQ(source->report().non_finite_dropped, 1u);
    EXPECT_EQ(source->report().bad_radius, 1u);
    EXPECT_NE(source->description().find("PLY, points"), std::string::npos);
  }
}

TEST(PlyPoints, AnAsciiCloudWithANamedScalarAndNothingElse) {
  TempDir dir;
  const std::string path = dir.write("a.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
                                     "property double z\nproperty float mass\nproperty float intensity\nend_header\n"
                                     "1 2 3 0.5 9\n4 5 6 0.25 8\n");
  auto usual = openPlyPointSource(path);
  EXPECT_EQ(usual->scalarName(), "intensity");
  EXPECT_FALSE(usual->hasNormals() || usual->hasColors() || usual->hasRadii());
  auto named = openPlyPointSource(path, "mass");
  const PointBatch all = readAll(*named, 100);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all.positions[1], glm::dvec3(4, 5, 6));
  EXPECT_EQ(all.scalars, (std::vector<float>{0.5f, 0.25f}));
  EXPECT_TRUE(all.normals.empty() && all.colors.empty() && all.radii.empty());
  const std::string missing = errorOf([&] { openPlyPointSource(path, "temperature"); });
  EXPECT_NE(missing.find("a.ply: line 3: the vertex element has no free numeric property 'temperature'"),
            std::string::npos)
      << missing;
  EXPECT_NE(missing.find("mass, intensity"), std::string::npos) << missing;
}

TEST(PlyPoints, MalformedCloudsAreRefusedNamingTheFileAndTheReason) {
  TempDir dir;
  const std::string mesh = dir.write("mesh.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                     "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                     "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_FALSE(isPointCloudPly(mesh));
  EXPECT_NE(errorOf([&] { openPlyPointSource(mesh); }).find("mesh.ply: has faces: it is a mesh"), std::string::npos);

  std::string cloud = binaryCloud(false);
  const std::string truncated = dir.write("cut.ply", cloud.substr(0, cloud.size() - 5));
  const std::string cut = errorOf([&] {
    auto s = openPlyPointSource(truncated);
    readAll(*s, 10);
  });
  EXPECT_NE(cut.find("cut.ply: byte "), std::string::npos) << cut;
  EXPECT_NE(cut.find("vertex 2 of 3"), std::string::npos) << cut;

  const std::string empty = dir.write("none.ply",
                                      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                                      "property float z\nend_header\n");
  EXPECT_NE(errorOf([&] { openPlyPointSource(empty); }).find("none.ply: the vertex element has no records"),
            std::string::npos);
  const std::string nan = dir.write("nan.ply",
                                    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                                    "property float z\nend_header\nnan 0 0\n0 inf 0\n");
  const std::string all_nan = errorOf([&] {
    auto s = openPlyPointSource(nan);
    readAll(*s, 10);
  });
  EXPECT_NE(all_nan.find("no point with finite coordinates (2 dropped)"), std::string::npos) << all_nan;
  const std::string no_z = dir.write("noz.ply",
                                     "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                     "end_header\n0 0\n");
  EXPECT_NE(errorOf([&] { openPlyPointSource(no_z); }).find("noz.ply: line 3: element 'vertex' has no property z"),
            std::string::npos);
}

TEST(PointGenerators, CountsAreExactAndBatchesChangeNothing) {
  for (const char* kind : {"clustered", "scanned"}) {
    const std::string spec = std::string("points:") + kind + ":20000:3";
    auto a = openPointGenerator(spec);
    auto b = openPointGenerator(spec);
    const PointBatch one = readAll(*a, 7);
    const PointBatch other = readAll(*b, 100000);
    ASSERT_EQ(one.size(), 20000u) << kind;
    EXPECT_EQ(one.positions, other.positions) << kind;
    EXPECT_EQ(one.radii, other.radii) << kind;
    EXPECT_EQ(one.scalars, other.scalars) << kind;
    EXPECT_EQ(a->report().points, 20000u);
    auto reseeded = openPointGenerator(std::string("points:") + kind + ":20000:4");
    EXPECT_NE(readAll(*reseeded, 5000).positions, one.positions) << kind;
  }
  EXPECT_EQ(openPointGenerator("plant:100"), nullptr);
  for (const char* bad :
       {"points:clustered", "points:clustered:0", "points:grid:10", "points:scanned:10:x", "points:scanned:10:1:2"}) {
    EXPECT_NE(errorOf([&] { openPointGenerator(bad); }).find("expected points:clustered:POINTS[:SEED]"),
              std::string::npos)
        << bad;
  }
}

TEST(PointGenerators, ClusteredPointsSpanAWideDensityRangeWithSmallerRadiiWhereDenser) {
  auto source = openPointGenerator("points:clustered:200000:1");
  EXPECT_FALSE(source->surfaceSamples());
  const PointBatch all = readAll(*source, 65536);
  ASSERT_EQ(all.size(), 200000u);
  float lo = 1e30f, hi = -1e30f;
  std::size_t inside = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    lo = std::min(lo, all.scalars[i]);
    hi = std::max(hi, all.scalars[i]);
    const glm::dvec3& p = all.positions[i];
    inside += p.x >= 0 && p.y >= 0 && p.z >= 0 && p.x <= kClusteredBoxSide && p.y <= kClusteredBoxSide &&
              p.z <= kClusteredBoxSide;
    ASSERT_GT(all.radii[i], 0.0f);
  }
  EXPECT_GT(hi - lo, 6.0f) << "log10 densities from " << lo << " to " << hi;
  EXPECT_GT(inside, all.size() * 99 / 100);
  // Radii follow density: the densest tenth has smaller radii than the sparsest.
  std::vector<std::size_t> order(all.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return all.scalars[a] < all.scalars[b]; });
  EXPECT_GT(all.radii[order.front()], 10.0f * all.radii[order.back()]);
}

TEST(PointGenerators, ScannedPointsLieOnThePlantsSurfacesWithItsNormalsAndColours) {
  auto source = openPointGenerator("points:scanned:50000:1");
  EXPECT_TRUE(source->surfaceSamples());
  EXPECT_TRUE(source->hasNormals() && source->hasColors() && !source->hasRadii());
  const PointBatch all = readAll(*source, 4096);
  ASSERT_EQ(all.size(), 50000u);
  const Box3 site = plantSiteBounds();
  std::size_t ground = 0;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const glm::dvec3& p = all.positions[i];
    ASSERT_TRUE(p.x >= site.min.x - 1e-9 && p.x <= site.max.x + 1e-9 && p.z >= site.min.z - 1e-9 &&
                p.z <= site.max.z + 1e-9)
        << i;
    EXPECT_NEAR(glm::length(all.normals[i]), 1.0f, 1e-5f);
    ground += std::abs(p.z) < 1e-9 && all.normals[i].z > 0.999f;
  }
  // The ground is 200 m x 200 m of the plant's surface; a scan by area puts a
  // share of the points there, neither none nor all.
  EXPECT_GT(ground, all.size() / 20);
  EXPECT_LT(ground, all.size() * 9 / 10);
}

}  // namespace
}  // namespace tessera
