// The per-tile choices of a dataset tile (dataset_choices.h). Cost: one pass
// over the hierarchy's nodes when deciding; a few additions a frame while
// the first frames are measured.
#include "server/dataset_choices.h"

#include <algorithm>

#include <cstdio>

#include "ooc/geometry_cache.h"

namespace tessera {
namespace {

std::string mib(std::uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.0f MiB", static_cast<double>(bytes) / (1 << 20));
  return text;
}

// Frames over which the automatic occlusion choice (and the normal cones'
// report) is measured.
constexpr int kOcclusionProbeFrames = 24;
// Occlusion tests stay on when they cull at least this share of the nodes
// they test (fewer: the tests cost more than the triangles they save).
constexpr double kOcclusionKeepShare = 0.05;

// What settings.cone_culling comes to for this dataset and back-face mode.
enum class ConeChoice { kNone, kCull, kMainPassOnly };

ConeChoice chooseCones(const DatasetTileSettings& settings, const dataset::Hierarchy& h, std::string& why) {
  std::size_t leaves = 0, narrow = 0;
  for (const dataset::NodeRecord& n : h.nodes) {
    if (n.child_count != 0 || n.level_count == 0) continue;
    ++leaves;
    if (n.cone_cos > 0.0f) ++narrow;
  }
  const std::string count =
      std::to_string(narrow) + " of " + std::to_string(leaves) + " leaves have a normal cone under 90 degrees";
  switch (settings.cone_culling) {
    case AutoSwitch::kOn:
      why = "on: as asked (one-sided data; " + count + ")";
      return ConeChoice::kCull;
    case AutoSwitch::kOff:
      why = "off: as asked";
      return ConeChoice::kNone;
    case AutoSwitch::kAuto:
      break;
  }
  if (narrow == 0) {
    why = "off: none of the " + std::to_string(leaves) + " leaves has a normal cone under 90 degrees";
    return ConeChoice::kNone;
  }
  switch (settings.back_faces) {
    case BackFaces::kDraw:
      why = "off: back faces are drawn (" + count + ")";
      return ConeChoice::kNone;
    case BackFaces::kCull:
      why = "on: back faces are culled, so a leaf facing away draws nothing (" + count + ")";
      return ConeChoice::kCull;
    case BackFaces::kAuto:
      break;
  }
  why =
      "with the back-face probe: leaves facing away skip the main pass, which culls back faces, and stay in "
      "the back pass (" +
      count + ")";
  return ConeChoice::kMainPassOnly;
}

// Whether every leaf's finest level fits the budgets at once, each charged
// `leaf_bytes` (the GPU arena too when `gpu_bytes` is not 0).
template <typename LeafBytes>
bool lodFitsEverything(const DatasetTileSettings& settings, const dataset::Hierarchy& h, std::uint64_t gpu_bytes,
                       const char* charged_as, LeafBytes&& leaf_bytes, std::string& why) {
  std::uint64_t bytes = 0;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    if (h.nodes[n].child_count == 0 && h.nodes[n].level_count > 0) bytes += leaf_bytes(ooc::LevelKey{n, 0});
  }
  const std::uint64_t count_budget = h.isPoints() ? settings.point_budget : settings.triangle_budget;
  const bool fits = bytes <= settings.cache_bytes && (gpu_bytes == 0 || bytes <= gpu_bytes) &&
                    (count_budget == 0 || h.total_triangles <= count_budget);
  why = "the finest levels (" + std::to_string(h.total_triangles) + (h.isPoints() ? " points, " : " triangles, ") +
        mib(bytes) + " " + charged_as + ") " + (fits ? "fit" : "do not fit") + " the cache (" +
        mib(settings.cache_bytes) + ")" + (gpu_bytes ? " and arena (" + mib(gpu_bytes) + ")" : "") +
        (count_budget ? std::string(" and the ") + (h.isPoints() ? "point" : "triangle") + " budget (" +
                            std::to_string(count_budget) + ")"
                      : std::string());
  return fits;
}

// The levels-of-detail line and choice.
bool decideLod(const DatasetTileSettings& settings, bool fits, const std::string& why, std::string& text) {
  const bool lod = settings.lod == AutoSwitch::kOn || (settings.lod == AutoSwitch::kAuto && !fits);
  text += std::string("levels of detail ") + (lod ? "on" : "off") + ": " +
          (settings.lod == AutoSwitch::kAuto ? why : "as asked") +
          (lod ? ", error bound " + std::to_string(settings.threshold_px) + " px" : "") + "\n";
  return lod;
}

std::string prefetchLine(const DatasetTileSettings& settings, bool arena) {
  return std::string("prefetching ") + (settings.prefetch ? "on (" : "off") +
         (settings.prefetch
              ? std::string(settings.predictor == selection::PredictorKind::kQuadratic ? "quadratic" : "linear") +
                    " prediction " + std::to_string(settings.prefetch_frames_ahead) + " frames ahead, " +
                    mib(settings.prefetch_bytes_per_frame) + " per frame)"
              : "") +
         "; cache " + mib(settings.cache_bytes) + (arena ? ", GPU arena " + mib(settings.gpu_bytes) : "") + "\n";
}

}  // namespace

