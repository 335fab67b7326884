// Camera prediction for prefetching: where the viewer will be in the next
// frames, from the last cameras and the times they were shown. Two
// predictors: linear extrapolation of position and orientation at their last
// linear and angular speeds (iWalk, seeds/000 ch. 4.5), and the quadratic
// predictor of Guthe et al. (seeds/001 sec. 6.3, eqs. 5-10) that extrapolates
// the velocity of the position and of the view direction from the last three
// frames.
#pragma once

#include <cstddef>
#include <deque>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/camera.h"

namespace tessera::selection {

// A camera and the time it was shown, in seconds on any steady clock.
struct CameraSample {
  double time_s = 0.0;
  Camera camera;
};

enum class PredictorKind {
  kLinear,     // last two samples; needs 2
  kQuadratic,  // last three samples; needs 3 (falls back to kLinear with 2)
};

// Linear: position p1 + (t - t1) (p1 - p0) / (t1 - t0); orientation q1 turned
// further about the axis of q1 q0^-1 by the same angle per second. Exact for
// motion at constant velocity and constant angular velocity (turns under
// 180 degrees between the samples). Requires t1 > t0. Fov, near and far are
// the last sample's.
Camera predictLinear(const CameraSample& s0, const CameraSample& s1, double time_s);

// Quadratic (eqs. 7-10): with v_j = (P_j - P_{j-1}) / (t_j - t_{j-1}),
//   P = P_2 + (t - t_2) (2 v_2 - v_1),
// and the same for the view direction d, which is then normalised (eq. 10).
// The up vector is extrapolated alike and made perpendicular to d; when an
// extrapolated vector degenerates the last one is kept. Exact for a position
// at constant acceleration when the three samples and the predicted time are
// equally spaced (the paper assumes the next interval is the mean of the last
// two, see nextFrameTime()). Requires t0 < t1 < t2.
Camera predictQuadratic(const CameraSample& s0, const CameraSample& s1, const CameraSample& s2, double time_s);

// Keeps the last three samples and predicts from them. Not thread-safe: the
// look-ahead thread owns its predictor and feeds it copies of the cameras.
class CameraPredictor {
 public:
  // Adds the camera shown at `time_s`. A sample not later than the last one
  // replaces it (a repeated frame time).
  void add(const CameraSample& sample);
  void clear() { samples_.clear(); }
  std::size_t size() const { return samples_.size(); }

  // The expected time of the next frame: t2 + (t2 - t0) / 2 with three
  // samples (Guthe et al.), t1 + (t1 - t0) with two, the last time with one.
  double nextFrameTime() const;

  // The cameras of the next `frames` frames, one frame interval apart
  // (nextFrameTime() - last time), each predicted from the three (or two)
  // before it, predictions included: for samples equally spaced in time this
  // is exact frame after frame for constant velocity (both kinds) and
  // constant acceleration (kQuadratic). With one sample, `frames` copies of
  // it; with none, nothing.
  std::vector<CameraSample> predict(PredictorKind kind, int frames) const;

 private:
  std::deque<CameraSample> samples_;
};

}  // namespace tessera::selection
