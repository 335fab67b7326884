// The camera the client streams to every tile server, and the off-axis frusta
// and matrices derived from it. All computed in double precision.
#pragma once

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

namespace tessera {

// A viewer in world coordinates (metres). `orientation` rotates camera-local
// axes into world axes; in camera space the viewer looks down -Z with +Y up and
// +X to the right (OpenGL convention). `fov_y_rad` is the vertical field of
// view of the whole wall. near_m/far_m bound the depth range (reversed-Z keeps
// precision even for near 1e-3 and far 1e7).
struct Camera {
  glm::dvec3 position{0.0};
  glm::dquat orientation{1.0, 0.0, 0.0, 0.0};
  double fov_y_rad = 0.8726646259971648;  // 50 degrees
  double near_m = 0.1;
  double far_m = 10000.0;
  // An eye of a tracked or stereo viewer (eyeCamera(), common/wall.h): when
  // set, `position` is that eye, and the wall's frusta are those the wall's
  // rectangle makes seen from `eye_wall_m`, the eye relative to the wall's
  // centre in the wall's axes (x right, y up, z towards the viewer; metres,
  // z > 0), instead of the symmetric frustum of fov_y_rad. Never on the wire.
  bool off_axis = false;
  glm::dvec3 eye_wall_m{0.0};

  glm::dvec3 forward() const { return orientation * glm::dvec3(0.0, 0.0, -1.0); }
  glm::dvec3 up() const { return orientation * glm::dvec3(0.0, 1.0, 0.0); }
  glm::dvec3 right() const { return orientation * glm::dvec3(1.0, 0.0, 0.0); }
};

// The viewer's head as a tracker reports it: its position in the wall file's
// frame (the frame its corners are given in), metres, and its orientation
// there (+X the head's right, towards the right eye; +Y up; looking down -Z).
struct HeadPose {
  glm::dvec3 position{0.0};
  glm::dquat orientation{1.0, 0.0, 0.0, 0.0};
};

// A camera at `eye` looking at `target`, with `up` as close to the camera's +Y
// as the view direction allows. `up` must not be parallel to target - eye.
Camera lookAt(const glm::dvec3& eye, const glm::dvec3& target, const glm::dvec3& up, double fov_y_rad);

// An off-axis frustum in camera space: the window [left,right]x[bottom,top]
// on the plane z = -near, and the far distance. Units are metres.
struct Frustum {
  double left = -1.0, right = 1.0, bottom = -1.0, top = 1.0;
  double near_m = 0.1, far_m = 10000.0;
};

// Rotation-only view matrix: world directions to camera space. Rendering is
// relative to the eye (invariant 7): translations are applied per node, as
// (node_origin - eye), before this rotation.
glm::dmat4 viewRotation(const Camera& camera);

// Reversed-Z projection for a [0,1] clip depth (glClipControl ZERO_TO_ONE):
// depth 1 at near, 0 at far. Use with a floating-point depth buffer cleared to
// 0 and glDepthFunc(GL_GREATER).
glm::dmat4 projectionReversedZ(const Frustum& f);

// The six planes of a frustum in camera space, each as (n, d) with n pointing
// inwards: a point p is inside when dot(n, p) + d >= 0 for all six.
struct FrustumPlanes {
  glm::dvec4 planes[6];
};
FrustumPlanes frustumPlanes(const Frustum& f);

// True when the box (given in camera space as centre and half extents along
// camera axes after rotation, i.e. an oriented box) may intersect the frustum.
// Conservative: may return true for a box just outside a corner.
bool boxMayBeVisible(const FrustumPlanes& planes, const glm::dvec3& center_cam, const glm::dvec3 axes_cam[3],
                     const glm::dvec3& half_extent);

// boxMayBeVisible for world-space axis-aligned boxes, prepared once for a
// camera and a frustum: the renderers' culling (chunks, leaves, the boxes of
// a visibility batch), in double precision and in camera space, where each
// world box becomes an oriented box whose axes are the rotated world axes.
// Conservative, as boxMayBeVisible. The selection's exact test
// (selection::FrustumCuller) is kept apart on purpose: it also culls boxes
// that miss the frustum beside a corner or an edge, so the renderers on it
// would draw and count other chunks. Const after construction.
class BoxPlaneCuller {
 public:
  BoxPlaneCuller(const Camera& camera, const Frustum& frustum);

  // rotation * (world_m - eye): the difference is taken in double before the
  // rotation, so large coordinates cancel first (invariant 7).
  glm::dvec3 toCamera(const glm::dvec3& world_m) const { return rotation_ * (world_m - eye_); }
  // Whether the box of centre `center_cam` (toCamera of its world centre) and
  // half extents `half_extent_m` along the world axes may intersect the frustum.
  bool mayBeVisible(const glm::dvec3& center_cam, const glm::dvec3& half_extent_m) const {
    return boxMayBeVisible(planes_, center_cam, axes_cam_, half_extent_m);
  }
  // The world axes in camera space: the columns of the view rotation.
  const glm::dvec3& axisCam(int i) const { return axes_cam_[i]; }

 private:
  glm::dvec3 eye_;
  glm::dmat3 rotation_;
  glm::dvec3 axes_cam_[3];
  FrustumPlanes planes_;
};

}  // namespace tessera
