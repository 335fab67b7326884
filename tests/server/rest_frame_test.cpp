// Frames drawn while the camera rests, through the TileScene of a dataset
// ray-traced out of core (no GL, no MPI): a rest frame draws the exact
// image's settings and waits for what they want, a newer camera ends that
// wait at once, and a moving frame keeps the moving settings. The dataset is
// the plant built by the real builder; the wall one tile of 320x256.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "common/camera_fit.h"
#include "common/protocol.h"
#include "common/wall.h"
#include "input/plant_generator.h"
#include "server/tile_scene.h"
#include "tests/server/one_tile_wall.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

class RestFrameTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("tessera_rest_frame_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    PlantOptions plant;
    plant.target_triangles = 40000;
    plant.seed = 3;
    const Mesh mesh = generatePlant(plant);
    bounds_ = triangleBounds(mesh);
    builder::BuildOptions build;
    build.output_dir = (dir_ / "plant.tess").string();
    build.max_triangles_per_leaf = 1500;
    build.memory_bytes = 256u << 20;
    build.visibility = false;
    build.threads = 2;
    builder::MeshTriangleSource source(mesh, "plant");
    builder::BuildSummary summary;
    std::string error;
    ASSERT_TRUE(builder::buildDataset(source, build, summary, error)) << error;

    options_.renderer = TileRenderer::kEmbree;
    options_.render_threads = 2;
    options_.quiet = true;
    options_.dataset.dataset_dir = build.output_dir;
    options_.dataset.prefetch = false;
    options_.dataset.lod = AutoSwitch::kOn;
    options_.dataset.threshold_px = 8.0;
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  std::unique_ptr<TileScene> makeScene() {
    std::unique_ptr<TileScene> scene = chooseTileSceneKind(options_).make(options_, 0);
    std::string error;
    EXPECT_TRUE(scene->init(wall_.tile_width_px, wall_.tile_height_px, error)) << error;
    return scene;
  }

  proto::FrameStats draw(TileScene& scene, FrameRest rest) {
    const glm::dvec3 centre = bounds_.center(), size = bounds_.size();
    const double extent = std::max({size.x, size.y, size.z});
    const Camera camera =
        lookAt(centre + glm::dvec3(0.3 * extent, -1.6 * extent, 0.5 * extent), centre, {0.0, 0.0, 1.0}, 0.9);
    proto::FrameStats stats;
    scene.draw(TileFrame{wall_, camera, 0, 0.0, 0.0, std::move(rest)}, stats);
    scene.finish(stats);
    return stats;
  }

  fs::path dir_;
  Box3 bounds_;
  TileSceneOptions options_;
  const WallConfig wall_ = test::oneTileWall();
};

TEST_F(RestFrameTest, ARestFrameDrawsTheExactImageOfWhatItWaitedFor) {
  std::unique_ptr<TileScene> scene = makeScene();
  const proto::FrameStats moving = draw(*scene, {});
  EXPECT_EQ(moving.lod_px, 8.0f);
  EXPECT_EQ(moving.refine & proto::kRefineExact, 0u) << "levels of 8 px are not the exact image";
  EXPECT_FALSE(scene->settled());

  const proto::FrameStats rest = draw(*scene, {true, nullptr});
  EXPECT_EQ(rest.lod_px, 0.0f) << "at rest: the finest levels";
  EXPECT_EQ(rest.stalls, 0u);
  EXPECT_NE(rest.refine & proto::kRefineExact, 0u);
  EXPECT_GT(rest.triangles, moving.triangles);
  EXPECT_TRUE(scene->settled());

  // The camera moves on: the moving settings come back.
  const proto::FrameStats again = draw(*scene, {});
  EXPECT_EQ(again.lod_px, 8.0f);
  EXPECT_EQ(again.triangles, moving.triangles);
  EXPECT_FALSE(scene->settled());
}

TEST_F(RestFrameTest, ANewerCameraEndsTheWaitAtOnce) {
  std::unique_ptr<TileScene> scene = makeScene();
  // A cold start waits up to kDatasetColdStartWaitMs for its first geometry
  // and a rest frame up to kRestFrameWaitMs; a camera that moved ends both.
  int asked = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const proto::FrameStats rest = draw(*scene, {true, [&asked] { return ++asked > 0; }});
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(asked, 0) << "the wait asks whether the camera moved";
  EXPECT_GT(rest.stalls, 0u) << "it did not wait for its levels";
  EXPECT_EQ(rest.refine & proto::kRefineExact, 0u);
  EXPECT_FALSE(scene->settled());
  std::printf("interrupted cold rest frame: %.1f ms, %u stalls\n", ms, rest.stalls);
}

}  // namespace
}  // namespace tessera
