// cells.tsc (octree_cells.h): stored bytes pin the layout, a round trip,
// every truncation and a flipped byte are refused, and cells that do not nest
// are refused with the node named.
#include <cstdio>

#include <gtest/gtest.h>

#include "dataset/octree_cells.h"

namespace tessera::dataset {
namespace {

std::string hexOf(const std::uint8_t* p, std::size_t n) {
  std::string s;
  char buf[4];
  for (std::size_t i = 0; i < n; ++i) std::snprintf(buf, sizeof buf, "%02x", p[i]), s += buf;
  return s;
}

// A root with two children, as decodeOctreeCells sees the hierarchy: only
// the node count and the parents matter.
Hierarchy threeNodes() {
  Hierarchy h;
  h.nodes.resize(3);
  h.nodes[0].child_count = 2;
  h.nodes[0].first_child = 1;
  h.nodes[1].parent = 0;
  h.nodes[2].parent = 0;
  return h;
}

OctreeCells threeCells() {
  OctreeCells c;
  c.parameters.max_triangles_per_leaf = 1000;
  c.parameters.max_cell_depth = 20;
  c.parameters.lod_meshopt = true;
  c.parameters.visibility = false;
  c.parameters.compress = true;
  c.parameters.normal_bits = 8;
  c.cells = {{{0, 0, 0}, 8.0, 0}, {{0, 0, 0}, 4.0, 1}, {{4, 4, 4}, 2.0, 2}};
  return c;
}

TEST(OctreeCells, StoredBytesPinTheLayout) {
  const std::vector<std::uint8_t> bytes = encodeOctreeCells(threeCells());
  ASSERT_EQ(bytes.size(), 32u + 3 * 40u + 12u);
  // "TSDC", version 1, flags 5 (lod meshopt | zstd), 3 cells, 1000 triangles
  // per leaf (0x3e8), depth cap 20, 8 normal bits, 14 zero bytes.
  EXPECT_EQ(hexOf(bytes.data(), 32),
            "54534443"
            "0100"
            "0500"
            "03000000"
            "e8030000"
            "14"
            "08"
            "0000000000000000000000000000");
  // Third cell: min (4, 4, 4), size 2 as f64, depth 2, 7 zero bytes.
  EXPECT_EQ(hexOf(bytes.data() + 32 + 80, 40),
            "0000000000001040"
            "0000000000001040"
            "0000000000001040"
            "0000000000000040"
            "02"
            "00000000000000");
  EXPECT_EQ(hexOf(bytes.data() + bytes.size() - 4, 4), "54534445");  // "TSDE"
}

TEST(OctreeCells, RoundTrip) {
  const std::vector<std::uint8_t> bytes = encodeOctreeCells(threeCells());
  OctreeCells out;
  std::string error;
  ASSERT_TRUE(decodeOctreeCells(bytes.data(), bytes.size(), "c.tsc", threeNodes(), out, error)) << error;
  EXPECT_EQ(out.parameters.max_triangles_per_leaf, 1000u);
  EXPECT_EQ(out.parameters.max_cell_depth, 20);
  EXPECT_TRUE(out.parameters.lod_meshopt);
  EXPECT_FALSE(out.parameters.visibility);
  ASSERT_EQ(out.cells.size(), 3u);
  EXPECT_EQ(out.cells[2].min, glm::dvec3(4, 4, 4));
  EXPECT_EQ(out.cells[2].size_m, 2.0);
  EXPECT_EQ(out.cells[2].cell_depth, 2);
}

TEST(OctreeCells, TruncationsAndFlippedBytesAreRefused) {
  const std::vector<std::uint8_t> bytes = encodeOctreeCells(threeCells());
  OctreeCells out;
  std::string error;
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    EXPECT_FALSE(decodeOctreeCells(bytes.data(), n, "c.tsc", threeNodes(), out, error)) << n;
    EXPECT_EQ(error.rfind("c.tsc: byte ", 0), 0u) << error;
  }
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::vector<std::uint8_t> bad = bytes;
    bad[i] ^= 0x10;
    EXPECT_FALSE(decodeOctreeCells(bad.data(), bad.size(), "c.tsc", threeNodes(), out, error)) << i;
  }
  Hierarchy two = threeNodes();
  two.nodes.pop_back();
  two.nodes[0].child_count = 1;
  EXPECT_FALSE(decodeOctreeCells(bytes.data(), bytes.size(), "c.tsc", two, out, error));
  EXPECT_NE(error.find("belongs to another dataset"), std::string::npos) << error;
}

TEST(OctreeCells, CellsOutsideTheirParentAreRefused) {
  OctreeCells c = threeCells();
  c.cells[2].min = {7, 7, 7};  // reaches 9 > 8
  const std::vector<std::uint8_t> bytes = encodeOctreeCells(c);
  OctreeCells out;
  std::string error;
  EXPECT_FALSE(decodeOctreeCells(bytes.data(), bytes.size(), "c.tsc", threeNodes(), out, error));
  EXPECT_NE(error.find("cell of node 2"), std::string::npos) << error;
  c = threeCells();
  c.cells[1].size_m = -4;
  const std::vector<std::uint8_t> negative = encodeOctreeCells(c);
  EXPECT_FALSE(decodeOctreeCells(negative.data(), negative.size(), "c.tsc", threeNodes(), out, error));
  EXPECT_NE(error.find("positive size"), std::string::npos) << error;
}

TEST(OctreeCells, ADepthCapAbove200AndARootCubeReachingInfinityAreRefused) {
  OctreeCells c = threeCells();
  c.parameters.max_cell_depth = 201;
  std::vector<std::uint8_t> bytes = encodeOctreeCells(c);
  OctreeCells out;
  std::string error;
  EXPECT_FALSE(decodeOctreeCells(bytes.data(), bytes.size(), "c.tsc", threeNodes(), out, error));
  EXPECT_EQ(error.rfind("c.tsc: byte 16: max cell depth 201 above 200", 0), 0u) << error;
  c.parameters.max_cell_depth = 200;
  bytes = encodeOctreeCells(c);
  EXPECT_TRUE(decodeOctreeCells(bytes.data(), bytes.size(), "c.tsc", threeNodes(), out, error)) << error;

  // The root has no parent to hold it; each axis's far corner must be finite.
  for (int axis = 0; axis < 3; ++axis) {
    c = threeCells();
    c.cells[0].min[axis] = 1.7e308;
    c.cells[0].size_m = 1.7e308;
    bytes = encodeOctreeCells(c);
    EXPECT_FALSE(decodeOctreeCells(bytes.data(), bytes.size(), "c.tsc", threeNodes(), out, error)) << axis;
    EXPECT_NE(error.find("cell of node 0: not a finite cube"), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace tessera::dataset
