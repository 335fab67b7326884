// The fitted view and its orbit: for boxes from 10 cm at the origin to 1 km
// at 10^7 m, on walls wide, square-ish and tall, every corner of the box
// projects inside the whole wall's frustum (depth range included) and the box
// fills a good share of the view; the orbit keeps it so at every frame; the
// up axis, the depth range and the bounds of triangles follow their rules.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "common/camera_fit.h"
#include "common/wall.h"

namespace tessera {
namespace {

WallConfig wall(const char* name) { return loadWallConfig(std::string(TESSERA_SOURCE_DIR) + "/config/" + name); }

// A tall wall: one column of two 1080x1920 portrait panels.
WallConfig tallWall() {
  WallConfig w;
  w.bottom_left_m = {0, 0, 0};
  w.bottom_right_m = {0.675, 0, 0};
  w.top_left_m = {0, 2.4, 0};
  w.columns = 1, w.rows = 2;
  w.tile_width_px = 1080, w.tile_height_px = 1920;
  w.tiles = {{0, 0, 0, {}}, {0, 1, 1, {}}};
  return w;
}

Box3 box(glm::dvec3 center, glm::dvec3 size) {
  Box3 b;
  b.extend(center - 0.5 * size);
  b.extend(center + 0.5 * size);
  return b;
}

std::vector<glm::dvec3> corners(const Box3& b) {
  std::vector<glm::dvec3> c;
  for (int i = 0; i < 8; ++i) {
    c.push_back({i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y, i & 4 ? b.max.z : b.min.z});
  }
  return c;
}

// Where the box lands in the whole wall's view: every corner must be inside
// the frustum; `share` becomes the larger of the corners' spans across the
// view's width and height, as fractions of them.
struct Framing {
  bool inside = true;
  std::string why;
  double share = 0.0;
};

Framing frame(const Box3& b, const WallConfig& w, const Camera& camera) {
  const Frustum f = wallFrustum(w, camera);
  const glm::dmat3 rotation(viewRotation(camera));
  Framing out;
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
  for (const glm::dvec3& p : corners(b)) {
    const glm::dvec3 c = rotation * (p - camera.position);
    const double depth = -c.z;
    // On the near plane's window, where the frustum is [left,right]x[bottom,top].
    const double x = c.x / depth * f.near_m, y = c.y / depth * f.near_m;
    if (!(depth > f.near_m && depth < f.far_m) || !(x > f.left && x < f.right) || !(y > f.bottom && y < f.top)) {
      out.inside = false;
      out.why = "corner at depth " + std::to_string(depth) + " (near " + std::to_string(f.near_m) + ", far " +
                std::to_string(f.far_m) + "), x " + std::to_string(x / f.right) + ", y " + std::to_string(y / f.top) +
                " of the half-width and half-height";
    }
    x_lo = std::min(x_lo, x), x_hi = std::max(x_hi, x), y_lo = std::min(y_lo, y), y_hi = std::max(y_hi, y);
  }
  out.share = std::max((x_hi - x_lo) / (f.right - f.left), (y_hi - y_lo) / (f.top - f.bottom));
  return out;
}

struct Case {
  const char* name;
  Box3 bounds;
  // The least share of the view the box must span. The fit frames the
  // bounding sphere, so a compact box spans about half of the narrower
  // direction and a stick much less of a very wide wall (measured: 0.15 for
  // the stick on the 3x1 wall at 90 degrees, 0.32 for the terrain).
  double min_share;
};

std::vector<Case> cases() {
  return {
      {"10 cm cube at the origin", box({0, 0, 0}, {0.1, 0.1, 0.1}), 0.4},
      {"1 km cube at 10^7 m", box({1e7, -1e7, 1e7}, {1000, 1000, 1000}), 0.4},
      {"2 cm box at 10^7 m", box({1e7, 5e6, -3e6}, {0.02, 0.01, 0.015}), 0.4},
      {"the bunny's box", box({-0.0168, 0.110154, -0.0015}, {0.155699, 0.154334, 0.120674}), 0.4},
      {"the plant's site", box({0, 0, 20}, {200, 200, 40}), 0.4},
      {"10 km terrain, 50 m high", box({3e5, 4e6, 25}, {1e4, 1e4, 50}), 0.3},
      {"a long stick along x", box({0, 0, 0}, {10, 0.2, 0.2}), 0.14},
      {"a flat plate in yz", box({5, 5, 5}, {0.001, 2, 3}), 0.3},
  };
}

// The sine of the half-angle the bounding sphere subtends over the sine of
// the narrower half field of view of `w`: 1 / kFitMargin for a fitted view.
double sphereFill(const Box3& b, const WallConfig& w, const Camera& camera) {
  const FitSphere s = fitSphere(b);
  const Frustum f = wallFrustum(w, camera);
  const double half = std::min(std::atan(f.top / f.near_m), std::atan(f.right / f.near_m));
  return s.radius_m / glm::length(camera.position - s.center) / std::sin(half);
}

TEST(CameraFit, EveryCornerInViewOnEveryWallAndFov) {
  const std::vector<std::pair<const char*, WallConfig>> walls = {{"wall_2x2", wall("wall_2x2.json")},
                                                                 {"wall_3x1_bezels", wall("wall_3x1_bezels.json")},
                                                                 {"tall", tallWall()}};
  for (const auto& [wall_name, w] : walls) {
    for (double fov : {50.0, 20.0, 90.0, 0.5}) {
      for (const Case& c : cases()) {
        const ViewFit v = fitView(c.bounds, w, fov);
        const Framing f = frame(c.bounds, w, v.camera());
        SCOPED_TRACE(std::string(c.name) + " on " + wall_name + " at fov " + std::to_string(fov));
        EXPECT_TRUE(f.inside) << f.why;
        EXPECT_GT(f.share, c.min_share);
        EXPECT_LT(f.share, 1.0);
        // (Within 1e-6: a 2 cm box at 10^7 m has its eye rounded to 2 nm.)
        EXPECT_NEAR(sphereFill(c.bounds, w, v.camera()), 1.0 / kFitMargin, 1e-6);
      }
    }
  }
}

TEST(CameraFit, LooksAtTheCentreFromTheFrontAboveAtTheFittingDistance) {
  const Box3 b = box({1e7, 2, 3}, {0.1, 0.1, 0.1});
  const WallConfig w = wall("wall_2x2.json");
  const ViewFit v = fitView(b, w);
  EXPECT_EQ(v.target, b.center());
  EXPECT_EQ(v.up, glm::dvec3(0, 1, 0));
  EXPECT_EQ(v.fov_y_deg, kFitFovYDeg);
  const double r = fitSphere(b).radius_m;
  EXPECT_NEAR(r, 0.05 * std::sqrt(3.0), 1e-9);
  // The wall is wider than high: the vertical half-angle, 25 degrees, binds.
  EXPECT_NEAR(v.distance_m, kFitMargin * r / std::sin(25.0 * M_PI / 180.0), 1e-12);
  EXPECT_NEAR(glm::length(v.eye - v.target), v.distance_m, 1e-8);
  const glm::dvec3 dir = glm::normalize(v.eye - v.target);
  EXPECT_NEAR(std::asin(dir.y), kFitElevationDeg * M_PI / 180.0, 1e-6);  // above
  EXPECT_GT(dir.z, 0.0);                                                 // in front (+Z, as ParaView's first view)
  EXPECT_GT(dir.x, 0.0);                                                 // and turned to the right
  // The camera looks straight at the centre.
  const Camera c = v.camera();
  EXPECT_NEAR(glm::dot(c.forward(), -dir), 1.0, 1e-12);
}

TEST(CameraFit, DepthRangeFollowsTheSceneSize) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const double r = fitSphere(c.bounds).radius_m;
    const DepthRange d = fitDepthRange(c.bounds);
    EXPECT_DOUBLE_EQ(d.near_m, kNearPerRadius * r);
    EXPECT_DOUBLE_EQ(d.far_m, kFarPerRadius * r);
    const ViewFit v = fitView(c.bounds, 1.25, 0.2);
    EXPECT_LT(v.depth.near_m, v.distance_m - r);
    EXPECT_GT(v.depth.far_m, v.distance_m + r);
  }
  // The depth range of the plant scale was 0.1 .. 5000 m; a 10 cm model now
  // gets a near plane far inside it, a 10 km one a far plane beyond it.
  EXPECT_LT(fitDepthRange(box({0, 0, 0}, {0.1, 0.1, 0.1})).near_m, 1e-4);
  EXPECT_GT(fitDepthRange(box({0, 0, 0}, {1e4, 1e4, 1e4})).far_m, 1e6);
}

