// Camera predictors for prefetching: linear extrapolation of the last linear
// and angular velocity (seeds/000 ch. 4.5) and Guthe et al.'s quadratic
// predictor of position and view direction (seeds/001 sec. 6.3, eqs. 5-10).
// Cost: O(1) per predicted frame.
#include "selection/camera_predictor.h"

#include <cassert>
#include <cmath>
#include <initializer_list>

#include <glm/geometric.hpp>

namespace tessera::selection {
namespace {

// Builds the orientation whose -Z is `forward` and whose +Y is `up` made
// perpendicular to it (both world directions).
glm::dquat orientationFrom(const glm::dvec3& forward, const glm::dvec3& up) {
  const glm::dvec3 f = glm::normalize(forward);
  const glm::dvec3 r = glm::normalize(glm::cross(f, up));
  const glm::dvec3 u = glm::cross(r, f);
  return glm::normalize(glm::quat_cast(glm::dmat3(r, u, -f)));
}

// v2 + (t - t2) (2 (v2 - v1)/(t2 - t1) - (v1 - v0)/(t1 - t0)): eq. 7 for any vector.
glm::dvec3 extrapolate(const glm::dvec3& v0, const glm::dvec3& v1, const glm::dvec3& v2, double t0, double t1,
                       double t2, double t) {
  return v2 + (t - t2) * (2.0 * (v2 - v1) / (t2 - t1) - (v1 - v0) / (t1 - t0));
}

}  // namespace

Camera predictLinear(const CameraSample& s0, const CameraSample& s1, double time_s) {
  const double dt = s1.time_s - s0.time_s;
  assert(dt > 0.0 && "samples must be in time order");
  const double k = (time_s - s1.time_s) / dt;
  Camera c = s1.camera;
  c.position = s1.camera.position + k * (s1.camera.position - s0.camera.position);
  const glm::dquat q0 = glm::normalize(s0.camera.orientation), q1 = glm::normalize(s1.camera.orientation);
  glm::dquat step = q1 * glm::conjugate(q0);  // world-frame turn from sample 0 to sample 1
  if (step.w < 0.0) step = -step;             // the shorter way round
  const double half = std::acos(std::min(1.0, step.w));
  const double s = std::sqrt(std::max(0.0, 1.0 - step.w * step.w));
  if (s > 1e-15) {
    const glm::dvec3 axis = glm::dvec3(step.x, step.y, step.z) / s;
    c.orientation = glm::normalize(glm::angleAxis(2.0 * half * k, axis) * q1);
  }
  return c;
}

Camera predictQuadratic(const CameraSample& s0, const CameraSample& s1, const CameraSample& s2, double time_s) {
  const double t0 = s0.time_s, t1 = s1.time_s, t2 = s2.time_s;
  assert(t0 < t1 && t1 < t2 && "samples must be in time order");
  Camera c = s2.camera;
  c.position = extrapolate(s0.camera.position, s1.camera.position, s2.camera.position, t0, t1, t2, time_s);
  const glm::dvec3 d = extrapolate(s0.camera.forward(), s1.camera.forward(), s2.camera.forward(), t0, t1, t2, time_s);
  const glm::dvec3 up = extrapolate(s0.camera.up(), s1.camera.up(), s2.camera.up(), t0, t1, t2, time_s);
  const double d_len = glm::length(d);
  if (!(d_len > 1e-9)) return c;  // the direction cannot be extrapolated: keep the last
  const glm::dvec3 f = d / d_len;
  // Up: the extrapolated one, else the last one, else (the view turned onto
  // the last up) the last backward direction, each made perpendicular to f.
  for (const glm::dvec3& candidate : {up, s2.camera.up(), -s2.camera.forward()}) {
    const glm::dvec3 u = candidate - glm::dot(candidate, f) * f;
    if (glm::length(u) > 1e-9) {
      c.orientation = orientationFrom(f, u);
      return c;
    }
  }
  c.orientation = orientationFrom(f, glm::dvec3(0.0, 0.0, 1.0));  // unreachable: f cannot be parallel to all three
  return c;
}

void CameraPredictor::add(const CameraSample& sample) {
  if (!samples_.empty() && !(sample.time_s > samples_.back().time_s)) samples_.pop_back();
  samples_.push_back(sample);
  while (samples_.size() > 3) samples_.pop_front();
}

double CameraPredictor::nextFrameTime() const {
  const std::size_t n = samples_.size();
  if (n == 0) return 0.0;
  if (n == 1) return samples_[0].time_s;
  if (n == 2) return samples_[1].time_s + (samples_[1].time_s - samples_[0].time_s);
  return samples_[2].time_s + (samples_[2].time_s - samples_[0].time_s) / 2.0;
}

std::vector<CameraSample> CameraPredictor::predict(PredictorKind kind, int frames) const {
  std::vector<CameraSample> out;
  if (samples_.empty() || frames <= 0) return out;
  if (samples_.size() == 1) return std::vector<CameraSample>(static_cast<std::size_t>(frames), samples_[0]);
  const double step = nextFrameTime() - samples_.back().time_s;
  std::deque<CameraSample> window = samples_;
  for (int k = 0; k < frames; ++k) {
    const double t = window.back().time_s + step;
    const std::size_t n = window.size();
    CameraSample next{t, {}};
    if (kind == PredictorKind::kQuadratic && n >= 3) {
      next.camera = predictQuadratic(window[n - 3], window[n - 2], window[n - 1], t);
    } else {
      next.camera = predictLinear(window[n - 2], window[n - 1], t);
    }
    out.push_back(next);
    window.push_back(next);
    if (window.size() > 3) window.pop_front();
  }
  return out;
}

}  // namespace tessera::selection
