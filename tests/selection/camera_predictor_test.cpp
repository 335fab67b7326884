// Camera predictors on synthetic motion with exact expected values: constant
// velocity (both predictors), constant angular velocity (linear), constant
// acceleration (quadratic exact, linear off by exactly a h^2), the paper's
// direction formula on a hand-worked case, and unequal frame intervals.
#include <cmath>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "selection/camera_predictor.h"

namespace tessera::selection {
namespace {

constexpr double kTol = 1e-9;

void expectVec(const glm::dvec3& got, const glm::dvec3& want, double tol = kTol) {
  EXPECT_NEAR(got.x, want.x, tol);
  EXPECT_NEAR(got.y, want.y, tol);
  EXPECT_NEAR(got.z, want.z, tol);
}

CameraSample at(double t, const glm::dvec3& p, const glm::dquat& q = glm::dquat(1, 0, 0, 0)) {
  CameraSample s;
  s.time_s = t;
  s.camera.position = p;
  s.camera.orientation = q;
  return s;
}

TEST(CameraPredictor, ConstantVelocityIsExactForBoth) {
  // 10^7 m from the origin, 3 m/s along a diagonal, frames 1/60 s apart.
  const glm::dvec3 p0(1e7, 2e6, -5e6), v(3.0, -1.5, 0.75);
  const double h = 1.0 / 60;
  CameraPredictor pred;
  for (int i = 0; i < 3; ++i) pred.add(at(i * h, p0 + v * (i * h)));
  EXPECT_NEAR(pred.nextFrameTime(), 3 * h, 1e-15);
  for (PredictorKind kind : {PredictorKind::kLinear, PredictorKind::kQuadratic}) {
    const std::vector<CameraSample> next = pred.predict(kind, 5);
    ASSERT_EQ(next.size(), 5u);
    for (int k = 0; k < 5; ++k) {
      EXPECT_NEAR(next[k].time_s, (3 + k) * h, 1e-12);
      expectVec(next[k].camera.position, p0 + v * ((3 + k) * h), 1e-7);  // 1e-7 m at 10^7 m
      expectVec(next[k].camera.forward(), {0, 0, -1});
    }
  }
}

TEST(CameraPredictor, LinearFollowsAConstantTurn) {
  // 30 degrees per second about a tilted axis, sampled at t = 0.2 and 0.3.
  const glm::dvec3 axis = glm::normalize(glm::dvec3(0.3, 1.0, -0.2));
  const double w = 30.0 * M_PI / 180.0;
  const glm::dquat q0 = glm::angleAxis(0.4, glm::dvec3(1, 0, 0));
  const auto turn = [&](double t) { return glm::angleAxis(w * t, axis) * q0; };
  const Camera c = predictLinear(at(0.2, {0, 0, 0}, turn(0.2)), at(0.3, {1, 0, 0}, turn(0.3)), 0.75);
  const Camera want = [&] {
    Camera x;
    x.orientation = turn(0.75);
    return x;
  }();
  expectVec(c.forward(), want.forward());
  expectVec(c.up(), want.up());
  expectVec(c.position, {5.5, 0, 0});
}

TEST(CameraPredictor, QuadraticIsExactForConstantAcceleration) {
  // p(t) = p0 + v t + a t^2 / 2, frames h apart: the quadratic predictor is
  // exact frame after frame; linear extrapolation, 2 p(2h) - p(h), falls
  // short of p(3h) by exactly a h^2.
  const glm::dvec3 p0(4.0, -2.0, 1.0), v(1.0, 0.5, -2.0), a(-3.0, 6.0, 0.5);
  const double h = 0.05;
  const auto p = [&](double t) { return p0 + v * t + a * (t * t / 2); };
  CameraPredictor pred;
  for (int i = 0; i < 3; ++i) pred.add(at(i * h, p(i * h)));
  const std::vector<CameraSample> quad = pred.predict(PredictorKind::kQuadratic, 4);
  for (int k = 0; k < 4; ++k) expectVec(quad[k].camera.position, p((3 + k) * h), 1e-12);
  const std::vector<CameraSample> lin = pred.predict(PredictorKind::kLinear, 1);
  expectVec(lin[0].camera.position, p(3 * h) - a * (h * h), 1e-12);
}

TEST(CameraPredictor, QuadraticDirectionByEquationsEightToTen) {
  // d = x, x, y at t = 0, 1, 2: d* = y + 1 (2 (y - x) - 0) = (-2, 3, 0), normalised.
  const auto facing = [](double t, const glm::dvec3& d) {
    CameraSample s;
    s.time_s = t;
    s.camera = lookAt({0, 0, 0}, d, {0, 0, 1}, 0.8);
    return s;
  };
  const Camera c = predictQuadratic(facing(0, {1, 0, 0}), facing(1, {1, 0, 0}), facing(2, {0, 1, 0}), 3.0);
  expectVec(c.forward(), glm::dvec3(-2, 3, 0) / std::sqrt(13.0));
  expectVec(c.up(), {0, 0, 1});
  EXPECT_NEAR(glm::dot(c.forward(), c.up()), 0.0, kTol);
}

TEST(CameraPredictor, UnequalIntervalsFollowThePaper) {
  // x = 0, 1, 4 at t = 0, 1, 3: v1 = 1, v2 = 1.5; the next frame is expected
  // at 3 + (3 - 0) / 2 = 4.5 and x = 4 + 1.5 (2 * 1.5 - 1) = 7. (The
  // quadratic through the three points would give 7.125: the paper
  // extrapolates the velocity per frame, not per second.)
  CameraPredictor pred;
  pred.add(at(0, {0, 0, 0}));
  pred.add(at(1, {1, 0, 0}));
  pred.add(at(3, {4, 0, 0}));
  EXPECT_EQ(pred.nextFrameTime(), 4.5);
  const std::vector<CameraSample> next = pred.predict(PredictorKind::kQuadratic, 1);
  EXPECT_EQ(next[0].time_s, 4.5);
  expectVec(next[0].camera.position, {7, 0, 0}, 1e-12);
}

TEST(CameraPredictor, FewSamplesAndRepeatedTimes) {
  CameraPredictor pred;
  EXPECT_TRUE(pred.predict(PredictorKind::kLinear, 3).empty());
  pred.add(at(1.0, {1, 2, 3}));
  const std::vector<CameraSample> one = pred.predict(PredictorKind::kQuadratic, 2);
  ASSERT_EQ(one.size(), 2u);
  expectVec(one[1].camera.position, {1, 2, 3});
  // Two samples: the quadratic falls back to linear.
  pred.add(at(2.0, {2, 2, 3}));
  expectVec(pred.predict(PredictorKind::kQuadratic, 1)[0].camera.position, {3, 2, 3});
  // A sample at the same time replaces the last one.
  pred.add(at(2.0, {3, 2, 3}));
  EXPECT_EQ(pred.size(), 2u);
  expectVec(pred.predict(PredictorKind::kLinear, 1)[0].camera.position, {5, 2, 3});
  for (int i = 0; i < 5; ++i) pred.add(at(3.0 + i, {0, 0, 0}));
  EXPECT_EQ(pred.size(), 3u);
}

}  // namespace
}  // namespace tessera::selection
