// Sampled surface distances against references of their own: the nearest
// triangle by brute force over every triangle, and distances known in closed
// form between squares.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <glm/geometric.hpp>

#include "common/surface_distance.h"

namespace tessera {
namespace {

// The distance from p to triangle abc by brute force: the nearest of its
// face (when p projects inside) and its three edges.
double bruteTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const auto segment = [&](const glm::dvec3& u, const glm::dvec3& v) {
    const glm::dvec3 d = v - u;
    const double t = glm::dot(d, d) > 0.0 ? std::clamp(glm::dot(p - u, d) / glm::dot(d, d), 0.0, 1.0) : 0.0;
    return glm::length(p - (u + t * d));
  };
  double best = std::min({segment(a, b), segment(b, c), segment(c, a)});
  const glm::dvec3 n = glm::cross(b - a, c - a);
  if (glm::dot(n, n) > 0.0) {
    const glm::dvec3 q = p - glm::dot(p - a, n) / glm::dot(n, n) * n;  // p projected on the plane
    const bool inside = glm::dot(glm::cross(b - a, q - a), n) >= 0.0 && glm::dot(glm::cross(c - b, q - b), n) >= 0.0 &&
                        glm::dot(glm::cross(a - c, q - c), n) >= 0.0;
    if (inside) best = std::min(best, glm::length(p - q));
  }
  return best;
}

double bruteDistance(const glm::dvec3& p, const TriangleCorners& t) {
  double best = 1e300;
  for (std::size_t i = 0; i < t.size(); i += 3) best = std::min(best, bruteTriangle(p, t[i], t[i + 1], t[i + 2]));
  return best;
}

// Triangles of mixed sizes (a few large, many small, some needles and
// copies of one) in a flat box 100 x 60 x 4 m far from the origin.
TriangleCorners mixedSoup(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const glm::dvec3 origin(5.0e5, -2.0e5, 300.0);
  TriangleCorners t;
  for (int i = 0; i < 600; ++i) {
    const glm::dvec3 c = origin + glm::dvec3(100.0 * u(rng), 60.0 * u(rng), 4.0 * u(rng));
    const double size = i < 10 ? 30.0 : i < 40 ? 0.01 : 1.0;
    for (int k = 0; k < 3; ++k) t.push_back(c + size * glm::dvec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5));
    if (i % 50 == 0) {  // a needle
      t[t.size() - 1] = t[t.size() - 2] + glm::dvec3(1e-7, 0.0, 0.0);
    }
  }
  for (int copy = 0; copy < 200; ++copy) t.insert(t.end(), t.begin(), t.begin() + 3);
  return t;
}

TEST(SurfaceDistance, GridDistanceIsTheNearestTriangleByBruteForce) {
  std::mt19937_64 rng(5);
  const TriangleCorners soup = mixedSoup(rng);
  const TriangleGrid grid(soup);
  std::uniform_real_distribution<double> u(-0.5, 1.5);  // inside the box and well outside it
  const glm::dvec3 origin(5.0e5, -2.0e5, 300.0);
  for (int i = 0; i < 3000; ++i) {
    const glm::dvec3 p = origin + glm::dvec3(100.0 * u(rng), 60.0 * u(rng), i % 3 == 0 ? 400.0 * u(rng) : 4.0 * u(rng));
    const double expected = bruteDistance(p, soup);
    ASSERT_NEAR(grid.distance(p), expected, 1e-9 * std::max(1.0, expected)) << "point " << i;
    // With `enough`, an upper bound no larger than enough when some triangle
    // is that near, the exact distance when none is.
    const double enough = 0.5 * expected + (i % 2) * 2.0 * expected;
    const double d = grid.distance(p, enough);
    if (expected <= enough) {
      EXPECT_LE(d, enough + 1e-9);
      EXPECT_GE(d, expected - 1e-9);
    } else {
      EXPECT_NEAR(d, expected, 1e-9 * std::max(1.0, expected));
    }
  }
  // Far outside the grid (its cell clamped, not overflowed).
  for (const glm::dvec3& far : {origin + glm::dvec3(1e15, -3e14, 0.0), origin - glm::dvec3(0.0, 0.0, 1e18)}) {
    const double expected = bruteDistance(far, soup);
    EXPECT_NEAR(grid.distance(far), expected, 1e-9 * expected);
  }
  EXPECT_GT(TriangleGrid(TriangleCorners{}).distance(origin), 1e299);
}

TEST(SurfaceDistance, LargestDistanceSkipsOnlyPointsThatCannotRaiseIt) {
  std::mt19937_64 rng(8);
  const TriangleCorners soup = mixedSoup(rng);
  const TriangleGrid grid(soup);
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    TriangleCorners other = mixedSoup(rng);
    std::vector<glm::dvec3> points = samplePoints(other, SampleCounts{true, 500, 500}, seed);
    double expected = 0.0;
    for (const glm::dvec3& p : points) expected = std::max(expected, bruteDistance(p, soup));
    EXPECT_NEAR(largestDistance(points, grid), expected, 1e-9 * expected);
  }
}

TEST(SurfaceDistance, SamplesLieOnTheSurfaceAndRepeatForASeed) {
  std::mt19937_64 rng(9);
  const TriangleCorners soup = mixedSoup(rng);
  const std::vector<glm::dvec3> a = samplePoints(soup, SampleCounts{true, 300, 200}, 42);
  EXPECT_EQ(a.size(), soup.size() + 500);
  for (const glm::dvec3& p : a) ASSERT_LT(bruteDistance(p, soup), 1e-6);
  EXPECT_EQ(a, samplePoints(soup, SampleCounts{true, 300, 200}, 42));
  EXPECT_NE(a, samplePoints(soup, SampleCounts{true, 300, 200}, 43));
}

// Squares in closed form: two parallel unit squares h apart are h apart
// both ways; a square and its lower-left quarter, in one plane, are 0 apart
// one way and half the diagonal (from the far corner) the other.
TEST(SurfaceDistance, SquaresAtKnownHausdorffDistances) {
  const auto square = [](double x0, double y0, double side, double z) {
    const glm::dvec3 a(x0, y0, z), b(x0 + side, y0, z), c(x0 + side, y0 + side, z), d(x0, y0 + side, z);
    return TriangleCorners{a, b, c, a, c, d};
  };
  const TriangleCorners bottom = square(0.0, 0.0, 1.0, 0.0), top = square(0.0, 0.0, 1.0, 0.25),
                        quarter = square(0.0, 0.0, 0.5, 0.0);
  const SampleCounts counts{true, 2000, 2000};
  EXPECT_NEAR(largestDistance(samplePoints(top, counts, 1), TriangleGrid(bottom)), 0.25, 1e-12);
  EXPECT_NEAR(largestDistance(samplePoints(bottom, counts, 2), TriangleGrid(top)), 0.25, 1e-12);
  EXPECT_NEAR(largestDistance(samplePoints(quarter, counts, 3), TriangleGrid(bottom)), 0.0, 1e-12);
  EXPECT_NEAR(largestDistance(samplePoints(bottom, counts, 4), TriangleGrid(quarter)), std::sqrt(0.5), 1e-12);
}

}  // namespace
}  // namespace tessera
