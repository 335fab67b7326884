// The frame-rate target's threshold against model walls: a frame costs a
// fixed part plus a part that falls with the threshold (as the inverse, as
// the inverse square), with and without noise.
#include "server/frame_rate_target.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace tessera {
namespace {

// Frames of a wall whose frame at threshold t takes cost(t) ms (times a
// noise factor), under a target of `work_ms`; returns the frame times.
template <typename Cost>
std::vector<double> play(FrameRateTarget& target, Cost cost, int frames, double noise = 0.0) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> jitter(1.0 - noise, 1.0 + noise);
  std::vector<double> times;
  for (int i = 0; i < frames; ++i) {
    const double ms = cost(target.thresholdPx()) * jitter(random);
    times.push_back(ms);
    target.frameDone(ms);
  }
  return times;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(FrameRateTarget, SettlesWithinTheDeadBandOfTheTarget) {
  for (double exponent : {1.0, 2.0}) {
    FrameRateTarget target(200.0, 1.0, 0.1, 1000.0);
    const auto cost = [exponent](double px) { return 40.0 + 2000.0 / std::pow(px, exponent); };
    const std::vector<double> times = play(target, cost, 60);
    for (int i = 30; i < 60; ++i) {
      EXPECT_NEAR(times[i], 200.0, 0.1 * 200.0 + 1e-9) << "exponent " << exponent << ", frame " << i;
    }
  }
}

TEST(FrameRateTarget, HoldsTheMedianUnderNoise) {
  FrameRateTarget target(200.0, 1.0, 0.1, 1000.0);
  const auto cost = [](double px) { return 40.0 + 2000.0 / (px * px); };
  const std::vector<double> times = play(target, cost, 200, 0.3);
  EXPECT_NEAR(median(std::vector<double>(times.begin() + 40, times.end())), 200.0, 0.15 * 200.0);
}

TEST(FrameRateTarget, StaysWithinItsBoundsWhenTheTargetCannotBeMet) {
  FrameRateTarget slow(100.0, 1.0, 0.25, 64.0);
  play(
      slow, [](double) { return 500.0; }, 40);  // the fixed part alone exceeds the target
  EXPECT_EQ(slow.thresholdPx(), 64.0);
  FrameRateTarget fast(100.0, 4.0, 0.25, 64.0);
  play(
      fast, [](double) { return 10.0; }, 40);  // faster than the target at any threshold
  EXPECT_EQ(fast.thresholdPx(), 0.25);
}

TEST(FrameRateTarget, OneStepIsBounded) {
  FrameRateTarget target(100.0, 8.0, 0.1, 1000.0);
  target.frameDone(10000.0);
  EXPECT_EQ(target.thresholdPx(), 8.0 * 1.5);
  FrameRateTarget other(100.0, 8.0, 0.1, 1000.0);
  other.frameDone(1.0);
  EXPECT_DOUBLE_EQ(other.thresholdPx(), 8.0 * 0.7);
}

}  // namespace
}  // namespace tessera
