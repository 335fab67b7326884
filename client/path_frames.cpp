// Fixed-rate sampling of a camera path for headless playback. The frame count
// carries a small epsilon so that e.g. 0.3 s at 10 Hz gives 4 frames, not 3
// (0.3 * 10 is 2.9999999999999996 in binary64). O(1) per frame.
#include "client/path_frames.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "common/protocol.h"

namespace tessera::client {

int pathFrameCount(const CameraPath& path, double rate_hz, int max_frames) {
  assert(rate_hz > 0.0);
  const double periods = std::floor(path.durationS() * rate_hz + 1e-9);
  const double count = std::min(periods + 1.0, 2147483647.0);
  int frames = static_cast<int>(count);
  if (max_frames > 0) frames = std::min(frames, max_frames);
  return frames;
}

double pathFrameTime(const CameraPath& path, int k, double rate_hz) { return path.frameTime(k, rate_hz); }

Camera pathFrameCamera(const CameraPath& path, int k, double rate_hz, double near_m, double far_m) {
  return path.sample(pathFrameTime(path, k, rate_hz), near_m, far_m);
}

std::uint32_t pathFrameFlags(int k, int frame_count, const std::vector<int>& capture_frames, bool capture_last) {
  const bool listed = std::find(capture_frames.begin(), capture_frames.end(), k) != capture_frames.end();
  const bool last = capture_last && k == frame_count - 1;
  return listed || last ? proto::kCameraCapture : 0u;
}

}  // namespace tessera::client
