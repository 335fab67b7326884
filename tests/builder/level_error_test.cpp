// The errors a build stores against the deviations of its levels measured
// from the dataset alone (dataset/level_deviation.h, ten times the builder's
// samples and every vertex), on every level of small datasets: the plant
// (many small parts, which levels drop) and the Stanford bunny (a closed
// smooth surface, from ../shared when present). The simplifier's own errors,
// what the builder stored before it measured, fail the same check.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "builder/dataset_builder.h"
#include "builder/level_errors.h"
#include "builder/lod_simplifier.h"
#include "builder/mesh_triangle_source.h"
#include "common/surface_distance.h"
#include "dataset/level_deviation.h"
#include "input/mesh_reader.h"
#include "input/plant_generator.h"
#include "tests/common/test_dir.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;

// A stored error may be under the denser measurement by this factor at most:
// both are sampled maxima, the builder's from about a tenth of the points,
// and a maximum found in a sliver of a smooth surface converges slowly with
// the samples (the bunny's leaves: up to 1.94; the plant's levels: 1.33).
// The simplifier's own errors are 2 to 10 times under on the plant.
constexpr double kSamplingSlack = 2.0;

struct TempDir : test::TestDir {
  TempDir() : test::TestDir("tessera_level_error_test") {}
};

BuildOptions options(const fs::path& out, std::uint64_t leaf_triangles) {
  BuildOptions o;
  o.output_dir = out.string();
  o.max_triangles_per_leaf = leaf_triangles;
  o.memory_bytes = 512u << 20;
  o.threads = 2;
  return o;
}

// Builds `mesh`, measures every level, and checks each stored error against
// what was measured. Returns the levels measured.
std::size_t expectStoredErrorsBoundDeviations(const Mesh& mesh, const std::string& name, std::uint64_t leaf_triangles) {
  TempDir dir;
  MeshTriangleSource source(mesh, name);
  BuildSummary summary;
  std::string error;
  const fs::path out = dir.path / "d.tess";
  EXPECT_TRUE(buildDataset(source, options(out, leaf_triangles), summary, error)) << error;
  dataset::DatasetReader reader;
  EXPECT_TRUE(reader.open(out.string(), error)) << error;
  std::size_t levels = 0, inner = 0;
  double worst = 0.0;
  std::uint64_t skipped = 0;
  const auto each = [&](const dataset::LevelDeviation& d) {
    ++levels;
    inner += d.leaf ? 0 : 1;
    worst = std::max(worst, d.measured() / std::max(d.stored_m, 1e-9));
    EXPECT_GE(kSamplingSlack * d.stored_m, d.measured())
        << name << " node " << d.node << " (depth " << d.depth << (d.leaf ? ", leaf" : ", inner") << ") level "
        << d.level << ": stored " << d.stored_m << " m, measured away " << d.away_m << " m, missing " << d.missing_m
        << " m";
  };
  EXPECT_TRUE(dataset::measureLevelDeviations(reader, dataset::DeviationSampling{}, each, skipped, error)) << error;
  EXPECT_EQ(skipped, 0u);
  EXPECT_GT(inner, 0u) << name << ": no inner levels measured";
  std::printf("%s: %zu levels (%zu inner), measured deviation at most %.2f times the stored error\n", name.c_str(),
              levels, inner, worst);
  return levels;
}

TEST(LevelErrors, StoredErrorsBoundTheDeviationOfEveryLevelOfAPlant) {
  PlantOptions po;
  po.target_triangles = 100000;
  po.seed = 4;
  EXPECT_GT(expectStoredErrorsBoundDeviations(generatePlant(po), "plant 100k", 4000), 20u);
}

TEST(LevelErrors, StoredErrorsBoundTheDeviationOfEveryLevelOfTheBunny) {
  const fs::path bunny = fs::path(TESSERA_MODELS_DIR) / "stanford-bunny.obj";
  if (!fs::exists(bunny)) GTEST_SKIP() << "no " << bunny << " (../shared/data/models is absent): bunny check skipped";
  Mesh mesh = readMesh(bunny.string());
  ASSERT_GT(mesh.triangleCount(), 0u);
  EXPECT_GT(expectStoredErrorsBoundDeviations(mesh, "bunny", 4000), 10u);
}

// The negative control: a leaf's chain with the simplifier's errors (what
// the builder stored before) fails the check where the plant's levels drop
// parts; the measured errors of the same chain pass it.
TEST(LevelErrors, TheSimplifiersOwnErrorsMissTheDroppedParts) {
  PlantOptions po;
  po.target_triangles = 60000;
  po.seed = 4;
  std::vector<LodLevel> levels(1);
  levels[0].mesh = generatePlant(po);
  weldVertices(levels[0].mesh);
  buildLodChain(levels, edgeCollapseChain(), bounds(levels[0].mesh));
  ASSERT_GE(levels.size(), 2u);
  std::vector<float> simplifier;
  for (const LodLevel& l : levels) simplifier.push_back(l.error_m);
  measureLevelErrors(levels, 1, {&levels[0].mesh}, 0.f, 7);

  TriangleCorners fine;
  for (const std::uint32_t i : levels[0].mesh.indices) fine.push_back(levels[0].mesh.positions[i]);
  const TriangleGrid fine_grid(fine);
  std::size_t simplifier_under = 0;
  for (std::size_t l = 1; l < levels.size(); ++l) {
    TriangleCorners level;
    for (const std::uint32_t i : levels[l].mesh.indices) level.push_back(levels[l].mesh.positions[i]);
    const TriangleGrid level_grid(level);
    const SampleCounts dense{true, 4000, 4000};
    const double measured = std::max(largestDistance(samplePoints(level, dense, 100 + l), fine_grid),
                                     largestDistance(samplePoints(fine, dense, 200 + l), level_grid));
    EXPECT_GE(kSamplingSlack * levels[l].error_m, measured) << "level " << l << " (measured error)";
    simplifier_under += kSamplingSlack * simplifier[l] < measured;
    std::printf("level %zu: %zu triangles, simplifier %.3f m, stored %.3f m, dense %.3f m\n", l,
                levels[l].mesh.triangleCount(), simplifier[l], levels[l].error_m, measured);
  }
  EXPECT_GT(simplifier_under, 0u) << "the simplifier's errors passed: the check cannot tell them apart";
}

}  // namespace
}  // namespace tessera::builder
