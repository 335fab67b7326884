// Path recording: a flight recorded at 60 cameras a second comes back from
// the file as a path whose keyframes are those cameras (every 0.1 s, and the
// last one), so playing it shows what was flown.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "client/path_recorder.h"
#include "common/camera_path.h"

namespace tessera::client {
namespace {

Camera flown(double t) {
  // A turn at constant speed around the plant, climbing slowly.
  const double a = 0.4 * t;
  const glm::dvec3 eye(120 * std::cos(a), 120 * std::sin(a), 30 + 2 * t);
  Camera c = lookAt(eye, {0, 0, 5}, {0, 0, 1}, 50.0 * 3.14159265358979323846 / 180.0);
  return c;
}

TEST(PathRecorder, ARecordedFlightPlaysBackThroughTheSameCameras) {
  const std::string file = ::testing::TempDir() + "recorded_" + std::to_string(::getpid()) + ".path";
  PathRecorder recorder;
  std::string error;
  ASSERT_TRUE(recorder.open(file, 0.1, error)) << error;
  const double focus = 80.0;
  double last_t = 0;
  for (int k = 0; k <= 125; ++k) {  // 60 Hz for a little over 2 s
    last_t = k / 60.0;
    recorder.add(last_t, flown(last_t), focus);
  }
  ASSERT_TRUE(recorder.close(error)) << error;

  const CameraPath path = CameraPath::load(file);
  const auto& keys = path.keyframes();
  EXPECT_EQ(static_cast<int>(keys.size()), recorder.keyframes());
  EXPECT_GE(keys.size(), 21u);
  EXPECT_LE(keys.size(), 23u);
  EXPECT_NEAR(keys.back().time_s, last_t, 1e-6) << "the last camera is kept";
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (i > 0) {
      EXPECT_GT(keys[i].time_s, keys[i - 1].time_s);
    }
    const Camera want = flown(keys[i].time_s);
    const Camera got = path.sample(keys[i].time_s, 0.1, 1000.0);
    EXPECT_LT(glm::length(got.position - want.position), 1e-5) << "keyframe " << i;
    EXPECT_LT(glm::length(got.forward() - want.forward()), 1e-6) << "keyframe " << i;
    EXPECT_LT(glm::length(got.up() - want.up()), 1e-6) << "keyframe " << i;
    EXPECT_NEAR(got.fov_y_rad, want.fov_y_rad, 1e-7);
    EXPECT_NEAR(glm::length(keys[i].target - keys[i].eye), focus, 1e-5);
  }
  std::remove(file.c_str());
}

TEST(PathRecorder, AnUnwritablePathIsAnError) {
  PathRecorder recorder;
  std::string error;
  EXPECT_FALSE(recorder.open("/nonexistent-dir/flight.path", 0.1, error));
  EXPECT_NE(error.find("/nonexistent-dir/flight.path"), std::string::npos);
}

}  // namespace
}  // namespace tessera::client
