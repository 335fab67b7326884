// The partition's fine cells: FineCellGrid gives exactly fineCellOf's index
// (the splits' bisection) for random centroids, for centroids on the
// bisection's centres and one step either side of them, outside the region,
// on flat regions and far from the origin.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "builder/fine_cells.h"

namespace tessera::builder {
namespace {

Box3 box(const glm::dvec3& lo, const glm::dvec3& hi) {
  Box3 b;
  b.min = lo;
  b.max = hi;
  return b;
}

// Every centre the bisection computes on axis `a`, and its neighbours.
std::vector<double> edges(double lo, double hi, int levels) {
  std::vector<double> out;
  if (levels == 0) return out;
  const double mid = (lo + hi) * 0.5;
  out = edges(lo, mid, levels - 1);
  for (double v : {std::nextafter(mid, -INFINITY), mid, std::nextafter(mid, INFINITY)}) out.push_back(v);
  const std::vector<double> upper = edges(mid, hi, levels - 1);
  out.insert(out.end(), upper.begin(), upper.end());
  return out;
}

TEST(FineCells, TheGridGivesTheBisectionsCell) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const std::vector<Box3> regions = {
      box({0, 0, 0}, {1, 1, 1}),
      box({-3.7, 12.25, -0.001}, {9.1, 25.05, 12.849}),
      box({1e7 + 0.1, -2e7, 5e6}, {1e7 + 1234.5, -2e7 + 1234.4, 5e6 + 1234.4}),  // far from the origin
      box({2, 2, 2}, {2, 3, 5}),                                                 // flat along x
      box({-1e-9, -1e-9, -1e-9}, {1e-9, 1e-9, 1e-9}),
  };
  long checked = 0;
  for (const Box3& r : regions) {
    for (int levels = 1; levels <= 5; ++levels) {
      const FineCellGrid grid(r, levels);
      const auto expectSame = [&](const glm::dvec3& c) {
        ASSERT_EQ(grid.cellOf(c), fineCellOf(c, r, levels))
            << "levels " << levels << " at " << c.x << "," << c.y << "," << c.z;
        ++checked;
      };
      const glm::dvec3 size = r.max - r.min;
      for (int i = 0; i < 2000; ++i) {
        // Mostly inside, some a little outside the region.
        const glm::dvec3 t(unit(rng) * 1.2 - 0.1, unit(rng) * 1.2 - 0.1, unit(rng) * 1.2 - 0.1);
        expectSame(r.min + t * size);
      }
      std::array<std::vector<double>, 3> on;
      for (int a = 0; a < 3; ++a) on[a] = edges(r.min[a], r.max[a], levels);
      for (std::size_t i = 0; i < on[0].size(); ++i) {
        for (std::size_t j = 0; j < on[1].size(); j += 3) {
          expectSame({on[0][i], on[1][j], on[2][(i + j) % on[2].size()]});
        }
      }
      expectSame(r.min);
      expectSame(r.max);
    }
  }
  EXPECT_GT(checked, 50000);
}

}  // namespace
}  // namespace tessera::builder
