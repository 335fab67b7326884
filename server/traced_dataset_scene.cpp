// A dataset out of core, ray-traced, as a tile scene (--renderer embree
// --dataset DIR): the hierarchy in memory, levels of detail read on demand
// by the fetch threads, which build each level's Embree scene (LevelScene)
// right after decoding it and keep only that scene in the geometry cache,
// charged its bytes; per frame the selection (the tile's sub-frustum, the
// whole wall's pixel density, the look-ahead thread's prefetch) chooses the
// levels and NodeTracer traces a top-level scene of their instances.
//
// What differs from the GL tile (dataset_tile.h): no GPU arena and no
// uploads (a level is drawable once its scene is built), no occlusion
// culling (a ray stops at its nearest surface), and a late draw is the whole
// frame selected again and traced once: when the frame has time to wait in
// (max_fetch_wait_ms, the slack of a frame-rate cap, or a cold start), the
// selection is run again as wanted levels arrive, until none is missing or
// the time is up less what the last frame's tracing took. Stalls are the
// wanted levels the traced frame still lacked; late draws those that came
// while it waited.
//
// Cost per frame: the selection (O(nodes visited), again after each arrival
// while waiting), the top level's build (O(levels drawn)) and the rays
// (O(pixels x log triangles)) on the rank's threads. Memory: the cache's
// budget (level scenes, charged as LevelScene::bytes()), the hierarchy, one
// image and the top level's few hundred bytes a level while it is traced.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <unordered_map>

#include "common/clock.h"
#include "dataset/dataset_reader.h"
#include "ooc/geometry_cache.h"
#include "ooc/geometry_fetcher.h"
#include "raytrace/level_scene.h"
#include "raytrace/node_tracer.h"
#include "raytrace/trace_device.h"
#include "selection/selection_view.h"
#include "server/cache_waits.h"
#include "server/dataset_choices.h"
#include "server/image_presenter.h"
#include "server/look_ahead.h"
#include "server/tile_scene.h"

namespace tessera {
namespace {

using Clock = std::chrono::steady_clock;

// A level's Embree scene as the cache keeps it.
class TracedLevelEntry final : public ooc::DerivedLevel {
 public:
  explicit TracedLevelEntry(std::shared_ptr<const LevelScene> scene) : scene_(std::move(scene)) {}
  std::uint64_t bytes() const override { return scene_->bytes(); }
  const LevelScene& scene() const { return *scene_; }

 private:
  std::shared_ptr<const LevelScene> scene_;
};

class TracedDatasetScene final : public TileScene {
 public:
  TracedDatasetScene(const TileSceneOptions& options, int tile) : options_(options), tile_(tile) {}

  ~TracedDatasetScene() override {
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
    device_ = std::make_shared<TraceDevice>(TraceDeviceOptions{options_.render_threads, 0});
    bool ok = device_->init(error);
    if (ok) {
      tracer_ = std::make_unique<NodeTracer>(device_);
      ok = tracer_->init(width_px, height_px, error);
    }
    if (!ok) {
      error = "ray tracer: " + error;
      return false;
    }
    if (!reader_.open(settings.dataset_dir, error)) return false;
    const dataset::Hierarchy& h = reader_.hierarchy();

    ooc::CacheSettings cs;
    cs.budget_bytes = settings.cache_bytes;
    cache_ = std::make_unique<ooc::GeometryCache>(cs);
    ooc::FetcherSettings fs;
    fs.fetch_threads = std::max(1u, settings.fetch_threads);
    fs.prefetch_bytes_per_frame = settings.prefetch_bytes_per_frame;
    fs.deriver.bound_bytes = LevelScene::chargeBoundBytes;
    fs.deriver.derive = [device = device_](ooc::LevelKey, const dataset::NodeGeometry& geometry,
                                           std::string& why) -> std::unique_ptr<const ooc::DerivedLevel> {
      std::shared_ptr<const LevelScene> scene = LevelScene::build(device, geometry, why);
      if (!scene) return nullptr;
      return std::make_unique<TracedLevelEntry>(std::move(scene));
    };
    fetcher_ = std::make_unique<ooc::GeometryFetcher>(reader_, *cache_, fs);
    waits_ = std::make_unique<CacheWaits>(*cache_, *fetcher_);
    selector_ = std::make_unique<selection::Selector>(h);
    selection_ = choices_.decideTraced(settings, h, [this](ooc::LevelKey k) { return fetcher_->residentCharge(k); });
    back_faces_.set(settings.back_faces, static_cast<std::uint64_t>(width_px) * static_cast<std::uint64_t>(height_px));
    if (settings.prefetch) {
      lookahead_.start(h, selection_, settings.predictor, settings.prefetch_frames_ahead, *fetcher_,
                       [this](std::uint32_t node, int level) {
                         return cache_->isResident({node, static_cast<std::uint32_t>(level)});
                       });
    }
    if (!options_.quiet) reportDatasetOpened(tile_, settings.dataset_dir, h, msSince(t0));
    return true;
  }

  std::string choices() const override {
    const std::string line =
        tracedRendererLine(tracer_->threads(), options_.render_threads_reason, tracer_->packetWidth(),
                           "each level's BVH built on the fetch threads when it arrives, a top-level BVH of the drawn "
                           "levels per frame");
    return line + choices_.text();
  }

  Box3 bounds() const override { return reader_.hierarchy().bounds; }
  std::uint64_t triangleCount() const override { return reader_.hierarchy().total_triangles; }

