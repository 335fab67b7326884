// PCA-split clustering and representatives (points/pca_clusters.h) against
// values worked out by hand from seed 003's equations, and the properties
// the hierarchy relies on: flux kept, every point within its
// representative's extent, splits along the principal axis, coincident
// points left as one cluster and counted.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "points/pca_clusters.h"

namespace tessera::points {
namespace {

PointSet points(const std::vector<glm::dvec3>& positions, const std::vector<float>& radii) {
  PointSet s;
  s.positions = positions;
  s.radii = radii;
  s.weights.assign(positions.size(), 1.0f);
  s.extents.assign(positions.size(), 0.0f);
  return s;
}

// A deterministic cloud: two elongated blobs and some scatter.
PointSet cloud(std::size_t n) {
  PointSet s;
  std::uint64_t state = 12345;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const double t = uniform();
    const glm::dvec3 base = i % 3 == 0 ? glm::dvec3(100, 0, 0) : glm::dvec3(-50, 20, 5);
    s.positions.push_back(1.0e6 + base + glm::dvec3(40 * t, 3 * uniform(), 2 * uniform()));
    s.radii.push_back(static_cast<float>(0.1 + uniform()));
    s.weights.push_back(static_cast<float>(0.5 + uniform()));
    s.extents.push_back(static_cast<float>(0.2 * uniform()));
    s.colors.push_back({static_cast<std::uint8_t>(i % 256), 100, static_cast<std::uint8_t>(255 - i % 256), 255});
    s.scalars.push_back(static_cast<float>(t));
  }
  return s;
}

TEST(Representative, TwoPointsGiveTheValuesOfEquationsOneAndTwo) {
  const PointSet in = points({{0, 0, 0}, {3, 0, 0}}, {1.0f, 2.0f});
  const std::uint32_t both[] = {0, 1};
  PointSet scattered, surface;
  appendRepresentative(in, both, 2, RadiusRule::kScattered, scattered);
  appendRepresentative(in, both, 2, RadiusRule::kSurface, surface);
  // X = (1 * 0 + 2 * 3) / 3 = 2.
  EXPECT_DOUBLE_EQ(scattered.positions[0].x, 2.0);
  // s = s_m + 0.5 sqrt(s_1 |x_1 - X| / (2 - 1)) = 2 + 0.5 sqrt(2).
  EXPECT_FLOAT_EQ(scattered.radii[0], static_cast<float>(2.0 + 0.5 * std::sqrt(2.0)));
  // w = (1^2 + 2^2) / s^2: the flux 5 kept.
  EXPECT_FLOAT_EQ(scattered.weights[0] * scattered.radii[0] * scattered.radii[0], 5.0f);
  // The farther point is 2 m away.
  EXPECT_FLOAT_EQ(scattered.extents[0], 2.0f);
  // Surface: the discs' area, sqrt(5), and the weight stays 1.
  EXPECT_FLOAT_EQ(surface.radii[0], static_cast<float>(std::sqrt(5.0)));
  EXPECT_FLOAT_EQ(surface.weights[0], 1.0f);
  // One point is its own representative.
  PointSet one;
  appendRepresentative(in, both + 1, 1, RadiusRule::kScattered, one);
  EXPECT_EQ(one.positions[0], glm::dvec3(3, 0, 0));
  EXPECT_EQ(one.radii[0], 2.0f);
  EXPECT_EQ(one.weights[0], 1.0f);
  EXPECT_EQ(one.extents[0], 0.0f);
}

TEST(Representative, ColoursScalarsAndNormalsAreFluxWeightedMeans) {
  PointSet in = points({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {1.0f, 1.0f, 2.0f});
  in.weights = {1.0f, 3.0f, 0.0f};  // fluxes 1, 3 and 0
  in.colors = {{255, 0, 0, 255}, {0, 0, 255, 255}, {0, 255, 0, 255}};
  in.scalars = {10.0f, 2.0f, 1000.0f};
  in.normals = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::uint32_t all[] = {0, 1, 2};
  PointSet out;
  appendRepresentative(in, all, 3, RadiusRule::kSurface, out);
  EXPECT_EQ(out.colors[0].r, 64);  // 255 * 1/4 = 63.75
  EXPECT_EQ(out.colors[0].g, 0);
  EXPECT_EQ(out.colors[0].b, 191);        // 255 * 3/4 = 191.25
  EXPECT_FLOAT_EQ(out.scalars[0], 4.0f);  // (10 + 3 * 2) / 4
  const glm::vec3 n = out.normals[0];
  EXPECT_NEAR(n.x, 1.0 / std::sqrt(10.0), 1e-6);
  EXPECT_NEAR(n.y, 3.0 / std::sqrt(10.0), 1e-6);
  EXPECT_EQ(n.z, 0.0f);
  // Without flux (no weight at all): plain means.
  in.weights = {0.0f, 0.0f, 0.0f};
  PointSet dark;
  appendRepresentative(in, all, 3, RadiusRule::kSurface, dark);
  EXPECT_EQ(dark.weights[0], 0.0f);
  EXPECT_EQ(dark.colors[0].g, 85);  // 255 / 3
  EXPECT_FLOAT_EQ(dark.scalars[0], 1012.0f / 3.0f);
}

TEST(Clusters, FluxIsKeptAndEveryPointIsWithinItsRepresentativesExtent) {
  const PointSet in = cloud(20000);
  for (RadiusRule rule : {RadiusRule::kScattered, RadiusRule::kSurface}) {
    for (std::size_t target : {1u, 7u, 500u, 5000u}) {
      ClusterStats stats;
      std::vector<std::uint32_t> cluster_of;
      const PointSet out = clusterPoints(in, target, rule, &stats, &cluster_of);
      ASSERT_EQ(out.size(), target);
      EXPECT_EQ(stats.clusters, target);
      EXPECT_EQ(stats.splits, target - 1);
      EXPECT_EQ(stats.unsplittable, 0u);
      double flux_in = 0.0, flux_out = 0.0;
      for (std::size_t i = 0; i < in.size(); ++i) flux_in += double(in.radii[i]) * in.radii[i] * in.weights[i];
      for (std::size_t j = 0; j < out.size(); ++j) flux_out += double(out.radii[j]) * out.radii[j] * out.weights[j];
      EXPECT_NEAR(flux_out / flux_in, 1.0, 1e-6) << target;
      std::vector<std::size_t> members(out.size(), 0);
      for (std::size_t i = 0; i < in.size(); ++i) {
        const std::uint32_t j = cluster_of[i];
        ++members[j];
        const double distance = glm::length(in.positions[i] - out.positions[j]) + in.extents[i];
        ASSERT_LE(distance, out.extents[j] * (1 + 1e-6)) << "point " << i << " cluster " << j;
        ASSERT_GE(out.radii[j], in.radii[i]) << "a representative is at least as large as its largest point";
      }
      for (std::size_t m : members) EXPECT_GT(m, 0u);
    }
  }
}

TEST(Clusters, StartingFromRunsKeepsEveryClusterInsideOneRun) {
  const PointSet in = cloud(10000);
  ClusterStats stats;
  std::vector<std::uint32_t> cluster_of;
  const PointSet out = clusterPoints(in, 2500, RadiusRule::kScattered, &stats, &cluster_of, 64);
  ASSERT_EQ(out.size(), 2500u);
  EXPECT_EQ(stats.splits, 2500u - (10000u + 63) / 64);
  std::vector<std::uint32_t> run_of(out.size(), 0xffffffffu);
  for (std::size_t i = 0; i < in.size(); ++i) {
    const std::uint32_t run = static_cast<std::uint32_t>(i / 64);
    if (run_of[cluster_of[i]] == 0xffffffffu) run_of[cluster_of[i]] = run;
    ASSERT_EQ(run_of[cluster_of[i]], run) << "point " << i;
    ASSERT_LE(glm::length(in.positions[i] - out.positions[cluster_of[i]]) + in.extents[i],
              out.extents[cluster_of[i]] * (1 + 1e-6));
  }
  // More runs than the target: the runs are not used.
  EXPECT_EQ(clusterPoints(in, 100, RadiusRule::kScattered, &stats, nullptr, 64).size(), 100u);
  EXPECT_EQ(stats.splits, 99u);
}

TEST(Clusters, ASplitFollowsThePrincipalAxis) {
  // Two groups along (1, 2, 3), each spread a little across it.
  const glm::dvec3 axis = glm::normalize(glm::dvec3(1, 2, 3));
  std::vector<glm::dvec3> positions;
  for (int i = 0; i < 200; ++i) {
    const double along = (i < 100 ? -10.0 : 10.0) + 0.01 * (i % 10);
    positions.push_back(axis * along + glm::dvec3(0.1 * ((i * 7) % 5), -0.1 * ((i * 3) % 4), 0.0));
  }
  const PointSet in = points(positions, std::vector<float>(200, 0.5f));
  std::vector<std::uint32_t> cluster_of;
  const PointSet out = clusterPoints(in, 2, RadiusRule::kScattered, nullptr, &cluster_of);
  ASSERT_EQ(out.size(), 2u);
  for (int i = 1; i < 200; ++i) EXPECT_EQ(cluster_of[i] == cluster_of[0], i < 100) << i;
  double a[9] = {1, 0, 0, 0, 5, 0, 0, 0, 2};
  const glm::dvec3 y = principalAxis(a);
  EXPECT_NEAR(std::abs(y.y), 1.0, 1e-12);
  const double zero[9] = {};
  EXPECT_EQ(principalAxis(zero), glm::dvec3(1, 0, 0));
}

TEST(Clusters, AMillionCoincidentPointsStayOneClusterAndAreCounted) {
  PointSet in =
      points(std::vector<glm::dvec3>(1000000, glm::dvec3(5.0e6, -3.0, 1.0)), std::vector<float>(1000000, 0.01f));
  in.positions.push_back({5.0e6 + 1.0, -3.0, 1.0});  // one apart
  in.radii.push_back(0.01f);
  in.weights.push_back(1.0f);
  in.extents.push_back(0.0f);
  ClusterStats stats;
  const PointSet out = clusterPoints(in, 1000, RadiusRule::kSurface, &stats);
  EXPECT_EQ(out.size(), 2u);
  EXPECT_EQ(stats.unsplittable, 1u);
  const float big = std::max(out.radii[0], out.radii[1]);
  EXPECT_NEAR(big * big, 1.0e6 * 0.01 * 0.01, 1e-3);  // the discs' area
  EXPECT_EQ(std::min(out.radii[0], out.radii[1]), 0.01f);
}

}  // namespace
}  // namespace tessera::points
