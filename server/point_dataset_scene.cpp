// A point dataset out of core as a tile scene (tessera-build of a point
// cloud, --dataset DIR): the hierarchy in memory, levels of splats read on
// demand by the fetch threads into the geometry cache (ooc/point_level.h),
// chosen per frame by the selection (the tile's sub-frustum, levels of
// detail by each splat level's error projected at the whole wall's pixel
// density, so every tile chooses alike, and the look-ahead thread's
// prefetch), uploaded into the point renderer's GPU buffers and drawn as
// splats (render/point_renderer.h).
//
// As the ray-traced tile (traced_dataset_scene.cpp): no occlusion culling,
// and a late draw is the frame selected again as wanted levels arrive, while
// the frame may wait (max_fetch_wait_ms, a frame-rate cap's slack less the
// last draw, a cold start, or a rest). At rest the exact image's settings
// (every leaf's finest level in the frustum) are drawn.
//
// Cost per frame: the selection (O(nodes visited), again after each arrival
// while waiting), the uploads of levels new to the GPU (32 bytes a point) and
// the splats (4 vertices each). Memory: the cache's budget (decoded points),
// the GPU budget (gpu_bytes of splat buffers), the hierarchy.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <unordered_map>

#include "common/clock.h"
#include "dataset/dataset_reader.h"
#include "ooc/geometry_cache.h"
#include "ooc/geometry_fetcher.h"
#include "ooc/point_level.h"
#include "render/platform.h"
#include "render/point_renderer.h"
#include "selection/selection_view.h"
#include "server/cache_waits.h"
#include "server/dataset_choices.h"
#include "server/look_ahead.h"
#include "server/tile_scene.h"

namespace tessera {
namespace {

using Clock = std::chrono::steady_clock;

class PointDatasetScene final : public TileScene {
 public:
  PointDatasetScene(const TileSceneOptions& options, int tile) : options_(options), tile_(tile) {}

  ~PointDatasetScene() override {
    lookahead_.stop();
    if (fetcher_) fetcher_->stop();
    pins_.clear();
    waits_.reset();
    fetcher_.reset();
    cache_.reset();
  }

  bool init(int width_px, int height_px, std::string& error) override {
    const auto t0 = Clock::now();
    DatasetTileSettings settings = options_.dataset;
    settings.log_prefix = "[tile " + std::to_string(tile_) + "] ";
    if (options_.renderer != TileRenderer::kGl) {
      error = settings.dataset_dir + " holds points: --renderer " + tileRendererName(options_.renderer) +
              " draws triangles; point datasets draw with --renderer gl";
      return false;
    }
    if (!reader_.open(settings.dataset_dir, error)) return false;
    const dataset::Hierarchy& h = reader_.hierarchy();
    PointStyle style;
    if (!pointStyleFor(h, options_.points, style, error)) return false;
    if (!renderer_.init(width_px, height_px, style, settings.gpu_bytes, error)) {
      error = "point renderer: " + error;
      return false;
    }
    width_px_ = width_px;
    height_px_ = height_px;
    ooc::CacheSettings cs;
    cs.budget_bytes = settings.cache_bytes;
    cache_ = std::make_unique<ooc::GeometryCache>(cs);
    ooc::FetcherSettings fs;
    fs.fetch_threads = std::max(1u, settings.fetch_threads);
    fs.prefetch_bytes_per_frame = settings.prefetch_bytes_per_frame;
    fetcher_ = std::make_unique<ooc::GeometryFetcher>(reader_, *cache_, fs);
    waits_ = std::make_unique<CacheWaits>(*cache_, *fetcher_);
    selector_ = std::make_unique<selection::Selector>(h);
    selection_ = choices_.decidePoints(settings, h, settings.gpu_bytes);
    style_line_ =
        std::string("splats ") + splatModeName(style.mode) +
        (options_.points.splats == "auto"
             ? (h.scattered() ? " (the dataset holds scattered data)" : " (the dataset samples surfaces)")
             : " (as asked)") +
        (style.color_by_scalar ? ", colour map " + style.color_map.name + " over " + std::to_string(style.scalar_min) +
                                     " .. " + std::to_string(style.scalar_max)
                               : std::string()) +
        "\n";
    if (settings.prefetch) {
      lookahead_.start(h, selection_, settings.predictor, settings.prefetch_frames_ahead, *fetcher_,
                       [this](std::uint32_t node, int level) {
                         return cache_->isResident({node, static_cast<std::uint32_t>(level)});
                       });
    }
    if (!options_.quiet) {
      std::fprintf(stderr, "[tile %d] point dataset %s: %llu points, %zu nodes, opened in %.2f s\n", tile_,
                   settings.dataset_dir.c_str(), static_cast<unsigned long long>(h.total_triangles), h.nodes.size(),
                   msSince(t0) / 1000.0);
    }
    return true;
  }

