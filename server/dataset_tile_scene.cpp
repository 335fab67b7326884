// A dataset out of core as a tile scene: DatasetTile draws what the tile's
// selection view (its sub-frustum, the whole wall's pixel density, iWalk's
// priority rays: seeds/000 ch. 4.3.1 and 5.3) finds, from the geometry cache.
// Cost: that of DatasetTile::draw(); this file only adapts it.
#include <chrono>

#include "common/clock.h"
#include "render/platform.h"
#include "selection/selection_view.h"
#include "server/tile_scene.h"

namespace tessera {
namespace {

class DatasetTileScene final : public TileScene {
 public:
  DatasetTileScene(const TileSceneOptions& options, int tile) : options_(options), tile_(tile) {}

  bool init(int width_px, int height_px, std::string& error) override {
    const auto t0 = std::chrono::steady_clock::now();
    DatasetTileSettings settings = options_.dataset;
    settings.log_prefix = "[tile " + std::to_string(tile_) + "] ";
    if (!dataset_.init(settings, width_px, height_px, error)) return false;
    width_px_ = width_px;
    height_px_ = height_px;
    if (!options_.quiet) reportDatasetOpened(tile_, settings.dataset_dir, dataset_.hierarchy(), msSince(t0));
    return true;
  }

  std::string choices() const override { return dataset_.choices(); }
  Box3 bounds() const override { return dataset_.hierarchy().bounds; }
  std::uint64_t triangleCount() const override { return dataset_.totalTriangles(); }

  void draw(const TileFrame& frame, proto::FrameStats& stats) override {
    const selection::SelectionView view =
        selection::tileView(frame.wall, frame.camera, frame.tile, options_.dataset.ray_fraction);
    dataset_.draw(view, frame.shown_s, frame.slack_ms, frame.rest, frame.error_px, stats);
  }

  bool refines() const override { return true; }
  bool settled() const override { return dataset_.settled(); }

  void finish(proto::FrameStats& stats) override {
    dataset_.finish();
    setBackFaceStats(dataset_.backFaces(), stats);
  }

  RgbImage readback() override { return dataset_.readback(); }
  void present(Platform& platform) override { platform.present(dataset_.framebuffer(), width_px_, height_px_); }

 private:
  const TileSceneOptions options_;
  const int tile_;
  DatasetTile dataset_;
  int width_px_ = 0, height_px_ = 0;
};

}  // namespace

extern const TileSceneKind kDatasetTileScene{
    "dataset",
    [](const TileSceneOptions& options) { return !options.dataset.dataset_dir.empty(); },
    [](const TileSceneOptions& options, int tile) -> std::unique_ptr<TileScene> {
      return std::make_unique<DatasetTileScene>(options, tile);
    },
};

}  // namespace tessera
