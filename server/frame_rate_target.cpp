// The frame-rate target's threshold (frame_rate_target.h). Cost: O(1) a frame.
#include "server/frame_rate_target.h"

#include <algorithm>
#include <cassert>

namespace tessera {

namespace {
constexpr double kSlowest = 0.7, kFastest = 1.5;  // bounds of one step's factor
constexpr double kDeadBand = 0.1;                 // no change within 10% of the time allowed
}  // namespace

FrameRateTarget::FrameRateTarget(double work_ms, double start_px, double min_px, double max_px)
    : work_ms_(work_ms), min_px_(min_px), max_px_(max_px), threshold_px_(std::clamp(start_px, min_px, max_px)) {
  assert(work_ms > 0.0 && min_px > 0.0 && min_px <= max_px);
}

void FrameRateTarget::frameDone(double wall_work_ms) {
  const double smoothed = last_ms_ < 0.0 ? wall_work_ms : 0.5 * (last_ms_ + wall_work_ms);
  last_ms_ = wall_work_ms;
  const double ratio = smoothed / work_ms_;
  if (ratio >= 1.0 - kDeadBand && ratio <= 1.0 + kDeadBand) return;
  threshold_px_ = std::clamp(threshold_px_ * std::clamp(ratio, kSlowest, kFastest), min_px_, max_px_);
}

}  // namespace tessera
