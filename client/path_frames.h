// Which cameras a headless run sends: a camera path sampled at a fixed rate.
// Frame k (0-based) is the camera at t0 + k/rate, where t0 is the first
// keyframe's time; its seq is k+1 (seq 0 means "no camera").
#pragma once

#include <cstdint>
#include <vector>

#include "common/camera.h"
#include "common/camera_path.h"

namespace tessera::client {

// floor(duration * rate) + 1 frames (the path's end included when the
// duration is a whole number of periods), capped by `max_frames` when it is
// > 0. `rate_hz` > 0. A one-keyframe path has one frame.
int pathFrameCount(const CameraPath& path, double rate_hz, int max_frames);

// Time in seconds on the path's clock of frame `k`.
double pathFrameTime(const CameraPath& path, int k, double rate_hz);

// path.sample(pathFrameTime(k), near_m, far_m).
Camera pathFrameCamera(const CameraPath& path, int k, double rate_hz, double near_m, double far_m);

constexpr std::uint64_t pathFrameSeq(int k) { return static_cast<std::uint64_t>(k) + 1; }

// proto::kCameraCapture when `k` is listed in `capture_frames`, or is the last
// of `frame_count` frames and `capture_last` is set; otherwise 0.
std::uint32_t pathFrameFlags(int k, int frame_count, const std::vector<int>& capture_frames, bool capture_last);

}  // namespace tessera::client