selection::SelectionSettings DatasetChoices::startDecision(const DatasetTileSettings& settings) {
  log_prefix_ = settings.log_prefix;
  triangle_budget_ = settings.triangle_budget;
  selection::SelectionSettings s;
  s.threshold_px = settings.threshold_px;
  s.triangle_budget = settings.triangle_budget;
  s.coarse_share = settings.coarse_share;
  s.stop_at_budget = settings.stop_at_budget;
  return s;
}

selection::SelectionSettings DatasetChoices::decide(const DatasetTileSettings& settings, const dataset::Hierarchy& h) {
  selection::SelectionSettings s = startDecision(settings);
  std::string cone_why;
  const ConeChoice cone = chooseCones(settings, h, cone_why);
  s.cone_culling = cone == ConeChoice::kCull;
  s.cone_marking = cone == ConeChoice::kMainPassOnly;
  std::string why;
  const bool fits = lodFitsEverything(
      settings, h, settings.gpu_bytes, "decoded", [&h](ooc::LevelKey k) { return ooc::residentChargeBytes(h, k); },
      why);
  s.lod = decideLod(settings, fits, why, text_);
  if (settings.approximate_only) {
    s.visibility = selection::VisibilityMode::kApproximate;
    char share[32];
    std::snprintf(share, sizeof share, "%.2f", settings.coarse_share);
    text_ += "visibility approximate (PLP, triangle budget " + std::to_string(settings.triangle_budget) +
             ", a share of " + share +
             " of it for the coarsest levels of what the rest leaves out): as "
             "asked; occlusion is estimated, not tested\n";
    if (settings.stop_at_budget) {
      text_ +=
          "front: in mean ray contribution order, stopped at the first node over the budget "
          "(--inject-weak-front stop, a testing aid)\n";
    }
  } else if (settings.occlusion == AutoSwitch::kOff) {
    s.visibility = selection::VisibilityMode::kAll;
    text_ += "visibility: frustum culling only, as asked\n";
  } else {
    s.visibility = selection::VisibilityMode::kConservative;
    if (s.triangle_budget == 0) s.triangle_budget = settings.cplp_seed_triangles;
    occlusion_probe_ = settings.occlusion == AutoSwitch::kAuto;
    text_ += std::string("visibility conservative (cPLP: ") + std::to_string(s.triangle_budget) +
             " triangles by priority, then " + boxTestMethodName(settings.box_test) + " box tests in batches of " +
             std::to_string(settings.box_batch) + ")" +
             (occlusion_probe_ ? ": kept if the tests cull at least 5% of the nodes they test over the first " +
                                     std::to_string(kOcclusionProbeFrames) + " frames"
                               : ": as asked") +
             "\n";
  }
  text_ += "normal-cone culling " + cone_why + "\n";
  text_ += backFacesChoice(settings.back_faces) + "\n";
  text_ += prefetchLine(settings, true);
  return s;
}

selection::SelectionSettings DatasetChoices::decideTraced(
    const DatasetTileSettings& settings, const dataset::Hierarchy& h,
    const std::function<std::uint64_t(ooc::LevelKey)>& level_bytes) {
  selection::SelectionSettings s = startDecision(settings);
  std::string why;
  const bool fits = lodFitsEverything(settings, h, 0, "as ray-traced scenes at most", level_bytes, why);
  s.lod = decideLod(settings, fits, why, text_);
  if (settings.approximate_only) {
    s.visibility = selection::VisibilityMode::kApproximate;
    text_ += "visibility approximate (PLP, triangle budget " + std::to_string(settings.triangle_budget) +
             "): as asked; no occlusion tests, which rays make needless\n";
  } else {
    s.visibility = selection::VisibilityMode::kAll;
    text_ +=
        "visibility: frustum culling only; no occlusion culling (PLP, cPLP): each ray stops at its nearest "
        "surface, so hidden levels cost only their share of the top-level BVH\n";
  }
  // Normal cones only where a leaf facing away would draw nothing.
  s.cone_culling = settings.cone_culling == AutoSwitch::kOn ||
                   (settings.cone_culling == AutoSwitch::kAuto && settings.back_faces == BackFaces::kCull);
  text_ += std::string("normal-cone culling ") + (s.cone_culling ? "on" : "off") + ": " +
           (settings.cone_culling != AutoSwitch::kAuto ? "as asked"
            : s.cone_culling                           ? "back faces are culled, so a leaf facing away draws nothing"
                                                       : "back faces may be drawn") +
           "\n";
  text_ += wholeTileBackFacesChoice(settings.back_faces) + "\n";
  text_ += prefetchLine(settings, false);
  return s;
}

