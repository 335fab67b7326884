// Fuzz target: the camera-path parser (common/camera_path.h). The input is
// the path file's text. Checked: refusals are ConfigErrors naming the
// source; an accepted path has keyframes as the header promises (times
// strictly increasing, 0 < fov < 180, finite numbers), samples anywhere on
// it (and past its ends) are finite cameras with a unit orientation that the
// wire protocol's decoder accepts (as the servers receive them), and toText()
// parses back to the same keyframes.
#include <cmath>
#include <cstring>
#include <string>

#include "common/camera_path.h"
#include "common/protocol.h"
#include "common/wall.h"  // ConfigError
#include "tests/fuzz/fuzz_util.h"

namespace {

bool finite3(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

bool sameKeys(const tessera::CameraPath& a, const tessera::CameraPath& b) {
  if (a.keyframes().size() != b.keyframes().size()) return false;
  for (std::size_t i = 0; i < a.keyframes().size(); ++i) {
    const tessera::Keyframe &x = a.keyframes()[i], &y = b.keyframes()[i];
    if (x.time_s != y.time_s || x.eye != y.eye || x.target != y.target || x.up != y.up || x.fov_y_deg != y.fov_y_deg) {
      return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tessera::CameraPath path;
  try {
    path = tessera::CameraPath::parse(text, "fuzz.path");
  } catch (const tessera::ConfigError& e) {
    FUZZ_CHECK(std::strncmp(e.what(), "fuzz.path", 9) == 0);
    return 0;
  }
  const auto& keys = path.keyframes();
  FUZZ_CHECK(!keys.empty());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    FUZZ_CHECK(std::isfinite(keys[i].time_s) && finite3(keys[i].eye) && finite3(keys[i].target) && finite3(keys[i].up));
    FUZZ_CHECK(keys[i].fov_y_deg > 0 && keys[i].fov_y_deg < 180);
    if (i > 0) FUZZ_CHECK(keys[i].time_s > keys[i - 1].time_s);
  }
  const double t0 = keys.front().time_s, t1 = keys.back().time_s;
  FUZZ_CHECK(std::isfinite(path.durationS()) && path.durationS() >= 0);
  for (int k = -1; k <= 17; ++k) {
    const double t = t0 + (t1 - t0) * k / 16.0;
    const tessera::Camera c = path.sample(std::isfinite(t) ? t : t0, 0.1, 1000.0);
    FUZZ_CHECK(finite3(c.position));
    const glm::dquat& q = c.orientation;
    const double q2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
    FUZZ_CHECK(std::isfinite(q2) && std::fabs(q2 - 1.0) < 1e-6);
    // The client sends this camera to the servers: their decoder must take it.
    tessera::proto::CameraMsg msg;
    msg.seq = 1;
    msg.camera = c;
    tessera::proto::Message decoded;
    std::string error;
    const std::vector<std::uint8_t> frame = tessera::proto::encode(msg);
    if (!tessera::proto::decodeFrame(frame.data(), frame.size(), decoded, error)) {
      std::fprintf(stderr, "sampled camera refused by the protocol: %s\n", error.c_str());
      FUZZ_CHECK(false);
    }
  }
  const tessera::CameraPath again = tessera::CameraPath::parse(path.toText(), "fuzz.path (written back)");
  FUZZ_CHECK(sameKeys(path, again));
  return 0;
}
