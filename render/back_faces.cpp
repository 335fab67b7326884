// The back-face modes' names and report lines, and kAuto's rule for renderers
// whose probe covers the whole tile (back_faces.h, WholeTileBackFaces): the GL
// back pass's thresholds and calm frames, with whole-tile probes on a
// schedule instead of slices of the geometry. Cost: none of its own; a probe
// frame that shows back faces culled and finds some is drawn twice.
#include "render/back_faces.h"

#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

namespace tessera {

void WholeTileBackFaces::set(BackFaces mode, std::uint64_t tile_pixels) {
  mode_ = mode;
  found_pixels_ = static_cast<std::uint64_t>(kBackFaceVisibleShare * static_cast<double>(tile_pixels));
  frame_ = 0;
  calm_left_ = 0;
}

BackFaceFrame WholeTileBackFaces::endFrame(bool probed, std::uint64_t pixels) {
  BackFaceFrame f;
  if (probed) {
    f.back_pass = true;
    f.whole = true;
    f.shown = shows();
    f.pixels = pixels;
    f.found = pixels > found_pixels_;
    if (f.found) {
      calm_left_ = kBackFaceCalmFrames;
    } else if (calm_left_ > 0) {
      --calm_left_;
    }
  }
  ++frame_;
  return f;
}

const char* backFacesName(BackFaces mode) {
  switch (mode) {
    case BackFaces::kDraw:
      return "draw";
    case BackFaces::kCull:
      return "cull";
    case BackFaces::kAuto:
      return "auto";
  }
  return "unknown";
}

std::optional<BackFaces> parseBackFaces(std::string_view name) {
  for (BackFaces m : {BackFaces::kDraw, BackFaces::kCull, BackFaces::kAuto}) {
    if (name == backFacesName(m)) return m;
  }
  return std::nullopt;
}

namespace {

// The line of a mode other than kAuto, or kAuto's: its threshold, how the
// renderer's probes count (`probes`), its calm frames.
std::string choiceLine(BackFaces mode, const std::string& probes) {
  switch (mode) {
    case BackFaces::kDraw:
      return "back faces drawn: as asked";
    case BackFaces::kCull:
      return "back faces culled: as asked (closed surfaces seen from outside)";
    case BackFaces::kAuto:
      break;
  }
  char line[320];
  std::snprintf(line, sizeof line,
                "back faces culled while probes find them nearest in at most %.2f%% of the tile's pixels (%s); drawn "
                "on every frame for %d frames after a probe finds more",
                100.0 * kBackFaceVisibleShare, probes.c_str(), kBackFaceCalmFrames);
  return line;
}

}  // namespace

std::string backFacesChoice(BackFaces mode) {
  return choiceLine(mode, "a back pass counts them: everything on frame 0, then one slice of " +
                              std::to_string(kBackFaceProbeSlices) + " a frame");
}

std::string wholeTileBackFacesChoice(BackFaces mode) {
  return choiceLine(mode, "a probe counts them over the whole tile as it traces the frame: on frame 0, then every " +
                              std::to_string(kBackFaceProbeSlices) + "th frame");
}

}  // namespace tessera
