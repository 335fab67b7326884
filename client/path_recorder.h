// Records the interactive client's flight as a camera-path file
// (common/camera_path.h) that `--path` plays back: one keyframe per sent
// camera, at most one every `min_interval_s`, plus the last one at close().
// The target is the eye plus the view direction at the controller's focus
// distance, so orbiting and flying both come back as they were seen.
//
// Each keyframe is written and flushed as one line, so a client that is
// killed leaves a valid path of what was flown so far. One thread.
#pragma once

#include <cstdio>
#include <string>

#include "common/camera.h"

namespace tessera::client {

class PathRecorder {
 public:
  PathRecorder() = default;
  ~PathRecorder();
  PathRecorder(const PathRecorder&) = delete;
  PathRecorder& operator=(const PathRecorder&) = delete;

  // Creates `path` (replacing it) and writes the header comment.
  bool open(const std::string& path, double min_interval_s, std::string& error);
  // Offers the camera shown `time_s` after the start (non-decreasing).
  void add(double time_s, const Camera& camera, double focus_distance_m);
  // Writes the last offered camera if it was held back, and closes.
  bool close(std::string& error);
  bool isOpen() const { return file_ != nullptr; }
  int keyframes() const { return keyframes_; }

 private:
  void write(double time_s, const Camera& camera, double focus_distance_m);

  std::FILE* file_ = nullptr;
  std::string path_;
  double min_interval_s_ = 0.1;
  double last_written_s_ = -1.0;
  int keyframes_ = 0;
  bool failed_ = false;
  bool held_ = false;  // an offered camera not written yet
  double held_time_s_ = 0.0;
  Camera held_camera_;
  double held_focus_m_ = 1.0;
};

}  // namespace tessera::client
