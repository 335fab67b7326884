// The point budget of a point dataset's tile (--point-budget), through its
// TileScene with a headless GL context and no MPI: a frame that wants more
// points than the budget is drawn at a larger error threshold that fits,
// the smallest within 10%; a frame under it, and a frame at rest, are drawn
// as without a budget. The dataset is the generated clustered set built by
// the real point builder; the wall one tile of 320x256.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>

#include "common/protocol.h"
#include "common/wall.h"
#include "dataset/dataset_reader.h"
#include "input/point_generators.h"
#include "points/point_builder.h"
#include "server/tile_scene.h"
#include "tests/render/render_test_util.h"
#include "tests/server/one_tile_wall.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

class PointBudgetTest : public test::GlTest {
 protected:
  void SetUp() override {
    test::GlTest::SetUp();
    if (IsSkipped()) return;
    std::string error;
    dir_ = fs::temp_directory_path() / ("tessera_point_budget_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::unique_ptr<PointSource> source = openPointGenerator("points:clustered:200000:4");
    ASSERT_NE(source, nullptr);
    points::PointBuildOptions build;
    build.output_dir = (dir_ / "clustered.tess").string();
    build.leaf_points = 2048;
    build.memory_bytes = 256u << 20;
    build.threads = 2;
    points::PointBuildSummary summary;
    ASSERT_TRUE(points::buildPointDataset(*source, build, summary, {}, error)) << error;
    dataset::DatasetReader reader;
    ASSERT_TRUE(reader.open(build.output_dir, error)) << error;
    bounds_ = reader.hierarchy().bounds;

    options_.quiet = true;
    options_.dataset.dataset_dir = build.output_dir;
    options_.dataset.prefetch = false;
    options_.dataset.lod = AutoSwitch::kOn;
    options_.dataset.threshold_px = 1.0;
    options_.dataset.max_fetch_wait_ms = 60000.0;  // every frame draws what it wants
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  // One frame of a new scene under `options`, from a view that sees the set
  // whole.
  proto::FrameStats draw(const TileSceneOptions& options, FrameRest rest = {}) {
    std::unique_ptr<TileScene> scene = chooseTileSceneKind(options).make(options, 0);
    std::string error;
    EXPECT_TRUE(scene->init(wall_.tile_width_px, wall_.tile_height_px, error)) << error;
    const glm::dvec3 centre = bounds_.center(), size = bounds_.size();
    const double extent = std::max({size.x, size.y, size.z});
    const Camera camera =
        lookAt(centre + glm::dvec3(0.4 * extent, 0.3 * extent, 1.3 * extent), centre, {0.0, 1.0, 0.0}, 0.9);
    proto::FrameStats stats;
    scene->draw(TileFrame{wall_, camera, 0, 0.0, 0.0, std::move(rest)}, stats);
    scene->finish(stats);
    return stats;
  }

  fs::path dir_;
  Box3 bounds_;
  TileSceneOptions options_;
  const WallConfig wall_ = test::oneTileWall();
};

TEST_F(PointBudgetTest, AFrameOverTheBudgetIsDrawnAtTheSmallestThresholdThatFits) {
  const proto::FrameStats free = draw(options_);
  ASSERT_EQ(free.stalls, 0u);
  EXPECT_EQ(free.lod_px, 1.0f);
  const std::uint64_t budget = free.triangles / 4;
  ASSERT_GT(budget, 1000u);

  TileSceneOptions budgeted = options_;
  budgeted.dataset.point_budget = budget;
  const proto::FrameStats within = draw(budgeted);
  EXPECT_EQ(within.stalls, 0u);
  EXPECT_LE(within.triangles, budget);
  EXPECT_GT(within.lod_px, 1.0f);
  // The smallest within 10%: a threshold a tenth smaller wants more points
  // than the budget, and the one chosen draws what a tile without a budget
  // draws at it.
  TileSceneOptions finer = options_;
  finer.dataset.threshold_px = within.lod_px / 1.1;
  EXPECT_GT(draw(finer).triangles, budget);
  TileSceneOptions same = options_;
  same.dataset.threshold_px = within.lod_px;
  EXPECT_EQ(draw(same).triangles, within.triangles);

  // Asked for the finest levels (--error-px 0), the budget still holds.
  TileSceneOptions finest = budgeted;
  finest.dataset.threshold_px = 0.0;
  const proto::FrameStats from_zero = draw(finest);
  EXPECT_LE(from_zero.triangles, budget);
  EXPECT_GT(from_zero.lod_px, 0.0f);

  // Under the budget nothing changes; at rest the exact image is drawn.
  budgeted.dataset.point_budget = free.triangles;
  const proto::FrameStats under = draw(budgeted);
  EXPECT_EQ(under.lod_px, 1.0f);
  EXPECT_EQ(under.triangles, free.triangles);
  budgeted.dataset.point_budget = budget;
  const proto::FrameStats rest = draw(budgeted, {true, nullptr});
  EXPECT_EQ(rest.lod_px, 0.0f);
  EXPECT_GT(rest.triangles, free.triangles);
}

}  // namespace
}  // namespace tessera