selection::SelectionSettings DatasetChoices::decidePoints(const DatasetTileSettings& settings,
                                                          const dataset::Hierarchy& h, std::uint64_t gpu_bytes) {
  selection::SelectionSettings s = startDecision(settings);
  std::string why;
  const bool fits = lodFitsEverything(
      settings, h, gpu_bytes, "as splats", [&h](ooc::LevelKey k) { return ooc::residentChargeBytes(h, k); }, why);
  s.lod = decideLod(settings, fits, why, text_);
  s.visibility = selection::VisibilityMode::kAll;
  if (settings.point_budget > 0) {
    text_ += "point budget " + std::to_string(settings.point_budget) +
             (s.lod ? " per tile and frame: a frame over it is drawn at the smallest larger error threshold that fits "
                      "(within 10%), each tile on its own\n"
                    : ": not applied, levels of detail are off\n");
  }
  text_ +=
      "visibility: frustum culling only; no occlusion culling (PLP, cPLP): splats are not tested against the "
      "depth buffer\n";
  s.cone_culling = false;
  text_ += "normal-cone culling off: splats are drawn from both sides\n";
  text_ += prefetchLine(settings, true);
  return s;
}

void DatasetChoices::afterFrame(bool tested, const selection::SelectionStats& st,
                                selection::SelectionSettings& selection) {
  if (tested && occlusion_probe_) {
    probe_tests_ += st.occlusion_tests;
    probe_culled_ += st.culled_occlusion;
    if (++probe_frames_ == kOcclusionProbeFrames) {
      occlusion_probe_ = false;
      const double share = probe_tests_ ? static_cast<double>(probe_culled_) / probe_tests_ : 0.0;
      char line[256];
      const bool keep = share >= kOcclusionKeepShare;
      std::snprintf(line, sizeof line,
                    "occlusion tests %s: over %d frames they culled %llu of %llu tested nodes (%.1f%%)\n",
                    keep ? "kept" : "turned off", kOcclusionProbeFrames, static_cast<unsigned long long>(probe_culled_),
                    static_cast<unsigned long long>(probe_tests_), 100.0 * share);
      text_ += line;
      std::fprintf(stderr, "%s%s", log_prefix_.c_str(), line);
      if (!keep) {
        selection.visibility = selection::VisibilityMode::kAll;
        selection.triangle_budget = triangle_budget_;
      }
    }
  }
  if (selection.cone_marking && cone_frames_ < kOcclusionProbeFrames) {
    cone_triangles_ += st.triangles_marked_cone;
    cone_drawn_triangles_ += st.triangles_drawn;
    if (++cone_frames_ == kOcclusionProbeFrames) {
      char line[256];
      std::snprintf(line, sizeof line,
                    "normal-cone culling: over %d frames %llu of %llu selected triangles (%.1f%%) were in leaves "
                    "facing away, left out of the main pass\n",
                    kOcclusionProbeFrames, static_cast<unsigned long long>(cone_triangles_),
                    static_cast<unsigned long long>(cone_drawn_triangles_),
                    cone_drawn_triangles_
                        ? 100.0 * static_cast<double>(cone_triangles_) / static_cast<double>(cone_drawn_triangles_)
                        : 0.0);
      text_ += line;
      std::fprintf(stderr, "%s%s", log_prefix_.c_str(), line);
    }
  }
}

selection::SelectionSettings restSelection(selection::SelectionSettings moving, selection::VisibilityMode conservative,
                                           std::uint64_t cplp_seed_triangles) {
  if (moving.visibility == selection::VisibilityMode::kApproximate) {
    moving.visibility = conservative;
    moving.triangle_budget = cplp_seed_triangles;  // kConservative's first phase; kAll has none
  }
  moving.coarse_share = 0.0;
  moving.stop_at_budget = false;
  moving.lod = false;
  return moving;
}

bool exactSelection(const selection::SelectionSettings& s) {
  // kConservative's budget only orders its first phase; the tests draw the rest.
  return !s.lod && s.visibility != selection::VisibilityMode::kApproximate;
}

FrameSelection::FrameSelection(selection::SelectionSettings& settings, const FrameRest& rest, double error_px,
                               selection::VisibilityMode conservative, std::uint64_t cplp_seed_triangles)
    : settings_(settings), rest_(rest.rest) {
  if (error_px > 0.0) settings_.threshold_px = error_px;
  moving_ = settings_;
  if (rest_) settings_ = restSelection(moving_, conservative, cplp_seed_triangles);
}

double FrameSelection::waitMs(double wait_ms) const { return rest_ ? std::max(wait_ms, kRestFrameWaitMs) : wait_ms; }

bool FrameSelection::end(std::uint64_t stalls, RestProgress& progress, proto::FrameStats& stats) {
  const bool exact = exactSelection(settings_) && stalls == 0;
  stats.lod_px = settings_.lod ? static_cast<float>(settings_.threshold_px) : 0.0f;
  if (exact) stats.refine |= proto::kRefineExact;
  progress.frameDrawn(rest_, exact, stalls);
  settings_ = moving_;
  return exact;
}

}  // namespace tessera
