// Vertex clustering levels (vertex_clustering.h): sizes, error bounds, and
// whole builds with --lod cluster that the reader accepts and that do not
// depend on the thread count.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include <glm/geometric.hpp>

#include "builder/dataset_builder.h"
#include "builder/lod_simplifier.h"
#include "builder/mesh_triangle_source.h"
#include "builder/vertex_clustering.h"
#include "dataset/dataset_reader.h"
#include "input/plant_generator.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;

Mesh weldedPlant(std::uint64_t triangles) {
  PlantOptions po;
  po.target_triangles = triangles;
  po.seed = 5;
  Mesh m = generatePlant(po);
  weldVertices(m);
  return m;
}

TEST(VertexClustering, AGridFinerThanTheMeshKeepsEveryTriangle) {
  const Mesh m = weldedPlant(5000);
  const Box3 box = bounds(m);
  Mesh out;
  std::vector<float> err;
  // The finest grid the keys allow: 2^-21 of the largest extent.
  const float e = clusterOnce(m, std::vector<float>(m.positions.size(), 0.f), box, 1e-12, out, err);
  const glm::dvec3 ext = box.size();
  EXPECT_EQ(out.triangleCount(), m.triangleCount());
  EXPECT_LE(e, std::sqrt(3.0) * std::max({ext.x, ext.y, ext.z}) / 2097151.0);
  EXPECT_EQ(out.normals.size(), out.positions.size());
}

TEST(VertexClustering, OneStepMovesNoVertexFurtherThanACellDiagonal) {
  const Mesh m = weldedPlant(20000);
  const Box3 box = bounds(m);
  const double cell_m = glm::length(box.size()) / 40.0;
  Mesh out;
  std::vector<float> err;
  const float e = clusterOnce(m, std::vector<float>(m.positions.size(), 0.f), box, cell_m, out, err);
  EXPECT_GT(e, 0.f);
  EXPECT_LE(e, std::sqrt(3.0) * cell_m * (1 + 1e-6));
  EXPECT_LT(out.triangleCount(), m.triangleCount());
  EXPECT_GT(out.triangleCount(), 0u);
  for (std::size_t t = 0; t < out.triangleCount(); ++t) {  // no degenerate triangle survives
    EXPECT_NE(out.indices[3 * t], out.indices[3 * t + 1]);
    EXPECT_NE(out.indices[3 * t + 1], out.indices[3 * t + 2]);
    EXPECT_NE(out.indices[3 * t], out.indices[3 * t + 2]);
  }
}

TEST(VertexClustering, ChainLevelsShrinkByAboutAQuarterWithErrorsThatNeverDecrease) {
  std::vector<LodLevel> levels(1);
  levels[0].mesh = weldedPlant(30000);
  const Box3 box = bounds(levels[0].mesh);
  LodChainOptions o;
  buildClusterChain(levels, std::vector<float>(levels[0].mesh.positions.size(), 0.f), box, o);
  ASSERT_GE(levels.size(), 3u);
  for (std::size_t l = 1; l < levels.size(); ++l) {
    const double kept =
        static_cast<double>(levels[l].mesh.triangleCount()) / static_cast<double>(levels[l - 1].mesh.triangleCount());
    EXPECT_LE(kept, 0.5) << "level " << l;
    EXPECT_GE(kept, 0.08) << "level " << l;
    EXPECT_GE(levels[l].error_m, levels[l - 1].error_m) << "level " << l;
  }
  EXPECT_GT(levels[1].error_m, 0.f);
}

TEST(VertexClustering, GatheredChildrenErrorsBoundTheParentsFromBelow) {
  std::vector<LodLevel> a(1), b(1);
  a[0].mesh = weldedPlant(8000);
  a[0].error_m = 0.5f;
  b[0].mesh = weldedPlant(4000);
  b[0].error_m = 0.25f;
  Box3 box = bounds(a[0].mesh);
  box.extend(bounds(b[0].mesh));
  const std::vector<LodLevel> levels = clusterGathered({&a[0], &b[0]}, box, 3000, LodChainOptions{});
  ASSERT_FALSE(levels.empty());
  EXPECT_LE(levels[0].mesh.triangleCount(), 4500u);
  EXPECT_GE(levels[0].error_m, 0.5f);
}

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(VertexClustering, ClusterBuildsAreValidAndTheSameForOneAndThreeThreads) {
  const fs::path dir = fs::temp_directory_path() / ("tessera_cluster_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  PlantOptions po;
  po.target_triangles = 60000;
  po.seed = 3;
  const Mesh mesh = generatePlant(po);
  std::string error;
  for (int threads : {1, 3}) {
    MeshTriangleSource source(mesh, "small plant");
    BuildOptions o;
    o.output_dir = (dir / ("t" + std::to_string(threads) + ".tess")).string();
    o.max_triangles_per_leaf = 1500;
    o.memory_bytes = 512u << 20;
    o.threads = threads;
    o.lod = LodMethod::kCluster;
    BuildSummary s;
    ASSERT_TRUE(buildDataset(source, o, s, error)) << error;
    EXPECT_EQ(s.triangles_finest, mesh.triangleCount());
    EXPECT_GT(s.triangles_stored, s.triangles_finest);
    dataset::DatasetReader reader;
    ASSERT_TRUE(reader.open(o.output_dir, error)) << error;  // boxes, monotonic errors, checksums
    const dataset::NodeRecord& root = reader.hierarchy().nodes[0];
    ASSERT_GT(root.child_count, 0u);
    ASSERT_GE(root.level_count, 2u);
    EXPECT_LE(root.levels[0].triangle_count, o.max_triangles_per_leaf * 3 / 2);
    EXPECT_GE(root.levels[0].triangle_count, o.max_triangles_per_leaf / 4);
  }
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir / "t1.tess")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), dir / "t1.tess");
    EXPECT_EQ(readFile(e.path()), readFile(dir / "t3.tess" / rel)) << rel;
    ++files;
  }
  EXPECT_GE(files, 3u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tessera::builder