TEST(CameraFit, UpIsTheThinAxisOfAFlatSceneElseY) {
  EXPECT_EQ(fitUpAxis(box({0, 0, 20}, {200, 200, 40})), glm::dvec3(0, 0, 1));        // the plant
  EXPECT_EQ(fitUpAxis(box({0, 0, 0}, {0.156, 0.154, 0.121})), glm::dvec3(0, 1, 0));  // the bunny
  EXPECT_EQ(fitUpAxis(box({0, 0, 0}, {0.001, 2, 3})), glm::dvec3(1, 0, 0));
  EXPECT_EQ(fitUpAxis(box({0, 0, 0}, {10, 0.2, 0.2})), glm::dvec3(0, 1, 0));  // a stick: no flat side
  EXPECT_EQ(fitUpAxis(box({0, 0, 0}, {1, 1, 1})), glm::dvec3(0, 1, 0));
  EXPECT_EQ(fitUpAxis(Box3{}), glm::dvec3(0, 1, 0));
  // Z up: the front view looks along +Y, so the eye sits at -Y.
  const ViewFit v = fitView(box({0, 0, 20}, {200, 200, 40}), 1.25);
  EXPECT_LT(v.eye.y, 0.0);
  EXPECT_GT(v.eye.z, 20.0);
}

