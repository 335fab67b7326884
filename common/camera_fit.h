// A camera that finds the model: from a scene's bounds, the view that shows
// all of it on the whole wall (as ParaView's Reset Camera does), the depth
// range that follows the scene's size, and a generated orbit around it.
//
// Every process that needs one of these computes it from the same box with
// the same code, so that they agree bit for bit: the tile servers report the
// box (common/protocol.h, kSceneBounds), the client fits and orbits it, and
// tessera-render fits the box of the scene it loads. A scene in memory and a
// dataset built from the same mesh have the same box (triangleBounds() is
// what the builder's root node box holds), so they fly the same orbit.
//
// Units: metres and degrees as named; world frame as the scene's.
#pragma once

#include "common/camera.h"
#include "common/camera_path.h"
#include "common/mesh.h"
#include "common/wall.h"

namespace tessera {

// The box of the vertices that the mesh's triangles use, as a dataset built
// from the mesh bounds them: vertices that no triangle names are left out, and
// every corner is taken as the builder stores it, as a float offset from the
// first corner of the first triangle. So a mesh in memory and its dataset
// (whose root box is the box of those stored corners) report the same box, bit
// for bit, and fly the same orbit; the box differs from the exact one by at
// most half a float step of the offsets (6e-8 of the mesh's extent). Empty
// (Box3::empty()) when the mesh has no triangles.
Box3 triangleBounds(const Mesh& mesh);

// The sphere a fit frames: the box's centre and half its diagonal. A box of
// zero size (one point) gets a radius of 1 m, and an empty box the unit
// sphere at the origin, so that a view of them is still a valid camera.
struct FitSphere {
  glm::dvec3 center{0.0};
  double radius_m = 1.0;
};
FitSphere fitSphere(const Box3& bounds);

// The depth range of every camera of a scene with these bounds (sphere radius
// r): near = kNearPerRadius * r, far = kFarPerRadius * r. A 10 cm cube gets
// 8.7 um .. 87 m and a 10 km one 0.87 m .. 8700 km; the reversed-Z float depth
// buffer (common/camera.h) keeps precision over that ratio. It holds the
// fitted view and its orbit for any field of view down to 0.2 degrees, and a
// camera that flies up to about 1000 r from the centre.
struct DepthRange {
  double near_m = 0.1;
  double far_m = 5000.0;
};
constexpr double kNearPerRadius = 1e-4;
constexpr double kFarPerRadius = 1e3;
DepthRange fitDepthRange(const Box3& bounds);

// The world axis a fitted view keeps up: the axis along which the box is
// thinnest, when that extent is under half of the next thinnest (a flat scene:
// a terrain, a height field, a plant site, whatever its files' convention);
// else +Y, the convention of OBJ and PLY models and ParaView's default view.
glm::dvec3 fitUpAxis(const Box3& bounds);

// Fitted view parameters: the eye looks at the sphere's centre from
// kFitElevationDeg above the horizontal plane (normal to fitUpAxis()) and
// kFitAzimuthDeg to the right of the front (+Z for up +Y or +X, -Y for up +Z),
// at the distance that fits the whole sphere, with kFitMargin to spare, in
// the narrower of the wall's two fields of view.
constexpr double kFitFovYDeg = 50.0;
constexpr double kFitElevationDeg = 20.0;
constexpr double kFitAzimuthDeg = 30.0;
constexpr double kFitMargin = 1.05;

struct ViewFit {
  glm::dvec3 eye{0.0}, target{0.0}, up{0.0, 1.0, 0.0};
  double fov_y_deg = kFitFovYDeg;
  double distance_m = 1.0;  // eye to target
  DepthRange depth;         // fitDepthRange() of the bounds

  // lookAt(eye, target, up) with `depth`.
  Camera camera() const;
};

// The fitted view of `bounds` for a wall of `aspect` = width / height
// (WallConfig::widthM() / heightM(), bezels included: the whole wall's
// frustum, common/wall.h) and vertical field of view `fov_y_deg` in (0, 180).
// `azimuth_deg` turns the eye about the up axis through the centre.
ViewFit fitView(const Box3& bounds, double aspect, double fov_y_deg = kFitFovYDeg, double azimuth_deg = kFitAzimuthDeg);
ViewFit fitView(const Box3& bounds, const WallConfig& wall, double fov_y_deg = kFitFovYDeg);

// The generated orbit: the fitted view turned once about the up axis through
// the centre, a full turn in kOrbitPeriodS, one keyframe every
// kOrbitPeriodS / kOrbitKeyframes seconds (kOrbitKeyframes + 1 keyframes; the
// first is the fitted view at t = 0, the last is back there), target and up
// fixed. Sampled at 10 Hz it is 241 frames, as the plant's fly-through.
// Throws ConfigError when the bounds are so large that its numbers leave the
// +-1e12 a camera path allows.
constexpr double kOrbitPeriodS = 24.0;
constexpr int kOrbitKeyframes = 24;
CameraPath orbitPath(const Box3& bounds, double aspect, double fov_y_deg = kFitFovYDeg);
CameraPath orbitPath(const Box3& bounds, const WallConfig& wall, double fov_y_deg = kFitFovYDeg);

// The aspect fitView() and orbitPath() take for `wall`.
double wallAspect(const WallConfig& wall);

}  // namespace tessera
