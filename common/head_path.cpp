// Head paths and single head poses from text.
#include "common/head_path.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/protocol.h"  // kMaxHeadM
#include "common/wall.h"      // ConfigError

namespace tessera {
namespace {

// The numbers of one line (comment stripped); false when one is not a number.
bool numbers(const std::string& line, std::vector<double>& out) {
  out.clear();
  std::istringstream in(line.substr(0, line.find('#')));
  std::string word;
  while (in >> word) {
    char* end = nullptr;
    const double v = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0') return false;
    out.push_back(v);
  }
  return true;
}

// A pose from 3 or 7 numbers starting at `at`; false with `error` otherwise.
bool pose(const std::vector<double>& v, std::size_t at, HeadPose& out, std::string& error) {
  const std::size_t n = v.size() - at;
  if (n != 3 && n != 7) {
    error = "expected x y z, or x y z qw qx qy qz";
    return false;
  }
  for (std::size_t i = at; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      error = "a number is not finite";
      return false;
    }
  }
  for (int i = 0; i < 3; ++i) {
    if (std::abs(v[at + i]) > proto::kMaxHeadM) {
      error = "the position is beyond +-1e4 m";
      return false;
    }
  }
  out.position = {v[at], v[at + 1], v[at + 2]};
  out.orientation = glm::dquat(1.0, 0.0, 0.0, 0.0);
  if (n == 7) {
    const glm::dquat q(v[at + 3], v[at + 4], v[at + 5], v[at + 6]);
    const double length = glm::length(q);
    if (!(length > 1e-9)) {
      error = "the orientation is a zero quaternion";
      return false;
    }
    out.orientation = q / length;
  }
  return true;
}

}  // namespace

bool parseHeadPose(const std::string& text, HeadPose& out, std::string& error) {
  std::vector<double> v;
  if (!numbers(text, v)) {
    error = "not numbers";
    return false;
  }
  return pose(v, 0, out, error);
}

HeadPath HeadPath::parse(const std::string& text, const std::string& source) {
  HeadPath path;
  std::istringstream in(text);
  std::string line;
  std::vector<double> v;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string where = source + ":" + std::to_string(number) + ": ";
    if (!numbers(line, v)) throw ConfigError(where + "not a number in \"" + line + "\"");
    if (v.empty()) continue;
    HeadSample s;
    s.time_s = v[0];
    std::string error;
    if (!pose(v, 1, s.pose, error)) throw ConfigError(where + error + " after the time");
    if (!std::isfinite(s.time_s) || std::abs(s.time_s) > 1e12) throw ConfigError(where + "the time is out of range");
    if (!path.samples_.empty() && !(s.time_s > path.samples_.back().time_s)) {
      throw ConfigError(where + "time " + std::to_string(s.time_s) + " is not after the previous sample's");
    }
    path.samples_.push_back(s);
  }
  if (path.samples_.empty()) throw ConfigError(source + ": no head samples");
  return path;
}

HeadPath HeadPath::load(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw ConfigError(file + ": cannot open head path");
  std::ostringstream text;
  text << in.rdbuf();
  return parse(text.str(), file);
}

HeadPose HeadPath::sample(double t_s) const {
  if (t_s <= samples_.front().time_s) return samples_.front().pose;
  if (t_s >= samples_.back().time_s) return samples_.back().pose;
  std::size_t i = 1;
  while (samples_[i].time_s < t_s) ++i;
  const HeadSample& a = samples_[i - 1];
  const HeadSample& b = samples_[i];
  const double f = (t_s - a.time_s) / (b.time_s - a.time_s);
  HeadPose p;
  p.position = a.pose.position + (b.pose.position - a.pose.position) * f;
  p.orientation = glm::slerp(a.pose.orientation, b.pose.orientation, f);
  return p;
}

}  // namespace tessera