TEST(CameraFit, DegenerateBoxesStillGiveACamera) {
  for (const Box3& b : {Box3{}, box({4, 5, 6}, {0, 0, 0}), box({1e7, 0, 0}, {0, 0, 0})}) {
    const ViewFit v = fitView(b, 1.25);
    EXPECT_GT(v.distance_m, 0.0);
    EXPECT_GT(glm::length(v.eye - v.target), 0.0);
    EXPECT_GT(v.depth.far_m, v.depth.near_m);
    EXPECT_NO_THROW(orbitPath(b, 1.25));
  }
  EXPECT_EQ(fitSphere(Box3{}).center, glm::dvec3(0.0));
  EXPECT_EQ(fitSphere(Box3{}).radius_m, 1.0);
  // Halves before sums: a box near the largest doubles has a finite sphere.
  const FitSphere huge = fitSphere(box({0, 0, 0}, {1e308, 1e308, 0}));
  EXPECT_TRUE(std::isfinite(huge.radius_m));
  // Its orbit cannot be a camera path (numbers beyond 1e12): a clear refusal.
  EXPECT_THROW(orbitPath(box({0, 0, 0}, {1e12, 1e12, 1e12}), 1.25), ConfigError);
}

TEST(CameraFit, OrbitTurnsOnceKeepingTheBoxInViewAtEveryFrame) {
  const WallConfig w = wall("wall_2x2_small.json");
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const CameraPath path = orbitPath(c.bounds, w);
    ASSERT_EQ(path.keyframes().size(), static_cast<std::size_t>(kOrbitKeyframes + 1));
    EXPECT_DOUBLE_EQ(path.durationS(), kOrbitPeriodS);
    const ViewFit v = fitView(c.bounds, w);
    const Keyframe& first = path.keyframes().front();
    EXPECT_EQ(first.eye, v.eye);  // frame 0 is the fitted view, bit for bit
    EXPECT_EQ(first.target, v.target);
    EXPECT_EQ(first.up, v.up);
    const Keyframe& last = path.keyframes().back();
    EXPECT_LT(glm::length(last.eye - first.eye), 1e-9 * (1.0 + glm::length(first.eye)));
    double swept_rad = 0.0;
    glm::dvec3 previous = first.eye - first.target;
    for (int k = 0; k <= 240; ++k) {  // 10 Hz, as run_wall.sh plays it
      const Camera camera = path.sample(path.frameTime(k, 10.0), v.depth.near_m, v.depth.far_m);
      const Framing f = frame(c.bounds, w, camera);
      ASSERT_TRUE(f.inside) << "frame " << k << ": " << f.why;
      EXPECT_GT(f.share, c.min_share) << "frame " << k;
      // The spline through the keyframes stays on the circle within 0.4%
      // (its end segments, with reflected control points, dip the most).
      const glm::dvec3 offset = camera.position - v.target;
      EXPECT_NEAR(glm::length(offset) / v.distance_m, 1.0, 5e-3) << "frame " << k;
      swept_rad += std::acos(std::clamp(glm::dot(glm::normalize(offset), glm::normalize(previous)), -1.0, 1.0));
      previous = offset;
    }
    // One whole turn of the eye about the up axis: 360 degrees of azimuth at
    // 20 degrees of elevation sweep 2 pi cos(20 deg) of arc on the unit sphere.
    EXPECT_NEAR(swept_rad, 2.0 * M_PI * std::cos(kFitElevationDeg * M_PI / 180.0), 1e-2);
  }
}

TEST(CameraFit, WrittenOrbitParsesBackToTheSameCameras) {
  const Box3 b = box({1e7, -3e6, 12.5}, {0.02, 0.03, 0.01});
  const CameraPath path = orbitPath(b, 1.25);
  const CameraPath again = CameraPath::parse(path.toText(), "written");
  ASSERT_EQ(again.keyframes().size(), path.keyframes().size());
  for (int k = 0; k <= 240; ++k) {
    const Camera a = path.sample(path.frameTime(k, 10.0), 1e-6, 10.0);
    const Camera c = again.sample(again.frameTime(k, 10.0), 1e-6, 10.0);
    ASSERT_EQ(a.position, c.position) << k;
    ASSERT_EQ(a.orientation, c.orientation) << k;
    ASSERT_EQ(a.fov_y_rad, c.fov_y_rad) << k;
  }
}

TEST(CameraFit, TriangleBoundsLeaveOutUnusedVertices) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {100, 100, 100}, {-5, -5, -5}};
  m.indices = {0, 1, 2};
  const Box3 b = triangleBounds(m);
  EXPECT_EQ(b.min, glm::dvec3(0, 0, 0));
  EXPECT_EQ(b.max, glm::dvec3(1, 2, 0));
  m.indices.clear();
  EXPECT_TRUE(triangleBounds(m).empty());
}

}  // namespace
}  // namespace tessera