  void draw(const TileFrame& frame, proto::FrameStats& stats) override {
    const selection::SelectionView view =
        selection::tileView(frame.wall, frame.camera, frame.tile, options_.dataset.ray_fraction);
    const auto start = Clock::now();
    fetcher_->beginFrame();
    waits_->takeResults({});
    // At rest the frame draws the exact image's settings (every level in
    // the frustum: no image-space tests); the moving ones come back after it.
    FrameSelection frame_selection(selection_, frame.rest, frame.error_px, selection::VisibilityMode::kAll, 0);
    // A cold start (nothing resident yet) waits for its geometry rather than
    // showing an empty first frame.
    double wait_ms = options_.dataset.max_fetch_wait_ms;
    if (cache_->entryCount() == 0) wait_ms = std::max(wait_ms, kDatasetColdStartWaitMs);
    wait_ms = frame_selection.waitMs(wait_ms);
    const auto moved = [&] { return frame.rest.moved && frame.rest.moved(); };
    const auto deadline = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(
                                      std::max(wait_ms, frame.slack_ms - last_trace_ms_)));

    const CacheWaits::Frame waited = waits_->selectAndWait(
        *selector_, [&] { return select(view); }, deadline, moved);
    const selection::SelectionStats& st = selector_->stats();
    frame_selection.end(st.stalls, rest_progress_, stats);

    const dataset::Hierarchy& h = reader_.hierarchy();
    levels_.clear();
    for (const selection::DrawItem& d : selector_->draws()) {
      const auto it = pins_.find(ooc::LevelKey{d.node, static_cast<std::uint32_t>(d.level)}.packed());
      if (it == pins_.end()) continue;  // the selection draws only what it found resident, which it pinned
      const auto* entry = static_cast<const TracedLevelEntry*>(it->second.derived());
      levels_.push_back({&entry->scene(), h.nodes[d.node].origin});
    }
    NodeTraceStats traced;
    double trace_ms = 0.0;
    back_ = back_faces_.drawFrame([&](bool cull) {
      tracer_->setCullBackFaces(cull);
      std::string error;
      if (!tracer_->draw(view.camera, view.frustum, levels_, traced, error) && !reported_trace_error_) {
        std::fprintf(stderr, "[tile %d] ray tracer: %s (the tile shows the background)\n", tile_, error.c_str());
        reported_trace_error_ = true;
      }
      trace_ms += traced.trace.frame_ms;
      return traced.trace.back_face_pixels;
    });
    last_trace_ms_ = trace_ms;
    pins_.clear();  // the image is made: the levels may be evicted

    stats.triangles = traced.triangles;
    stats.chunks_drawn = traced.instances;
    stats.chunks_total = static_cast<std::uint32_t>(h.nodes.size());
    stats.draw_ms = static_cast<float>(trace_ms);
    stats.nodes_drawn = traced.instances;
    waits_->fillStats(st, waited, cache_->accountedBytes(), stats);
    lookahead_.post(frame.shown_s, view);
  }

  bool refines() const override { return true; }
  bool settled() const override { return rest_progress_.settled(); }
  // The image is complete when draw() returns.
  void finish(proto::FrameStats& stats) override { setBackFaceStats(back_, stats); }
  RgbImage readback() override { return tracer_->image(); }
  void present(Platform& platform) override { presenter_.present(platform, tracer_->image(), tile_); }

 private:
  // Runs the selection with "resident" = in the cache, pinning what it
  // finds until the frame is traced (a selection run again while the frame
  // waits keeps the pins it has), and asks the fetch threads for what it
  // wanted and did not find. Returns its milliseconds.
  double select(const selection::SelectionView& view) {
    const auto t0 = Clock::now();
    selector_->begin(view, selection_, [this](std::uint32_t node, int level) {
      const ooc::LevelKey key{node, static_cast<std::uint32_t>(level)};
      if (pins_.count(key.packed())) return true;
      ooc::GeometryPin pin = cache_->tryPin(key);
      if (!pin) return false;
      pins_.emplace(key.packed(), std::move(pin));
      return true;
    });
    for (const selection::FetchRequest& r : selector_->fetchRequests()) {
      fetcher_->request({r.node, static_cast<std::uint32_t>(r.level)}, ooc::Priority::Demand);
    }
    return msSince(t0);
  }

  const TileSceneOptions options_;
  const int tile_;
  std::shared_ptr<TraceDevice> device_;
  std::unique_ptr<NodeTracer> tracer_;
  dataset::DatasetReader reader_;
  std::unique_ptr<ooc::GeometryCache> cache_;
  std::unique_ptr<ooc::GeometryFetcher> fetcher_;
  std::unique_ptr<CacheWaits> waits_;
  std::unique_ptr<selection::Selector> selector_;
  selection::SelectionSettings selection_;
  DatasetChoices choices_;
  LookAhead lookahead_;
  WholeTileBackFaces back_faces_;
  BackFaceFrame back_;
  ImagePresenter presenter_;
  // This frame's: the pins of the levels the selection found resident, the
  // levels traced.
  std::unordered_map<std::uint64_t, ooc::GeometryPin> pins_;
  std::vector<TracedLevel> levels_;
  double last_trace_ms_ = 0.0;
  bool reported_trace_error_ = false;
  RestProgress rest_progress_;
};

}  // namespace

extern const TileSceneKind kTracedDatasetTileScene{
    "traced-dataset",
    [](const TileSceneOptions& options) {
      return options.renderer == TileRenderer::kEmbree && !options.dataset.dataset_dir.empty();
    },
    [](const TileSceneOptions& options, int tile) -> std::unique_ptr<TileScene> {
      return std::make_unique<TracedDatasetScene>(options, tile);
    },
};

}  // namespace tessera
