// Headless playback frames: how many a path gives at a rate, which camera
// frame k is (the path sampled at t0 + k/rate), its seq and capture flag.
#include "client/path_frames.h"

#include <numbers>

#include <gtest/gtest.h>

#include "common/protocol.h"

namespace tessera::client {
namespace {

// Starts at t = 2 s (not 0), lasts 4 s.
CameraPath fourSecondPath() {
  return CameraPath::parse(
      "# time eye target up fov\n"
      "2.0  -10 0 2   0 0 0   0 0 1   50\n"
      "4.0    0 -10 2 0 0 0   0 0 1   60\n"
      "6.0   10 0 2   0 0 0   0 0 1   40\n",
      "four.path");
}

TEST(PathFrames, CountIsFloorOfDurationTimesRatePlusOne) {
  const CameraPath path = fourSecondPath();
  EXPECT_EQ(pathFrameCount(path, 30.0, 0), 121);
  EXPECT_EQ(pathFrameCount(path, 1.0, 0), 5);
  EXPECT_EQ(pathFrameCount(path, 0.3, 0), 2);     // floor(1.2) + 1
  EXPECT_EQ(pathFrameCount(path, 30.0, 50), 50);  // --frames caps
  EXPECT_EQ(pathFrameCount(path, 30.0, 500), 121);
}

TEST(PathFrames, CountSurvivesBinaryRounding) {
  const CameraPath path = CameraPath::parse(
      "0.0 0 0 10 0 0 0 0 1 0 50\n"
      "0.3 1 0 10 0 0 0 0 1 0 50\n",
      "short.path");
  EXPECT_EQ(pathFrameCount(path, 10.0, 0), 4);  // 0.3 * 10 is 2.9999999999999996
}

TEST(PathFrames, OneKeyframeIsOneFrame) {
  const CameraPath path = CameraPath::parse("5.0 0 0 10 0 0 0 0 1 0 50\n", "one.path");
  EXPECT_EQ(pathFrameCount(path, 30.0, 0), 1);
}

TEST(PathFrames, FrameKSamplesThePathAtT0PlusKOverRate) {
  const CameraPath path = fourSecondPath();
  for (int k : {0, 1, 29, 60, 61, 120}) {
    EXPECT_DOUBLE_EQ(pathFrameTime(path, k, 30.0), 2.0 + k / 30.0);
    const Camera expected = path.sample(2.0 + k / 30.0, 0.5, 900.0);
    const Camera camera = pathFrameCamera(path, k, 30.0, 0.5, 900.0);
    EXPECT_EQ(camera.position, expected.position) << "frame " << k;
    EXPECT_EQ(camera.orientation, expected.orientation) << "frame " << k;
    EXPECT_DOUBLE_EQ(camera.fov_y_rad, expected.fov_y_rad);
    EXPECT_DOUBLE_EQ(camera.near_m, 0.5);
    EXPECT_DOUBLE_EQ(camera.far_m, 900.0);
  }
  // The ends are the first and last keyframes.
  const Camera first = pathFrameCamera(path, 0, 30.0, 0.1, 5000.0);
  const Camera last = pathFrameCamera(path, 120, 30.0, 0.1, 5000.0);
  EXPECT_NEAR(first.position.x, -10.0, 1e-9);
  EXPECT_NEAR(last.position.x, 10.0, 1e-9);
  EXPECT_NEAR(pathFrameCamera(path, 60, 30.0, 0.1, 5000.0).fov_y_rad, 60.0 * std::numbers::pi / 180.0, 1e-9);
}

TEST(PathFrames, SeqStartsAtOne) {
  EXPECT_EQ(pathFrameSeq(0), 1u);
  EXPECT_EQ(pathFrameSeq(99), 100u);
}

TEST(PathFrames, CaptureFlagOnListedFramesAndTheLast) {
  const std::vector<int> listed = {0, 50};
  EXPECT_EQ(pathFrameFlags(0, 100, listed, false), proto::kCameraCapture);
  EXPECT_EQ(pathFrameFlags(50, 100, listed, false), proto::kCameraCapture);
  EXPECT_EQ(pathFrameFlags(1, 100, listed, false), 0u);
  EXPECT_EQ(pathFrameFlags(99, 100, listed, false), 0u);
  EXPECT_EQ(pathFrameFlags(99, 100, listed, true), proto::kCameraCapture);
  EXPECT_EQ(pathFrameFlags(98, 100, {}, true), 0u);
}

}  // namespace
}  // namespace tessera::client
