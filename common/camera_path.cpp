// Camera-path files: parsing with line-numbered errors, and sampling with a
// uniform Catmull-Rom spline through eye and target
// keyframes (end control points reflected), linear up and fov. O(log keys) per sample.
#include "common/camera_path.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <glm/geometric.hpp>

#include "common/wall.h"  // ConfigError

namespace tessera {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Largest magnitude of any number in a path: the spline's arithmetic on
// coordinates, times and up vectors stays far from overflow.
constexpr double kMaxMagnitude = 1e12;

glm::dvec3 catmullRom(const glm::dvec3& p0, const glm::dvec3& p1, const glm::dvec3& p2, const glm::dvec3& p3,
                      double t) {
  const double t2 = t * t, t3 = t2 * t;
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * t3);
}

// The rules every keyframe of a path obeys, whether parsed or generated;
// `previous` is the keyframe before it (null for the first). Throws
// ConfigError starting with `where`.
void checkKeyframe(const Keyframe& k, const Keyframe* previous, const std::string& where) {
  if (previous && !(k.time_s > previous->time_s)) {
    std::ostringstream text;
    text << std::setprecision(17) << where << "time " << k.time_s << " must be greater than the previous keyframe's "
         << previous->time_s;
    throw ConfigError(text.str());
  }
  // In radians as sample() converts it, too: a tiny positive number of
  // degrees must not become 0 radians (the servers refuse such a camera).
  const double fov_rad = k.fov_y_deg * kPi / 180.0;
  if (!(k.fov_y_deg > 0.0 && k.fov_y_deg < 180.0) || !(fov_rad > 0.0 && fov_rad < kPi)) {
    throw ConfigError(where + "fov_y_deg must be in (0, 180)");
  }
  const glm::dvec3 dir = k.target - k.eye;
  if (glm::length(dir) <= 0.0) throw ConfigError(where + "eye and target coincide");
  if (glm::length(glm::cross(dir, k.up)) <= 1e-9 * glm::length(dir) * glm::length(k.up)) {
    throw ConfigError(where + "up is zero or parallel to the view direction");
  }
}

}  // namespace

CameraPath CameraPath::parse(const std::string& text, const std::string& source) {
  CameraPath path;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream fields(line);
    std::vector<double> v;
    std::string token;
    while (fields >> token) {
      char* end = nullptr;
      const double d = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0' || !std::isfinite(d)) {
        throw ConfigError(source + ":" + std::to_string(line_no) + ": \"" + token + "\" is not a finite number");
      }
      if (std::fabs(d) > kMaxMagnitude) {
        throw ConfigError(source + ":" + std::to_string(line_no) + ": \"" + token + "\" is beyond +-1e12");
      }
      v.push_back(d);
    }
    if (v.empty()) continue;
    const std::string where = source + ":" + std::to_string(line_no) + ": ";
    if (v.size() != 11) {
      throw ConfigError(where + "expected 11 numbers (time_s eye[3] target[3] up[3] fov_y_deg), found " +
                        std::to_string(v.size()));
    }
    Keyframe k;
    k.time_s = v[0];
    k.eye = {v[1], v[2], v[3]};
    k.target = {v[4], v[5], v[6]};
    k.up = {v[7], v[8], v[9]};
    k.fov_y_deg = v[10];
    checkKeyframe(k, path.keys_.empty() ? nullptr : &path.keys_.back(), where);
    path.keys_.push_back(k);
  }
  if (path.keys_.empty()) throw ConfigError(source + ": a camera path needs at least one keyframe");
  return path;
}

CameraPath CameraPath::fromKeyframes(std::vector<Keyframe> keys, const std::string& source) {
  if (keys.empty()) throw ConfigError(source + ": a camera path needs at least one keyframe");
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const Keyframe& k = keys[i];
    const std::string where = source + ": keyframe " + std::to_string(i) + ": ";
    for (double d : {k.time_s, k.eye.x, k.eye.y, k.eye.z, k.target.x, k.target.y, k.target.z, k.up.x, k.up.y, k.up.z,
                     k.fov_y_deg}) {
      if (!std::isfinite(d) || std::fabs(d) > kMaxMagnitude) {
        std::ostringstream text;
        text << std::setprecision(17) << where << d << " is not a finite number within +-1e12";
        throw ConfigError(text.str());
      }
    }
    checkKeyframe(k, i == 0 ? nullptr : &keys[i - 1], where);
  }
  CameraPath path;
  path.keys_ = std::move(keys);
  return path;
}

CameraPath CameraPath::load(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file + ": cannot open camera path");
  std::ostringstream text;
  text << in.rdbuf();
  return parse(text.str(), file);
}

