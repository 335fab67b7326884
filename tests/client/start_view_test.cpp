// Where the client starts and how deep it sees: the fitted view when nothing
// else says, a path's first keyframe when one is given, options over either,
// the depth range from the scene's size unless --near/--far, and when the
// client must wait for tile 0's bounds.
#include "client/start_view.h"

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "tests/client/test_walls.h"

namespace tessera::client {
namespace {

Box3 bunnyBox() {
  Box3 b;
  b.extend({-0.0947, 0.0330, -0.0619});
  b.extend({0.0610, 0.1873, 0.0588});
  return b;
}

TEST(StartView, FittedViewWithoutAPath) {
  const WallConfig wall = test::wall2x2();
  ClientOptions options;
  DepthRange depth;
  std::string error;
  ASSERT_TRUE(resolveDepthRange(options, bunnyBox(), depth, error)) << error;
  StartView view;
  ASSERT_TRUE(startView(options, wall, std::nullopt, bunnyBox(), depth, view, error)) << error;
  const ViewFit fit = fitView(bunnyBox(), wall);
  EXPECT_NEAR(glm::length(view.camera.position - fit.eye), 0.0, 1e-15);
  EXPECT_NEAR(glm::length(view.camera.forward() - glm::normalize(fit.target - fit.eye)), 0.0, 1e-12);
  EXPECT_EQ(view.up, fit.up);
  EXPECT_NEAR(view.focus_distance_m, fit.distance_m, 1e-15);
  EXPECT_DOUBLE_EQ(view.camera.near_m, fitDepthRange(bunnyBox()).near_m);
  // R returns to the same view.
  const StartView again = fittedStartView(wall, bunnyBox(), kFitFovYDeg, depth);
  EXPECT_EQ(again.camera.position, view.camera.position);
}

TEST(StartView, PathFirstKeyframeAndOptionsWin) {
  const WallConfig wall = test::wall2x2();
  const CameraPath path = CameraPath::parse("0  -80 -60 25  0 0 5  0 0 1  60\n", "p.path");
  ClientOptions options;
  options.near_m = 0.1;
  options.far_m = 5000.0;
  DepthRange depth;
  std::string error;
  ASSERT_TRUE(resolveDepthRange(options, std::nullopt, depth, error)) << error;
  StartView view;
  ASSERT_TRUE(startView(options, wall, path, std::nullopt, depth, view, error)) << error;
  EXPECT_EQ(view.camera.position, glm::dvec3(-80, -60, 25));
  EXPECT_NEAR(view.camera.fov_y_rad, 60.0 * M_PI / 180.0, 1e-12);
  EXPECT_DOUBLE_EQ(view.camera.far_m, 5000.0);
  options.eye = glm::dvec3(1, 2, 3);
  options.fov_deg = 30.0;
  ASSERT_TRUE(startView(options, wall, path, std::nullopt, depth, view, error)) << error;
  EXPECT_EQ(view.camera.position, glm::dvec3(1, 2, 3));
  EXPECT_NEAR(view.focus_distance_m, glm::length(glm::dvec3(0, 0, 5) - glm::dvec3(1, 2, 3)), 1e-12);
  // With neither a path nor bounds, --eye and --target are needed.
  options.eye.reset();
  EXPECT_FALSE(startView(options, wall, std::nullopt, std::nullopt, depth, view, error));
  EXPECT_NE(error.find("no start view"), std::string::npos);
}

TEST(StartView, WhenTheBoundsAreNeeded) {
  ClientOptions options;
  EXPECT_TRUE(needsSceneBounds(options, false));  // interactive, nothing given
  EXPECT_TRUE(needsSceneBounds(options, true));   // a path, but no depth range
  options.near_m = 0.1;
  options.far_m = 10.0;
  EXPECT_FALSE(needsSceneBounds(options, true));
  EXPECT_TRUE(needsSceneBounds(options, false));  // interactive: the fitted start
  options.eye = glm::dvec3(0, 0, 1);
  options.target = glm::dvec3(0, 0, 0);
  EXPECT_FALSE(needsSceneBounds(options, false));
  options.orbit = true;
  EXPECT_TRUE(needsSceneBounds(options, false));  // the orbit is fitted to them
}

TEST(StartView, DepthRangeFromTheSceneUnlessGiven) {
  ClientOptions options;
  DepthRange depth;
  std::string error;
  EXPECT_FALSE(resolveDepthRange(options, std::nullopt, depth, error));
  ASSERT_TRUE(resolveDepthRange(options, bunnyBox(), depth, error));
  EXPECT_DOUBLE_EQ(depth.far_m, fitDepthRange(bunnyBox()).far_m);
  EXPECT_LT(depth.near_m, 1e-4);  // a 16 cm model: far inside the plant's 0.1 m
  options.near_m = 0.01;
  ASSERT_TRUE(resolveDepthRange(options, bunnyBox(), depth, error));
  EXPECT_DOUBLE_EQ(depth.near_m, 0.01);
  options.near_m = 500.0;  // beyond the scene's far plane
  EXPECT_FALSE(resolveDepthRange(options, bunnyBox(), depth, error));
  EXPECT_NE(error.find("(--near)"), std::string::npos);
  EXPECT_NE(error.find("(from the scene's size)"), std::string::npos);
}

TEST(StartView, ViewOptionsCheckedEarly) {
  ClientOptions options;
  std::string error;
  EXPECT_TRUE(checkViewOptions(options, error));
  options.eye = glm::dvec3(1, 1, 1);
  options.target = glm::dvec3(1, 1, 1);
  EXPECT_FALSE(checkViewOptions(options, error));
  options.target = glm::dvec3(1, 1, 0);
  options.up = glm::dvec3(0, 0, 2);
  EXPECT_FALSE(checkViewOptions(options, error));
  options.up = glm::dvec3(0, 1, 0);
  EXPECT_TRUE(checkViewOptions(options, error));
  options.up = glm::dvec3(0, 0, 0);
  EXPECT_FALSE(checkViewOptions(options, error));
}

}  // namespace
}  // namespace tessera::client
