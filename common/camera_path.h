// Camera paths: the keyframed flights the headless client plays.
//
// File format (text, UTF-8, one keyframe per line; '#' starts a comment):
//
//   # time_s  eye_x eye_y eye_z  target_x target_y target_z  up_x up_y up_z  fov_y_deg
//   0.0   -80 -60 25   0 0 5   0 0 1   50
//   4.0   ...
//
// Eleven numbers per line: the time in seconds (strictly increasing), the eye
// and the point looked at in world metres, the up direction (need not be unit
// length, must not be parallel to target - eye) and the vertical field of view
// of the whole wall in degrees (0 < fov < 180). No number may exceed 1e12 in
// magnitude (metres or seconds). Between keyframes the eye and
// target follow a Catmull-Rom spline through the keyframes, up and fov are
// interpolated linearly. A path needs at least one keyframe.
#pragma once

#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/camera.h"

namespace tessera {

struct Keyframe {
  double time_s = 0.0;
  glm::dvec3 eye{0.0}, target{0.0, 0.0, -1.0}, up{0.0, 1.0, 0.0};
  double fov_y_deg = 50.0;
};

class CameraPath {
 public:
  // Throws ConfigError naming `source` and the line for malformed input.
  static CameraPath parse(const std::string& text, const std::string& source);
  static CameraPath load(const std::string& path);
  // A path of generated keyframes (e.g. common/camera_fit.h's orbit), held to
  // the rules a parsed file obeys: the numbers finite and within +-1e12,
  // times increasing, the fov, eye, target and up as above. Throws
  // ConfigError naming `source` and the keyframe's index otherwise. A path
  // written with toText() parses back to exactly these keyframes.
  static CameraPath fromKeyframes(std::vector<Keyframe> keys, const std::string& source);

  const std::vector<Keyframe>& keyframes() const { return keys_; }
  double durationS() const { return keys_.empty() ? 0.0 : keys_.back().time_s - keys_.front().time_s; }
  // Camera at time t (clamped to the path), with the given depth range.
  Camera sample(double t_s, double near_m, double far_m) const;
  // The time of frame k when the path is played at rate_hz: t0 + k / rate.
  // The client and the reference renderer both sample frames through this,
  // so a wall's capture of frame k and the reference image share a camera.
  double frameTime(int k, double rate_hz) const;
  // The file form: every number with 17 significant digits, so that it
  // parses back to the same doubles.
  std::string toText() const;
  // Writes toText() to `file` whole or not at all (a temporary file renamed
  // over it). Returns false and sets `error`, naming the file and the
  // system's reason, when it cannot.
  bool save(const std::string& file, std::string& error) const;

 private:
  std::vector<Keyframe> keys_;
};

}  // namespace tessera