  std::string choices() const override { return style_line_ + choices_.text(); }
  Box3 bounds() const override { return dataset::viewBounds(reader_.hierarchy()); }
  std::uint64_t triangleCount() const override { return reader_.hierarchy().total_triangles; }

  void draw(const TileFrame& frame, proto::FrameStats& stats) override {
    const selection::SelectionView view = selection::tileView(frame.wall, frame.camera, frame.tile, 0.0);
    const auto start = Clock::now();
    fetcher_->beginFrame();
    waits_->takeResults({});
    FrameSelection frame_selection(selection_, frame.rest, frame.error_px, selection::VisibilityMode::kAll, 0);
    double wait_ms = options_.dataset.max_fetch_wait_ms;
    if (cache_->entryCount() == 0) wait_ms = std::max(wait_ms, kDatasetColdStartWaitMs);
    wait_ms = frame_selection.waitMs(wait_ms);
    const auto moved = [&] { return frame.rest.moved && frame.rest.moved(); };
    const auto deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(
                                      std::max(wait_ms, frame.slack_ms - last_draw_ms_)));
    const bool budgeted = options_.dataset.point_budget > 0 && !frame.rest.rest && selection_.lod;
    const double asked_px = selection_.threshold_px;
    const CacheWaits::Frame waited = waits_->selectAndWait(
        *selector_, [&] { return budgeted ? selectWithinBudget(view, asked_px) : select(view); }, deadline, moved);
    const selection::SelectionStats& st = selector_->stats();
    frame_selection.end(st.stalls, rest_progress_, stats);

    // What the selection found resident (and pinned) goes to the GPU if it
    // is not there yet, then is drawn.
    const auto t_draw = Clock::now();
    const dataset::Hierarchy& h = reader_.hierarchy();
    keys_.clear();
    std::uint32_t left_out = 0;
    renderer_.beginFrame(view.camera, view.frustum);
    for (const selection::DrawItem& d : selector_->draws()) {
      const NodeKey key{d.node, static_cast<std::uint32_t>(d.level)};
      if (!renderer_.keep(key)) {
        const auto it = pins_.find(key.packed());
        if (it == pins_.end()) continue;
        const dataset::NodePoints* points = ooc::pointsOf(it->second);
        // A level the GPU budget cannot hold beside the rest of the frame
        // is left out (counted: stats.stalls cannot see it).
        if (points == nullptr || !renderer_.upload(key, h.nodes[d.node].origin, *points)) {
          ++left_out;
          continue;
        }
      }
      keys_.push_back(key);
    }
    if (renderer_.style().mode == SplatMode::kBlended) orderBackToFront(h, view.camera.position, keys_);
    const PointDrawStats drawn = renderer_.draw(keys_);
    last_draw_ms_ = msSince(t_draw);
    pins_.clear();  // uploaded: the levels may be evicted from the CPU cache

    stats.triangles = drawn.points;
    stats.chunks_drawn = drawn.levels_drawn;
    stats.chunks_total = static_cast<std::uint32_t>(h.nodes.size());
    stats.draw_ms = static_cast<float>(last_draw_ms_);
    stats.nodes_drawn = drawn.levels_drawn;
    waits_->fillStats(st, waited, cache_->accountedBytes() + renderer_.residentBytes() + renderer_.hostBytes(), stats);
    stats.stalls += left_out;
    if (left_out > 0 && !reported_gpu_budget_) {
      std::fprintf(stderr,
                   "[tile %d] the GPU budget (--gpu-mb, %.0f MiB) cannot hold this frame's splats: %u levels left "
                   "out (counted as stalls)\n",
                   tile_, static_cast<double>(renderer_.budgetBytes()) / (1 << 20), left_out);
      reported_gpu_budget_ = true;
    }
    lookahead_.post(frame.shown_s, view);
  }

