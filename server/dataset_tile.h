// One tile server's out-of-core renderer of a dataset (issue 4): the
// hierarchy in memory, levels of detail read on demand by fetch threads into
// a CPU cache of decoded geometry (ooc/), uploaded into a GPU arena
// (NodeRenderer), chosen per frame by the selector (selection/:
// frustum, normal cones, screen-space error, PLP front, cPLP image-space
// tests), and a look-ahead thread that prefetches what predicted cameras
// will see. Its parts: the look-ahead thread (look_ahead.h), GPU residency
// (gpu_residency.h), the per-tile choices (dataset_choices.h) and the
// frame's drawing (dataset_tile.cpp).
//
// Memory: the CPU cache never holds more than cache_bytes (decoded arrays,
// see GeometryCache) and the GPU arena is gpu_bytes; besides those the tile
// holds the hierarchy, the framebuffer, one upload staging buffer and the
// fetch threads' read buffers.
//
// Frame: levels that arrived since the last frame are uploaded (a byte
// budget per frame), the selection runs with "resident" = drawable in the
// GPU arena, where a level the CPU cache holds is uploaded the moment the
// selection asks for it (within the budget) and drawn in the same frame;
// what it wanted and was not resident is fetched (a miss goes to the fetch
// threads, a hit over the budget is queued for the next frame) and drawn
// coarser meanwhile, or not at all (a stall). When the frame has time to wait
// in (max_fetch_wait_ms > 0 for lockstep captures and tests, or the slack a
// frame-rate cap leaves), such a node is drawn late instead: after the rest,
// once its level arrived, and coarser only if it did not arrive in time. A
// node an ancestor stood in for needs the frame drawn again whole, which
// happens while a redraw still fits.
//
// Thread: every call from the thread whose GL context is current; the fetch
// threads and the look-ahead thread are internal.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/camera.h"
#include "common/image.h"
#include "common/protocol.h"
#include "render/back_faces.h"
#include "render/box_visibility.h"
#include "selection/camera_predictor.h"
#include "selection/selector.h"

namespace tessera {

// The longest a frame with nothing drawable waits for its first geometry.
constexpr double kDatasetColdStartWaitMs = 10000.0;

// The longest a frame drawn while the camera rests waits for its geometry
// (less when a newer camera comes): the wall shows its progress this often.
constexpr double kRestFrameWaitMs = 1000.0;
// After this many frames at rest that drew no more than the one before, a
// tile stops refining: what it still misses does not come (the cache or the
// arena cannot hold the exact image's levels, or they are bad).
constexpr int kRestFramesWithoutProgress = 3;

// How a frame relates to the camera's motion (refinement while it rests,
// seeds/002 sec. 4).
struct FrameRest {
  // The camera rests: draw it again with the exact image's settings (the
  // finest levels, conservative visibility, no budget; dataset_choices.h
  // restSelection()) and wait up to kRestFrameWaitMs for what they want.
  bool rest = false;
  // True once a newer camera came: a wait ends at once. Empty: never.
  std::function<bool()> moved;
};

// When a tile at rest has drawn all it can: its last frame was exact, or
// kRestFramesWithoutProgress frames at rest left as many stalls as the one
// before them.
class RestProgress {
 public:
  // After each frame: whether it was drawn at rest, exact, and its stalls.
  void frameDrawn(bool rest, bool exact, std::uint64_t stalls);
  bool settled() const { return exact_ || frames_without_progress_ >= kRestFramesWithoutProgress; }