Camera CameraPath::sample(double t_s, double near_m, double far_m) const {
  const std::size_t n = keys_.size();
  const Keyframe& a = keys_.front();
  glm::dvec3 eye = a.eye, target = a.target, up = a.up;
  double fov = a.fov_y_deg;
  if (n > 1 && t_s > keys_.front().time_s) {
    if (t_s >= keys_.back().time_s) {
      eye = keys_.back().eye, target = keys_.back().target, up = keys_.back().up;
      fov = keys_.back().fov_y_deg;
    } else {
      const auto it =
          std::upper_bound(keys_.begin(), keys_.end(), t_s, [](double t, const Keyframe& k) { return t < k.time_s; });
      const std::size_t i1 = static_cast<std::size_t>(it - keys_.begin());  // first key after t
      const std::size_t i0 = i1 - 1;
      const Keyframe& k1 = keys_[i0];
      const Keyframe& k2 = keys_[i1];
      // Past either end the missing control point is reflected (2*p1 - p2), so
      // motion at constant speed keeps constant speed up to the last keyframe.
      const bool has0 = i0 > 0, has3 = i1 + 1 < n;
      const glm::dvec3 e0 = has0 ? keys_[i0 - 1].eye : 2.0 * k1.eye - k2.eye;
      const glm::dvec3 t0 = has0 ? keys_[i0 - 1].target : 2.0 * k1.target - k2.target;
      const glm::dvec3 e3 = has3 ? keys_[i1 + 1].eye : 2.0 * k2.eye - k1.eye;
      const glm::dvec3 t3 = has3 ? keys_[i1 + 1].target : 2.0 * k2.target - k1.target;
      const double s = (t_s - k1.time_s) / (k2.time_s - k1.time_s);
      eye = catmullRom(e0, k1.eye, k2.eye, e3, s);
      target = catmullRom(t0, k1.target, k2.target, t3, s);
      up = glm::mix(k1.up, k2.up, s);
      // Clamped: rounding may carry the sum past either key (to 0 for a tiny one).
      fov = std::clamp(k1.fov_y_deg + (k2.fov_y_deg - k1.fov_y_deg) * s, std::min(k1.fov_y_deg, k2.fov_y_deg),
                       std::max(k1.fov_y_deg, k2.fov_y_deg));
    }
  }
  // A spline can bring eye and target close or make up parallel; keep the
  // previous key's direction in that case.
  // The same for an up that interpolates to (nearly) zero, and a tiny up is
  // made unit length first. The camera is built at the origin and moved to
  // the eye: eye + dir would lose a short dir far from the origin.
  glm::dvec3 dir = target - eye;
  if (!(glm::length(dir) >= 1e-9)) dir = keys_.front().target - keys_.front().eye;
  dir = glm::normalize(dir);
  const double up_len = glm::length(up);
  up = up_len > 0.0 && std::isfinite(up_len) ? up / up_len : glm::dvec3(0.0);
  if (!(glm::length(glm::cross(dir, up)) >= 1e-6)) {
    up = std::abs(dir.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, 1, 0);
  }
  Camera c = lookAt(glm::dvec3(0.0), dir, up, fov * kPi / 180.0);
  c.position = eye;
  c.near_m = near_m;
  c.far_m = far_m;
  return c;
}

double CameraPath::frameTime(int k, double rate_hz) const {
  return keys_.front().time_s + static_cast<double>(k) / rate_hz;
}

std::string CameraPath::toText() const {
  std::ostringstream out;
  out << "# tessera camera path\n"
         "# time_s  eye_x eye_y eye_z  target_x target_y target_z  up_x up_y up_z  fov_y_deg\n";
  out << std::setprecision(17);
  for (const Keyframe& k : keys_) {
    out << k.time_s << "  " << k.eye.x << ' ' << k.eye.y << ' ' << k.eye.z << "  " << k.target.x << ' ' << k.target.y
        << ' ' << k.target.z << "  " << k.up.x << ' ' << k.up.y << ' ' << k.up.z << "  " << k.fov_y_deg << '\n';
  }
  return out.str();
}

bool CameraPath::save(const std::string& file, std::string& error) const {
  const std::string tmp = file + ".tmp";
  const std::string text = toText();
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      error = tmp + ": cannot create: " + std::strerror(errno);
      return false;
    }
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      error = tmp + ": cannot write: " + std::strerror(errno);
      std::remove(tmp.c_str());
      return false;
    }
  }
  if (std::rename(tmp.c_str(), file.c_str()) != 0) {
    error = file + ": cannot rename " + tmp + " over it: " + std::strerror(errno);
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

}  // namespace tessera
