// The per-tile choices of a dataset tile: what the settings left to the tile
// (AutoSwitch) come to for this dataset, and the lines that say so. Levels
// of detail are off when the finest levels fit the budgets; visibility is
// PLP or cPLP (iWalk, seeds/000 ch. 4.2-4.3), whose occlusion tests an
// automatic choice drops once the first frames show they cull almost
// nothing; normal-cone culling (Guthe et al., seeds/001 sec. 6.2) follows
// the back-face mode.
//
// Thread: the render thread's.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "dataset/dataset_format.h"
#include "ooc/level_key.h"
#include "selection/selector.h"
#include "server/dataset_tile.h"

namespace tessera {

// The settings of a frame drawn while the camera rests, from those of the
// moving camera: the exact image's, the finest levels (no LOD, no budget)
// with conservative visibility: `conservative` where the moving frames
// approximate (kConservative with image-space tests after a first phase of
// `cplp_seed_triangles`, or kAll where there are none), else the moving
// frames' own mode.
selection::SelectionSettings restSelection(selection::SelectionSettings moving, selection::VisibilityMode conservative,
                                           std::uint64_t cplp_seed_triangles);
// Whether `s` are settings of the exact image (restSelection() changes nothing).
bool exactSelection(const selection::SelectionSettings& s);

// One frame's selection settings, for both dataset kinds: the tile's moving
// settings (with a frame-rate target's threshold, which stays), or for a rest
// frame the exact image's (restSelection() with `conservative`), which end()
// swaps back for the moving ones.
class FrameSelection {
 public:
  FrameSelection(selection::SelectionSettings& settings, const FrameRest& rest, double error_px,
                 selection::VisibilityMode conservative, std::uint64_t cplp_seed_triangles);
  // The frame's wait for geometry: `wait_ms`, at rest at least kRestFrameWaitMs.
  double waitMs(double wait_ms) const;
  // After the frame's selection, which left `stalls`: fills stats.lod_px and
  // refine's kRefineExact, tells `progress`, puts the moving settings back.
  // Returns whether the frame was exact.
  bool end(std::uint64_t stalls, RestProgress& progress, proto::FrameStats& stats);

 private:
  selection::SelectionSettings& settings_;
  selection::SelectionSettings moving_;
  const bool rest_;
};

class DatasetChoices {
 public:
  // Decides for `settings` and the dataset of `hierarchy`, and writes the
  // choices lines: returns the selection settings the tile starts with.
  selection::SelectionSettings decide(const DatasetTileSettings& settings, const dataset::Hierarchy& hierarchy);
  // The same for a ray-traced tile, whose levels are charged `level_bytes`
  // in the cache and drawn without an arena: levels of detail as decide()
  // (against the cache alone), frustum culling only (PLP when asked for
  // with approximate_only), normal cones only when back faces are culled, the
  // whole-tile back-face probe.
  selection::SelectionSettings decideTraced(const DatasetTileSettings& settings, const dataset::Hierarchy& hierarchy,
                                            const std::function<std::uint64_t(ooc::LevelKey)>& level_bytes);
  // The same for a point dataset's tile: levels of detail as decide() against
  // the cache and `gpu_bytes` of splats, frustum culling only, no normal cones.
  selection::SelectionSettings decidePoints(const DatasetTileSettings& settings, const dataset::Hierarchy& hierarchy,
                                            std::uint64_t gpu_bytes);
  // After each frame, with its selection's `stats` and whether its box tests
  // ran (`tested`): measures the automatic choices over the first frames and,
  // when a measurement is complete, adds its line (also printed to stderr
  // after settings.log_prefix) and applies it to `selection` (occlusion tests
  // that cull too little are turned off).
  void afterFrame(bool tested, const selection::SelectionStats& stats, selection::SelectionSettings& selection);
  // The lines so far, each ending in a newline.
  const std::string& text() const { return text_; }

 private:
  // The settings both decisions take as given; notes the log prefix and budget.
  selection::SelectionSettings startDecision(const DatasetTileSettings& settings);

  std::string log_prefix_;
  std::uint64_t triangle_budget_ = 0;  // settings.triangle_budget, for the selection without tests
  std::string text_;
  // Automatic occlusion choice.
  bool occlusion_probe_ = false;
  std::uint64_t probe_tests_ = 0, probe_culled_ = 0;
  int probe_frames_ = 0;
  // Normal cones under the back-face probe: what they kept out of the main
  // pass over the first frames, reported once.
  int cone_frames_ = 0;
  std::uint64_t cone_triangles_ = 0, cone_drawn_triangles_ = 0;
};

}  // namespace tessera
