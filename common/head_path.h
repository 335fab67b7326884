// Head paths: a tracked viewer's head recorded over time, replayed by the
// client with each camera (tests, demonstrations, a recorded session).
//
// File format (text, one sample per line; '#' starts a comment):
//
//   # time_s  x y z  [qw qx qy qz]
//   0.0   0.0 1.6 2.5
//   4.0   0.6 1.5 1.8   0.966 0 0.259 0
//
// The time in seconds (strictly increasing; the same clock as the camera
// path's, so a head sample and a camera of the same time go together), the
// head's position in the wall file's frame (metres, within +-1e4), and
// optionally its orientation there as a quaternion (normalized on reading;
// the identity when absent: the head's right is the frame's +X). Between
// samples the position is interpolated linearly and the orientation by
// slerp; before the first and after the last, held.
#pragma once

#include <string>
#include <vector>

#include "common/camera.h"

namespace tessera {

struct HeadSample {
  double time_s = 0.0;
  HeadPose pose;
};

class HeadPath {
 public:
  // Throws ConfigError naming `source` and the line for malformed input.
  static HeadPath parse(const std::string& text, const std::string& source);
  static HeadPath load(const std::string& path);

  const std::vector<HeadSample>& samples() const { return samples_; }
  HeadPose sample(double t_s) const;

 private:
  std::vector<HeadSample> samples_;
};

// One head pose from text as a tracker bridge sends it, "x y z" or
// "x y z qw qx qy qz" (the numbers as in a head path). False with `error`
// for anything else.
bool parseHeadPose(const std::string& text, HeadPose& pose, std::string& error);

}  // namespace tessera
