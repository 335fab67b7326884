// Holding the wall at a frame rate (tessera-server --target-fps) by the
// screen-space error threshold of the levels of detail: after each frame
// drawn for a moving camera, the wall's work time of that frame (the slowest
// tile's, agreed on in the frame collective) sets the threshold of the next.
// Every rank feeds the same figures in the same order, so every tile draws
// each frame with the same threshold, chosen from the whole wall's pixel
// density: seams never disagree (DESIGN invariant 1).
//
// The update is multiplicative: a frame that took r times the time allowed
// scales the threshold by r (the cost of a frame falls about as the
// threshold rises: triangles drawn go as its inverse square for surfaces seen
// whole, as its inverse for a scene deep in view), each step between 0.7 and
// 1.5 times, on the mean of the last two frames, with no change while the
// frame time is within 10% of the time allowed. Pure; any thread.
#pragma once

namespace tessera {

class FrameRateTarget {
 public:
  // The threshold starts at `start_px` and stays within [min_px, max_px].
  // `work_ms` is the time each frame may take, less what the swap needs.
  FrameRateTarget(double work_ms, double start_px, double min_px, double max_px);

  // The threshold for the next frame, pixels.
  double thresholdPx() const { return threshold_px_; }
  // After a frame for a moving camera: the slowest tile's work time of it.
  void frameDone(double wall_work_ms);

 private:
  double work_ms_, min_px_, max_px_;
  double threshold_px_;
  double last_ms_ = -1.0;  // the frame before, -1: none yet
};

}  // namespace tessera
