// The edge-collapse chains keep a node's cuts and nothing else: the vertices
// where a neighbouring cell's triangles meet the node stay at every level,
// while an open end inside the cell simplifies like the rest of the surface.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>
#include <vector>

#include "builder/lod_simplifier.h"

namespace tessera::builder {
namespace {

constexpr int kRings = 101;  // x = 0, 0.1, ..., 10
// Around a radius of 0.5. The straight tube collapses along x for free; then
// only its ends are left to simplify, and the cut's end may not.
constexpr int kSegments = 128;

// An open tube along x: rings of kSegments vertices, two triangles between
// neighbours of adjacent rings; only the triangles whose centroid has
// x < `cut_x` (the part of the tube a cell ending at cut_x holds).
Mesh tubeUpTo(double cut_x) {
  Mesh m;
  for (int i = 0; i < kRings; ++i) {
    for (int k = 0; k < kSegments; ++k) {
      const double a = 2.0 * M_PI * k / kSegments;
      m.positions.push_back({0.1 * i, 0.5 * std::cos(a), 0.5 * std::sin(a)});
    }
  }
  const auto at = [](int i, int k) { return static_cast<std::uint32_t>(i * kSegments + k % kSegments); };
  for (int i = 0; i + 1 < kRings; ++i) {
    if (0.1 * (i + 0.5) >= cut_x) continue;
    for (int k = 0; k < kSegments; ++k) {
      m.indices.insert(m.indices.end(), {at(i, k), at(i + 1, k), at(i + 1, k + 1)});
      m.indices.insert(m.indices.end(), {at(i, k), at(i + 1, k + 1), at(i, k + 1)});
    }
  }
  compactVertices(m);
  return m;
}

using Position = std::tuple<double, double, double>;

std::set<Position> positions(const Mesh& m) {
  std::set<Position> out;
  for (const glm::dvec3& p : m.positions) out.insert({p.x, p.y, p.z});
  return out;
}

// How many vertices of the ring at x (of the finest) a level still has.
int ringVerticesKept(const Mesh& finest, const Mesh& level, double x) {
  const std::set<Position> kept = positions(level);
  int n = 0;
  for (const glm::dvec3& p : finest.positions) n += p.x == x && kept.count({p.x, p.y, p.z});
  return n;
}

TEST(LodChain, ACutStaysAtEveryLevelAndAnOpenEndInsideTheCellSimplifies) {
  std::vector<LodLevel> levels(1);
  levels[0].mesh = tubeUpTo(5.0);  // rings 0 to 50: the cut is the ring at x = 5
  Box3 cell;
  cell.min = glm::dvec3(-20.0);
  cell.max = glm::dvec3(5.0, 20.0, 20.0);
  buildLodChain(levels, edgeCollapseChain(), cell);
  ASSERT_GE(levels.size(), 3u) << "the tube should simplify several times";
  for (std::size_t l = 1; l < levels.size(); ++l) {
    EXPECT_EQ(ringVerticesKept(levels[0].mesh, levels[l].mesh, 5.0), kSegments) << "level " << l;
  }
  // The open end at x = 0 lies 5 m inside the cell, where no neighbour's
  // triangle can reach: its ring coarsens (every open border locked, as
  // meshopt_SimplifyLockBorder does, kept all of it).
  EXPECT_LT(ringVerticesKept(levels[0].mesh, levels.back().mesh, 0.0), kSegments);
}

TEST(LodChain, AnOpenEndOnTheCellsBorderStaysToo) {
  // The control: the same tube in a cell that ends just past its open end at
  // x = 0, so a neighbour may share that ring as well.
  std::vector<LodLevel> levels(1);
  levels[0].mesh = tubeUpTo(5.0);
  Box3 cell;
  cell.min = glm::dvec3(-0.05, -20.0, -20.0);
  cell.max = glm::dvec3(5.0, 20.0, 20.0);
  buildLodChain(levels, edgeCollapseChain(), cell);
  ASSERT_GE(levels.size(), 2u);
  for (std::size_t l = 1; l < levels.size(); ++l) {
    EXPECT_EQ(ringVerticesKept(levels[0].mesh, levels[l].mesh, 0.0), kSegments) << "level " << l;
    EXPECT_EQ(ringVerticesKept(levels[0].mesh, levels[l].mesh, 5.0), kSegments) << "level " << l;
  }
}

}  // namespace
}  // namespace tessera::builder
