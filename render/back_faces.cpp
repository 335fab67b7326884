// kAuto's rule for renderers whose probe covers the whole tile (back_faces.h,
// WholeTileBackFaces): the GL back pass's thresholds and calm frames, with
// whole-tile probes on a schedule instead of slices of the geometry. Cost:
// none of its own; a probe frame that shows back faces culled and finds some
// is drawn twice.
#include "render/back_faces.h"

#include <cstdio>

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

std::string wholeTileBackFacesChoice(BackFaces mode) {
  if (mode != BackFaces::kAuto) return backFacesChoice(mode);
  char line[320];
  std::snprintf(line, sizeof line,
                "back faces culled while probes find them nearest in at most %.2f%% of the tile's pixels (a probe "
                "traces both sides and counts them over the whole tile: on frame 0, then every %dth frame); drawn "
                "on every frame for %d frames after a probe finds more",
                100.0 * kBackFaceVisibleShare, kBackFaceProbeSlices, kBackFaceCalmFrames);
  return line;
}

}  // namespace tessera
