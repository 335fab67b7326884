// Generator sources: the isosurface meets its triangle target within 5%, is
// deterministic and independent of the batch size, keeps its working memory
// bounded by its grid and its work per triangle bounded whatever the target,
// and lies in its box; the plant source streams exactly generatePlant()'s
// triangles. Also prints throughput (not asserted).
#include <chrono>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "input/isosurface_generator.h"
#include "input/plant_generator.h"
#include "input/sources.h"
#include "source_testing.h"

namespace tessera {
namespace {

using test::drain;

TEST(IsosurfaceSource, MeetsTheTargetWithinFivePercent) {
  for (std::uint64_t target : {20'000ull, 200'000ull}) {
    IsosurfaceOptions options;
    options.target_triangles = target;
    const IsosurfacePlan plan = planIsosurface(options);
    auto source = isosurfaceSource(options);
    const auto start = std::chrono::steady_clock::now();
    const test::Drained d = drain(*source, 10'000);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double ratio = static_cast<double>(d.triangles.size()) / static_cast<double>(target);
    std::printf("isosurface target %llu: %zu triangles (%+.2f%%), grid %d^3, %.2f M triangles/s\n",
                static_cast<unsigned long long>(target), d.triangles.size(), 100.0 * (ratio - 1.0), plan.cells,
                static_cast<double>(d.triangles.size()) / s * 1e-6);
    EXPECT_NEAR(ratio, 1.0, 0.05) << target;
    EXPECT_TRUE(plan.exact);
    EXPECT_EQ(source->report().triangles + source->report().degenerate_dropped, plan.triangles);
    EXPECT_EQ(source->progressDone(), source->progressTotal());
    EXPECT_LE(d.largest_batch, 10'000u);
    ASSERT_EQ(d.normals.size(), 3 * d.triangles.size());
    EXPECT_TRUE(d.colors.empty());
    const Box3 box = isosurfaceBounds();
    bool inside = true, unit = true, facing = true;
    for (std::size_t t = 0; t < d.triangles.size(); ++t) {
      const test::Corners& c = d.triangles[t];
      glm::dvec3 p[3];
      for (int k = 0; k < 3; ++k) {
        p[k] = {c[3 * k], c[3 * k + 1], c[3 * k + 2]};
        inside = inside && glm::length(p[k]) < 46.0 && p[k].x > box.min.x && p[k].x < box.max.x;
        unit = unit && std::fabs(glm::length(d.normals[3 * t + k]) - 1.0f) < 1e-5f;
      }
      const glm::dvec3 n = glm::cross(p[1] - p[0], p[2] - p[0]);
      const glm::dvec3 m =
          glm::dvec3(d.normals[3 * t]) + glm::dvec3(d.normals[3 * t + 1]) + glm::dvec3(d.normals[3 * t + 2]);
      facing = facing && glm::dot(n, m) >= 0.0;
    }
    EXPECT_TRUE(inside);
    EXPECT_TRUE(unit);
    EXPECT_TRUE(facing);
  }
}

TEST(IsosurfaceSource, SampledPlansMeetTheTargetToo) {
  // Beyond 127^3 cells the plan counts a sample of the grid's rows.
  IsosurfaceOptions options;
  options.target_triangles = 2'000'000;
  const IsosurfacePlan plan = planIsosurface(options);
  EXPECT_FALSE(plan.exact);
  auto source = isosurfaceSource(options);
  TriangleBatch batch;
  std::uint64_t triangles = 0;
  while (source->next(batch, 65536)) triangles += batch.triangleCount();
  const double total = static_cast<double>(triangles + source->report().degenerate_dropped);
  std::printf("isosurface target 2000000: %llu triangles, grid %d^3, period %.3f m, plan %llu\n",
              static_cast<unsigned long long>(triangles), plan.cells, plan.period_m,
              static_cast<unsigned long long>(plan.triangles));
  EXPECT_NEAR(total / static_cast<double>(plan.triangles), 1.0, 0.015);
  EXPECT_NEAR(static_cast<double>(triangles) / 2e6, 1.0, 0.03);
}

TEST(IsosurfaceSource, WorkPerTriangleDoesNotGrowWithTheTarget) {
  // Field values ((cells + 1)^3) per triangle: a surface of fixed period on a
  // finer grid would need cells^3 / cells^2 more of them (40 at 100 M).
  for (std::uint64_t target : {20'000ull, 1'000'000ull, 100'000'000ull}) {
    IsosurfaceOptions options;
    options.target_triangles = target;
    const IsosurfacePlan plan = planIsosurface(options);
    const double n1 = plan.cells + 1.0;
    const double per_triangle = n1 * n1 * n1 / static_cast<double>(plan.triangles);
    std::printf("isosurface target %llu: grid %d^3, period %.3f m = %.1f cells, %.2f field values per triangle\n",
                static_cast<unsigned long long>(target), plan.cells, plan.period_m, plan.period_m * plan.cells / 100.0,
                per_triangle);
    EXPECT_GT(per_triangle, 1.0) << target;
    EXPECT_LT(per_triangle, 2.5) << target;
  }
}

TEST(IsosurfaceSource, IsClosed) {
  // Every edge of a closed, crack-free surface is shared by exactly two triangles.
  IsosurfaceOptions options;
  options.target_triangles = 100'000;
  const test::Drained d = drain(*isosurfaceSource(options), 4096);
  std::map<std::array<double, 6>, int> edges;
  for (const test::Corners& c : d.triangles) {
    for (int k = 0; k < 3; ++k) {
      std::array<double, 3> a{c[3 * k], c[3 * k + 1], c[3 * k + 2]};
      const int l = (k + 1) % 3;
      std::array<double, 3> b{c[3 * l], c[3 * l + 1], c[3 * l + 2]};
      if (b < a) std::swap(a, b);
      ++edges[{a[0], a[1], a[2], b[0], b[1], b[2]}];
    }
  }
  std::size_t open = 0;
  for (const auto& [edge, count] : edges) open += count != 2;
  EXPECT_EQ(open, 0u);
}

TEST(IsosurfaceSource, IsDeterministicAndIndependentOfBatchSize) {
  IsosurfaceOptions options;
  options.target_triangles = 20'000;
  const std::uint64_t h1 = test::hashOf(drain(*isosurfaceSource(options), 1));
  const std::uint64_t h7 = test::hashOf(drain(*isosurfaceSource(options), 7));
  const std::uint64_t hbig = test::hashOf(drain(*isosurfaceSource(options), 100'000));
  EXPECT_EQ(h1, h7);
  EXPECT_EQ(h1, hbig);
  std::printf("isosurface 20000 seed 1: hash 0x%016llx\n", static_cast<unsigned long long>(h1));
  options.seed = 2;
  EXPECT_NE(test::hashOf(drain(*isosurfaceSource(options), 1000)), h1);
}

TEST(IsosurfaceSource, WorkingMemoryIsBoundedByTheGrid) {
  // The plan for 100 M triangles is computed from small grids; its working
  // memory is two slices and one row, not the surface.
  IsosurfaceOptions options;
  options.target_triangles = 100'000'000;
  const IsosurfacePlan plan = planIsosurface(options);
  std::printf("isosurface 100M: grid %d^3, about %llu triangles, %.1f MB working memory\n", plan.cells,
              static_cast<unsigned long long>(plan.triangles), static_cast<double>(plan.working_bytes) / 1e6);
  EXPECT_NEAR(static_cast<double>(plan.triangles) / 1e8, 1.0, 0.05);
  EXPECT_LT(plan.working_bytes, std::uint64_t{32} << 20);
  const std::uint64_t slice = static_cast<std::uint64_t>(plan.cells + 1) * (plan.cells + 1) * 8;
  EXPECT_LT(plan.working_bytes, 3 * slice * 20 / 8);
}

}  // namespace
}  // namespace tessera

namespace tessera {
namespace {

TEST(PlantSource, StreamsExactlyGeneratePlantsTriangles) {
  for (std::uint64_t target : {20'000ull, 200'000ull}) {
    PlantOptions options;
    options.target_triangles = target;
    const Mesh mesh = generatePlant(options);
    auto source = plantSource(options);
    EXPECT_EQ(source->progressTotal(), mesh.triangleCount());
    const test::Drained d = drain(*source, 7);
    // Same triangles in the same order, with the same normals and colours.
    ASSERT_EQ(d.triangles, test::triangles(mesh));
    for (std::size_t k = 0; k < mesh.indices.size(); k += 97) {
      EXPECT_EQ(d.normals[k], mesh.normals[mesh.indices[k]]);
      EXPECT_EQ(d.colors[k].r, mesh.colors[mesh.indices[k]].r);
    }
    EXPECT_NEAR(static_cast<double>(d.triangles.size()) / static_cast<double>(target), 1.0, 0.05);
    EXPECT_EQ(source->progressDone(), source->progressTotal());
    EXPECT_LE(d.largest_batch, 7u);
  }
}

TEST(PlantSource, IsDeterministicAndIndependentOfBatchSize) {
  PlantOptions options;
  options.target_triangles = 20'000;
  const std::uint64_t h1 = test::hashOf(drain(*plantSource(options), 1));
  EXPECT_EQ(test::hashOf(drain(*plantSource(options), 100'000)), h1);
  std::printf("plant source 20000 seed 1: hash 0x%016llx\n", static_cast<unsigned long long>(h1));
}

}  // namespace
}  // namespace tessera
