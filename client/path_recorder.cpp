// Path recording (path_recorder.h): fixed-point text, times to the
// nanosecond, positions to the micrometre, the field of view in degrees;
// one fflush per keyframe.
#include "client/path_recorder.h"

#include <cerrno>
#include <cmath>
#include <cstring>

#include "client/closed_file.h"

namespace tessera::client {

PathRecorder::~PathRecorder() {
  if (file_ != nullptr) std::fclose(file_);
}

bool PathRecorder::open(const std::string& path, double min_interval_s, std::string& error) {
  path_ = path;
  min_interval_s_ = min_interval_s;
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    error = "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  std::fprintf(file_,
               "# Recorded by tessera-client --record-path; play it with --path.\n"
               "# time_s  eye_x eye_y eye_z  target_x target_y target_z  up_x up_y up_z  fov_y_deg\n");
  failed_ = std::fflush(file_) != 0;
  return true;
}

void PathRecorder::write(double time_s, const Camera& camera, double focus_distance_m) {
  const glm::dvec3 eye = camera.position;
  const glm::dvec3 target = eye + camera.forward() * std::max(focus_distance_m, 1e-3);
  const glm::dvec3 up = camera.up();
  const double fov_deg = camera.fov_y_rad * 180.0 / 3.14159265358979323846;
  if (std::fprintf(file_, "%.9f  %.6f %.6f %.6f  %.6f %.6f %.6f  %.6f %.6f %.6f  %.6f\n", time_s, eye.x, eye.y, eye.z,
                   target.x, target.y, target.z, up.x, up.y, up.z, fov_deg) < 0 ||
      std::fflush(file_) != 0) {
    failed_ = true;
  }
  last_written_s_ = time_s;
  ++keyframes_;
}

void PathRecorder::add(double time_s, const Camera& camera, double focus_distance_m) {
  if (file_ == nullptr) return;
  // Times must increase strictly in a path file: at the printed precision.
  if (keyframes_ == 0 || time_s - last_written_s_ >= std::max(min_interval_s_, 1e-5)) {
    write(time_s, camera, focus_distance_m);
    held_ = false;
    return;
  }
  held_ = true;
  held_time_s_ = time_s, held_camera_ = camera, held_focus_m_ = focus_distance_m;
}

bool PathRecorder::close(std::string& error) {
  if (file_ == nullptr) {
    error = "path recording " + path_ + " was never opened";
    return false;
  }
  if (held_) {
    // Keep times strictly increasing even if the last camera came at once.
    write(std::max(held_time_s_, last_written_s_ + 1e-3), held_camera_, held_focus_m_);
    held_ = false;
  }
  return closeWrittenFile(file_, failed_, path_, error);
}

}  // namespace tessera::client
