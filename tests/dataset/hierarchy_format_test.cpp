// Pins the hierarchy file format with stored bytes, and checks the sample
// directions and the encoder/decoder round trip of a hand-made hierarchy.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "dataset/dataset_format.h"

namespace tessera::dataset {
namespace {

std::string hexOf(const std::uint8_t* p, std::size_t n) {
  std::string s;
  char buf[4];
  for (std::size_t i = 0; i < n; ++i) std::snprintf(buf, sizeof buf, "%02x", p[i]), s += buf;
  return s;
}

// The smallest valid hierarchy: one empty root of box [-1, 2] x [0, 1] x [0, 3], no packs.
Hierarchy tinyHierarchy() {
  Hierarchy h;
  h.flags = kHasNormals;
  h.bounds = Box3{{-1, 0, 0}, {2, 1, 3}};
  NodeRecord root;
  root.box = h.bounds;
  root.origin = root.box.center();
  root.visibility[0] = 0xab;
  h.nodes.push_back(root);
  return h;
}

TEST(HierarchyFormat, StoredBytesPinTheHeaderAndRecordLayout) {
  const std::vector<std::uint8_t> bytes = encodeHierarchy(tinyHierarchy());
  ASSERT_EQ(bytes.size(), 80u + 408u + 12u);
  // Header: "TSDH", version 1, flags 0x0001, 1 node, 0 packs, record size 408
  // (0x198), reserved 0, bounds min (-1, 0, 0) and max (2, 1, 3) as f64, 0 triangles.
  EXPECT_EQ(hexOf(bytes.data(), 80),
            "54534448"
            "0100"
            "0100"
            "01000000"
            "00000000"
            "98010000"
            "00000000"
            "000000000000f0bf"
            "0000000000000000"
            "0000000000000000"
            "0000000000000040"
            "000000000000f03f"
            "0000000000000840"
            "0000000000000000");
  // Node record: box, origin (0.5, 0.5, 1.5), parent 0xffffffff, first child
  // 0, counts 0, cone axis (0, 0, 1), cone cos -1, visibility[0] = 0xab.
  EXPECT_EQ(hexOf(bytes.data() + 80, 120),
            "000000000000f0bf"
            "0000000000000000"
            "0000000000000000"
            "0000000000000040"
            "000000000000f03f"
            "0000000000000840"
            "000000000000e03f"
            "000000000000e03f"
            "000000000000f83f"
            "ffffffff"
            "00000000"
            "00"
            "00"
            "00"
            "00"
            "00000000"
            "00000000"
            "0000803f"
            "000080bf"
            "ab00000000000000000000000000000000000000");
  // Unused level slots are zero.
  for (std::size_t i = 200; i < 488; ++i) ASSERT_EQ(bytes[i], 0) << "byte " << i;
  // Trailer: XXH64 of bytes 0..487, then "TSDE".
  EXPECT_EQ(hexOf(bytes.data() + 488, 12),
            "466617072c267404"
            "54534445");
}

TEST(HierarchyFormat, RoundTripOfAHandMadeHierarchy) {
  Hierarchy h = tinyHierarchy();
  h.flags = kHasNormals | kHasColors;
  h.pack_bytes = {64 + 100 + 28};
  h.nodes[0].child_count = 2;
  h.nodes[0].first_child = 1;
  h.nodes[0].level_count = 1;
  h.nodes[0].levels[0] = {7, 9, 0, 64, 100, 0.25f, 0x0123456789abcdefull};
  for (int c = 0; c < 2; ++c) {
    NodeRecord child;
    child.box = Box3{{-1.0 + 1.5 * c, 0, 0}, {0.5 + 1.5 * c, 1, 3}};
    child.origin = child.box.center();
    child.parent = 0;
    child.depth = 1;
    child.cone_axis = {1, 0, 0};
    child.cone_cos = 0.75f;
    child.level_count = 2;
    child.levels[0] = {5, 6, 0, 164, 28, 0.0f, 42};
    child.levels[1] = {1, 3, 0, 164, 28, 0.125f, 43};
    for (std::size_t k = 0; k < kVisibilitySamples; ++k) child.visibility[k] = static_cast<std::uint8_t>(k * 12 + c);
    h.nodes.push_back(child);
  }
  h.total_triangles = 10;
  const std::vector<std::uint8_t> bytes = encodeHierarchy(h);
  Hierarchy back;
  std::string error;
  ASSERT_TRUE(decodeHierarchy(bytes.data(), bytes.size(), "h.tsh", back, error)) << error;
  EXPECT_EQ(encodeHierarchy(back), bytes);
  EXPECT_EQ(back.nodes.size(), 3u);
  EXPECT_EQ(back.nodes[2].visibility[19], 19 * 12 + 1);
  EXPECT_EQ(back.nodes[0].levels[0].checksum, 0x0123456789abcdefull);
  EXPECT_EQ(back.nodes[1].levels[1].error_m, 0.125f);
  EXPECT_EQ(back.source, "h.tsh");
}

TEST(HierarchyFormat, SampleDirectionsAreTheUnitDodecahedronVertices) {
  const auto& d = sampleDirections();
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  EXPECT_NEAR(d[0].x, -1.0 / std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(d[7].z, 1.0 / std::sqrt(3.0), 1e-6);
  EXPECT_NEAR(d[8].z, -phi / std::sqrt(3.0), 1e-6);
  for (std::size_t i = 0; i < d.size(); ++i) {
    EXPECT_NEAR(glm::length(d[i]), 1.0f, 1e-6f);
    // Each vertex of a dodecahedron has exactly 3 nearest neighbours, at
    // angle acos(sqrt(5)/3) = 41.8 degrees.
    int neighbours = 0;
    for (std::size_t j = 0; j < d.size(); ++j) {
      if (i != j && std::abs(glm::dot(d[i], d[j]) - std::sqrt(5.0f) / 3.0f) < 1e-5f) ++neighbours;
      if (i != j) {
        EXPECT_LT(glm::dot(d[i], d[j]), std::sqrt(5.0f) / 3.0f + 1e-5f);
      }
    }
    EXPECT_EQ(neighbours, 3) << "direction " << i;
    EXPECT_EQ(nearestSampleDirection(d[i] * 3.0f), i);
  }
}

}  // namespace
}  // namespace tessera::dataset