  bool refines() const override { return true; }
  bool settled() const override { return rest_progress_.settled(); }
  void finish(proto::FrameStats& stats) override {
    renderer_.finish();
    setBackFaceStats(BackFaceFrame{}, stats);
  }
  RgbImage readback() override { return renderer_.readback(); }
  void present(Platform& platform) override { platform.present(renderer_.framebuffer(), width_px_, height_px_); }

 private:
  // The selection with "resident" = in the CPU cache or already on the GPU,
  // pinning cache entries until they are uploaded; fetches what it wanted and
  // did not find (unless `fetch` is false: a trial). Returns its milliseconds.
  double select(const selection::SelectionView& view, bool fetch = true) {
    const auto t0 = Clock::now();
    selector_->begin(view, selection_, [this](std::uint32_t node, int level) {
      const ooc::LevelKey key{node, static_cast<std::uint32_t>(level)};
      if (renderer_.isResident(NodeKey{node, static_cast<std::uint32_t>(level)})) {
        cache_->touch(key);
        return true;
      }
      if (pins_.count(key.packed())) return true;
      ooc::GeometryPin pin = cache_->tryPin(key);
      if (!pin) return false;
      pins_.emplace(key.packed(), std::move(pin));
      return true;
    });
    if (fetch) {
      for (const selection::FetchRequest& r : selector_->fetchRequests()) {
        fetcher_->request({r.node, static_cast<std::uint32_t>(r.level)}, ooc::Priority::Demand);
      }
    }
    return msSince(t0);
  }

  // select() under the point budget: when the frame's threshold wants more
  // points than the budget, trial selections (no fetches) double it until
  // what they want fits, then bisect between the last two, geometrically,
  // until they are within 10%; the fitting one is selected and fetched. It
  // stays in selection_ for the frame (stats.lod_px reports it; the frame's
  // end puts the asked threshold back). A tile decides alone, so tiles under
  // the budget at different thresholds may disagree at their seams.
  double selectWithinBudget(const selection::SelectionView& view, double asked) {
    const std::uint64_t budget = options_.dataset.point_budget;
    const auto wants = [&](double threshold_px) {
      selection_.threshold_px = threshold_px;
      select(view, false);
      return selector_->stats().triangles_wanted;
    };
    const auto t0 = Clock::now();
    double fits = asked, over = 0.0;
    if (wants(asked) > budget) {
      // From a quarter pixel when asked for 0 (the finest levels).
      over = asked;
      fits = std::max(2.0 * asked, 0.25);
      for (int doubling = 0; wants(fits) > budget && doubling < 24; ++doubling) {
        over = fits;
        fits *= 2.0;
      }
    }
    while (over > 0.0 && fits > 1.1 * over) {
      const double middle = std::sqrt(fits * over);
      if (wants(middle) > budget) {
        over = middle;
      } else {
        fits = middle;
      }
    }
    selection_.threshold_px = fits;
    select(view);
    return msSince(t0);
  }

  const TileSceneOptions options_;
  const int tile_;
  dataset::DatasetReader reader_;
  std::unique_ptr<ooc::GeometryCache> cache_;
  std::unique_ptr<ooc::GeometryFetcher> fetcher_;
  std::unique_ptr<CacheWaits> waits_;
  std::unique_ptr<selection::Selector> selector_;
  selection::SelectionSettings selection_;
  DatasetChoices choices_;
  std::string style_line_;
  LookAhead lookahead_;
  PointRenderer renderer_;
  int width_px_ = 0, height_px_ = 0;
  std::unordered_map<std::uint64_t, ooc::GeometryPin> pins_;
  std::vector<NodeKey> keys_;
  double last_draw_ms_ = 0.0;
  bool reported_gpu_budget_ = false;
  RestProgress rest_progress_;
};

// Whether `dir` holds a point dataset: its hierarchy's header says so (read
// alone: init() opens and validates the whole). A directory that does not
// open is left to the other kinds, whose init() reports it.
bool isPointDataset(const std::string& dir) {
  std::uint16_t flags = 0;
  return !dir.empty() && dataset::readDatasetFlags(dir, flags) && (flags & dataset::kPoints) != 0;
}

}  // namespace

extern const TileSceneKind kPointDatasetTileScene{
    "point-dataset",
    [](const TileSceneOptions& options) { return isPointDataset(options.dataset.dataset_dir); },
    [](const TileSceneOptions& options, int tile) -> std::unique_ptr<TileScene> {
      return std::make_unique<PointDatasetScene>(options, tile);
    },
};

}  // namespace tessera
