// Fly and orbit control: keys move along the view, sideways and the world up;
// dragging turns without ever looking along the up axis; orbit mode keeps the
// pivot fixed and the wheel changes only the distance to it.
#include "client/camera_controller.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

namespace tessera::client {
namespace {

constexpr double kEps = 1e-9;

Camera start() {
  Camera c = lookAt({0.0, -10.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 0.8);
  c.near_m = 0.5;
  c.far_m = 700.0;
  return c;
}

TEST(CameraController, StartsWhereTheCameraIs) {
  CameraController controller(start(), {0.0, 0.0, 1.0}, 10.0);
  const Camera c = controller.camera();
  EXPECT_NEAR(glm::length(c.position - glm::dvec3(0.0, -10.0, 0.0)), 0.0, kEps);
  EXPECT_NEAR(glm::length(c.forward() - glm::dvec3(0.0, 1.0, 0.0)), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(c.fov_y_rad, 0.8);
  EXPECT_DOUBLE_EQ(c.near_m, 0.5);
  EXPECT_DOUBLE_EQ(c.far_m, 700.0);
  EXPECT_FALSE(controller.orbiting());
}

TEST(CameraController, FlyKeysMoveAtHalfTheFocusDistancePerSecond) {
  CameraController controller(start(), {0.0, 0.0, 1.0}, 10.0);
  EXPECT_DOUBLE_EQ(controller.speedMps(), 5.0);
  WindowInput input;
  EXPECT_FALSE(controller.update(input, 1.0));
  input.move_forward = true;
  EXPECT_TRUE(controller.update(input, 1.0));
  EXPECT_NEAR(controller.camera().position.y, -5.0, kEps);
  input = WindowInput{};
  input.move_right = true;
  input.fast = true;
  controller.update(input, 0.1);
  EXPECT_NEAR(controller.camera().position.x, 5.0 * CameraController::kFastFactor * 0.1, kEps);
  input = WindowInput{};
  input.move_up = true;
  controller.update(input, 1.0);
  EXPECT_NEAR(controller.camera().position.z, 5.0, kEps);
}

TEST(CameraController, DragTurnsAndPitchStopsShortOfThePole) {
  CameraController controller(start(), {0.0, 0.0, 1.0}, 10.0);
  WindowInput input;
  input.look_dx_px = 100.0;  // to the right
  EXPECT_TRUE(controller.update(input, 0.0));
  EXPECT_GT(controller.camera().forward().x, 0.0);
  input = WindowInput{};
  input.look_dy_px = -100000.0;  // far up
  controller.update(input, 0.0);
  const glm::dvec3 f = controller.camera().forward();
  EXPECT_LT(f.z, 1.0);
  EXPECT_NEAR(std::asin(f.z), CameraController::kMaxPitchRad, 1e-9);
}

TEST(CameraController, OrbitKeepsThePivotAndZooms) {
  CameraController controller(start(), {0.0, 0.0, 1.0}, 10.0);
  WindowInput input;
  input.toggle_orbit = true;
  EXPECT_FALSE(controller.update(input, 0.0));  // a mode switch alone moves nothing
  EXPECT_TRUE(controller.orbiting());
  input = WindowInput{};
  input.look_dx_px = 300.0;
  controller.update(input, 0.0);
  Camera c = controller.camera();
  EXPECT_NEAR(glm::length(c.position), 10.0, 1e-9);  // pivot at the origin
  EXPECT_NEAR(glm::length(c.position + c.forward() * 10.0), 0.0, 1e-9);
  input = WindowInput{};
  input.scroll = 2.0;
  controller.update(input, 0.0);
  c = controller.camera();
  EXPECT_NEAR(glm::length(c.position), 10.0 * 0.81, 1e-9);
  input = WindowInput{};
  input.toggle_orbit = true;
  controller.update(input, 0.0);
  EXPECT_FALSE(controller.orbiting());
}

// What R does: the controller starts again from a fitted view, keeping its mode.
TEST(CameraController, SetViewStartsAgainKeepingTheMode) {
  CameraController controller(start(), {0.0, 0.0, 1.0}, 10.0);
  WindowInput fly;
  fly.move_forward = true;
  controller.update(fly, 1.0);
  WindowInput toggle;
  toggle.toggle_orbit = true;
  controller.update(toggle, 0.0);
  ASSERT_TRUE(controller.orbiting());
  Camera fitted = lookAt({0.3, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, 0.7);
  fitted.near_m = 1e-5;
  fitted.far_m = 100.0;
  controller.setView(fitted, {0.0, 1.0, 0.0}, 0.3);
  EXPECT_TRUE(controller.orbiting());
  const Camera c = controller.camera();
  EXPECT_NEAR(glm::length(c.position - fitted.position), 0.0, kEps);
  EXPECT_NEAR(glm::length(c.forward() - fitted.forward()), 0.0, 1e-9);
  EXPECT_DOUBLE_EQ(c.near_m, 1e-5);
  EXPECT_DOUBLE_EQ(controller.speedMps(), 0.15);  // no plant-scale floor
  // The orbit pivot is the fitted target: orbiting keeps the eye 0.3 m from it.
  WindowInput drag;
  drag.look_dx_px = 100.0;
  controller.update(drag, 0.016);
  EXPECT_NEAR(glm::length(controller.camera().position), 0.3, 1e-9);
  // The wheel never zooms nearer than the near plane.
  WindowInput zoom;
  zoom.scroll = 500.0;
  controller.update(zoom, 0.016);
  EXPECT_NEAR(controller.focusDistance(), 1e-5, 1e-12);
}

}  // namespace
}  // namespace tessera::client
