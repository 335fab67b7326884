// Reader dispatch by extension, the report summary, and the real models in
// ../shared/data/models (skipped when that directory is absent; the
// environment variable TESSERA_MODELS_DIR names another). These tests parse
// the models; tests/integration/test_mesh_normals.py (CTest ooc_mesh_normals)
// builds each of them into a dataset and draws it out of core and in memory
// with the same camera, and compares the images.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "input/mesh_reader.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::errorOf;
using test::TempDir;

TEST(MeshReader, DispatchesByExtensionIgnoringCase) {
  TempDir dir;
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  EXPECT_EQ(readMesh(dir.write("a.OBJ", obj)).triangleCount(), 1u);
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(readMesh(dir.write("b.Ply", ply)).triangleCount(), 1u);
}

TEST(MeshReader, UnknownExtensionListsTheValidOnes) {
  TempDir dir;
  const std::string path = dir.write("model.3ds", "solid x\n");
  std::string msg = errorOf([&] { readMesh(path); });
  EXPECT_NE(msg.find(path), std::string::npos) << msg;
  EXPECT_NE(msg.find("'.3ds'"), std::string::npos) << msg;
  EXPECT_NE(msg.find(".obj, .ply, .stl"), std::string::npos) << msg;
  msg = errorOf([&] { readMesh(dir.write("dir.d/noext", "")); });
  EXPECT_NE(msg.find("(none)"), std::string::npos) << msg;
}

TEST(MeshReader, SummaryNamesEveryCount) {
  ReadReport r;
  r.triangles = 10;
  EXPECT_EQ(r.summary(), "10 triangles kept, none dropped");
  r.polygons_split = 2;
  r.degenerate_dropped = 1;
  r.bad_index_dropped = 3;
  r.non_finite_dropped = 4;
  EXPECT_EQ(r.summary(),
            "10 triangles kept, 2 polygons fan-triangulated, 8 dropped (1 degenerate, 3 with an index "
            "out of range, 4 touching a NaN/inf vertex)");
}

// ---- Real models ------------------------------------------------------------

// TESSERA_MODELS_DIR from the environment, else ../shared/data/models
// beside the checkout (a worktree elsewhere has none there).
std::string modelsDir() {
  const char* dir = std::getenv("TESSERA_MODELS_DIR");
  return dir != nullptr && *dir != '\0' ? dir : TESSERA_MODELS_DIR;
}

std::string modelPath(const char* name) { return modelsDir() + "/" + name; }

#define SKIP_WITHOUT_MODELS()                                                \
  do {                                                                       \
    if (!std::filesystem::is_directory(modelsDir())) {                       \
      GTEST_SKIP() << modelsDir() << " not found: real-model tests skipped"; \
    }                                                                        \
  } while (0)

void expectSane(const Mesh& mesh) {
  for (std::uint32_t v : mesh.indices) ASSERT_LT(v, mesh.vertexCount());
  const Box3 box = bounds(mesh);
  EXPECT_FALSE(box.empty());
  for (int a = 0; a < 3; ++a) {
    EXPECT_TRUE(std::isfinite(box.min[a]) && std::isfinite(box.max[a]));
  }
}

TEST(RealModels, StanfordBunny) {
  SKIP_WITHOUT_MODELS();
  ReadReport report;
  const Mesh mesh = readMesh(modelPath("stanford-bunny.obj"), &report);
  std::printf("stanford-bunny.obj: %zu triangles, %zu vertices; %s\n", mesh.triangleCount(), mesh.vertexCount(),
              report.summary().c_str());
  // The common zippered bunny (bun_zipper): 35947 vertices, 69451 faces, of
  // which 1113 vertices no face uses; the reader drops those.
  EXPECT_EQ(mesh.triangleCount(), 69451u);
  EXPECT_EQ(mesh.vertexCount(), 34834u);
  expectSane(mesh);
  const Box3 box = bounds(mesh);
  EXPECT_NEAR(box.size().y, 0.154, 0.01);  // about 15 cm tall, Y up
}

TEST(RealModels, Spot) {
  SKIP_WITHOUT_MODELS();
  ReadReport report;
  const Mesh mesh = readMesh(modelPath("spot.obj"), &report);
  std::printf("spot.obj: %zu triangles, %zu vertices; %s\n", mesh.triangleCount(), mesh.vertexCount(),
              report.summary().c_str());
  // Keenan Crane's cow, triangulated: 5856 faces with texture corners (i/t).
  EXPECT_EQ(mesh.triangleCount(), 5856u);
  EXPECT_EQ(mesh.vertexCount(), 2930u);
  EXPECT_EQ(report.polygons_split, 0u);
  expectSane(mesh);
}

TEST(RealModels, Fandisk) {
  SKIP_WITHOUT_MODELS();
  ReadReport report;
  const Mesh mesh = readMesh(modelPath("fandisk.obj"), &report);
  std::printf("fandisk.obj: %zu triangles, %zu vertices; %s\n", mesh.triangleCount(), mesh.vertexCount(),
              report.summary().c_str());
  EXPECT_EQ(mesh.triangleCount(), 12946u);
  EXPECT_EQ(mesh.vertexCount(), 6475u);
  expectSane(mesh);
}

}  // namespace
}  // namespace tessera
