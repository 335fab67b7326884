// The scene command line (--mesh, --triangles, --seed) and loadScene's
// choice between a mesh file and the plant, with its description line.
#include <string>

#include <gtest/gtest.h>
#include <CLI/CLI.hpp>

#include "input/mesh_reader.h"
#include "input/scene_source.h"
#include "test_files.h"

namespace tessera {
namespace {

using test::TempDir;

TEST(SceneSource, DefaultsAndParsing) {
  {
    CLI::App app;
    SceneSource source;
    addSceneOptions(app, source);
    const char* argv[] = {"prog"};
    app.parse(1, argv);
    EXPECT_TRUE(source.mesh_path.empty());
    EXPECT_EQ(source.triangles, 2'000'000u);
    EXPECT_EQ(source.seed, 1u);
    EXPECT_NE(app.help().find("mesh file (.obj, .ply, .stl) to draw instead of the built-in plant"), std::string::npos);
  }
  CLI::App app;
  SceneSource source;
  addSceneOptions(app, source);
  const char* argv[] = {"prog", "--mesh", "bunny.ply", "--triangles", "50000", "--seed", "7"};
  app.parse(7, argv);
  EXPECT_EQ(source.mesh_path, "bunny.ply");
  EXPECT_EQ(source.triangles, 50'000u);
  EXPECT_EQ(source.seed, 7u);

  CLI::App bad;
  SceneSource other;
  addSceneOptions(bad, other);
  const char* zero[] = {"prog", "--triangles", "0"};
  EXPECT_THROW(bad.parse(3, zero), CLI::ValidationError);
}

TEST(SceneSource, PlantWithDescription) {
  SceneSource source;
  source.triangles = 20'000;
  source.seed = 3;
  std::string description;
  const Mesh mesh = loadScene(source, &description);
  EXPECT_TRUE(mesh.hasNormals());
  EXPECT_EQ(description, "plant seed 3: " + std::to_string(mesh.triangleCount()) + " triangles, " +
                             std::to_string(mesh.vertexCount()) + " vertices");
}

TEST(SceneSource, MeshFileGetsNormals) {
  TempDir dir;
  SceneSource source;
  source.mesh_path = dir.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n");
  std::string description;
  const Mesh mesh = loadScene(source, &description);
  ASSERT_TRUE(mesh.hasNormals());
  EXPECT_EQ(mesh.normals[0], glm::vec3(0, 0, 1));
  EXPECT_NE(description.find(source.mesh_path), std::string::npos) << description;
  EXPECT_NE(description.find("2 triangles, 4 vertices"), std::string::npos) << description;
}

TEST(SceneSource, BadMeshFileThrowsInputError) {
  SceneSource source;
  source.mesh_path = "/nonexistent/file.ply";
  EXPECT_THROW(loadScene(source), InputError);
}

}  // namespace
}  // namespace tessera
