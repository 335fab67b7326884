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

}  // namespace
}  // namespace tessera::client