 private:
  bool exact_ = false;
  std::uint64_t fewest_stalls_ = ~0ull;  // of this rest's frames so far
  int frames_without_progress_ = 0;
};

// A setting the server may decide from the dataset or from measurements.
enum class AutoSwitch { kAuto, kOn, kOff };

struct DatasetTileSettings {
  std::string dataset_dir;
  std::uint64_t cache_bytes = 256ull << 20;  // decoded geometry in CPU memory (iWalk used 256 MB)
  std::uint64_t gpu_bytes = 256ull << 20;    // GPU arena of drawable levels
  std::uint64_t upload_bytes_per_frame = 32ull << 20;
  unsigned fetch_threads = 2;
  double threshold_px = 1.0;          // screen-space error bound
  std::uint64_t triangle_budget = 0;  // per tile and frame for the PLP front; 0: none
  double coarse_share = 0.35;         // of the PLP budget, for coarse levels of what it leaves out
  // A point dataset: points per tile and frame; over it, the frame's error
  // threshold is raised until what it wants fits. 0: none.
  std::uint64_t point_budget = 0;
  // cPLP without a budget: PLP draws this many triangles first (the most
  // likely visible), then the rest of the front is tested against them.
  // Measured on the 20M plant's interior walk (2x2 of 1280x1024, median of
  // the triangles drawn over the tiles): 50k 8.81M, 200k 7.38M, 350k
  // 6.69M, 500k 6.62M, 700k 7.02M, 1M 8.22M; a fuller depth buffer before
  // the tests culls more, a larger seed draws more that is hidden.
  std::uint64_t cplp_seed_triangles = 500000;
  // kAuto: conservative (cPLP) until measured; occlusion tests are dropped
  // when, over the first frames, they cull almost nothing.
  AutoSwitch occlusion = AutoSwitch::kAuto;
  bool approximate_only = false;       // PLP without image-space tests (accuracy reported, not guaranteed)
  AutoSwitch lod = AutoSwitch::kAuto;  // kAuto: off when the finest levels fit the budgets
  // Normal cones (leaves whose faces all turn away from the eye). kOn: not
  // read, not drawn (one-sided data). kAuto follows back_faces: as kOn under
  // kCull, as kOff under kDraw, and under kAuto such leaves are selected as
  // usual but skip the main pass, where their faces would all be culled, and
  // stay in the back pass, so its probe still finds their back faces. A
  // node's cone bounds the faces of its level 0 (tessera-build); its coarser
  // levels are not bounded by it (measured: meshoptimizer 0.18's locked-border
  // steps fold over a triangle now and then).
  AutoSwitch cone_culling = AutoSwitch::kAuto;
  BackFaces back_faces = BackFaces::kAuto;  // what the renderer does with back faces (back_faces.h)
  BoxTestMethod box_test = BoxTestMethod::kFlagDraw;
  std::size_t box_batch = 256;
  bool prefetch = true;
  selection::PredictorKind predictor = selection::PredictorKind::kQuadratic;
  int prefetch_frames_ahead = 4;
  std::uint64_t prefetch_bytes_per_frame = 2ull << 20;  // iWalk ch. 4.6
  double max_fetch_wait_ms = 0.0;
  double ray_fraction = 0.001;  // PLP priority rays: 0.1% of the tile's pixels
  bool stop_at_budget = false;  // testing aid: SelectionSettings::stop_at_budget
  std::string log_prefix;       // starts the lines it prints when it decides later
};

class DatasetTile {
 public:
  DatasetTile();
  ~DatasetTile();
  DatasetTile(const DatasetTile&) = delete;
  DatasetTile& operator=(const DatasetTile&) = delete;

  // Opens the dataset (validated whole), sizes the caches, makes the GL
  // objects and starts the threads. Needs a current OpenGL 4.5 context.
  bool init(const DatasetTileSettings& settings, int width_px, int height_px, std::string& error);
  // What the tile decided for the settings left to it, and why (one line each).
  const std::string& choices() const;
  // Draws one frame of `view` (the tile's camera, sub-frustum and the whole
  // wall's pixel density); `time_s` is when it will be shown (for
  // prediction). Waits for wanted levels that are not resident up to
  // settings.max_fetch_wait_ms, and also within `slack_ms` of the call (the
  // time a frame-rate cap leaves this frame): for late draws until the end of
  // the slack less their draw time, for a redraw while one as long as the
  // last attempt still ends within it.
  // Fills the frame's statistics of drawing: triangles, chunks (the nodes)
  // drawn and total, cull_ms (= visibility_ms), draw_ms (uploads included)
  // and the out-of-core fields; the back-face fields are finish()'s.
  // A rest frame (see FrameRest) sets stats.refine's kRefineExact when it
  // drew everything its exact settings wanted; so does a moving frame whose
  // own settings are those. stats.lod_px is the threshold the frame used.
  // `error_px` > 0 replaces settings.threshold_px from this frame on (a
  // frame-rate target's choice).
  void draw(const selection::SelectionView& view, double time_s, double slack_ms, const FrameRest& rest,
            double error_px, proto::FrameStats& stats);
  // Whether drawing the last camera again would change nothing (RestProgress).
  bool settled() const;
  void finish();
  // What the last frame ended by finish() measured of its back faces.
  BackFaceFrame backFaces() const;
  RgbImage readback();
  unsigned framebuffer() const;
  const dataset::Hierarchy& hierarchy() const;
  std::uint64_t totalTriangles() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
