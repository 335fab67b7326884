// Exact frustum culling: known boxes (inside, behind, straddling, beyond a
// corner where the plane-only test keeps them), random boxes around a far-off
// camera against an off-axis tile frustum compared with an independent
// reference (clip the box's faces by the frustum planes), and the selector
// keeping exactly the leaves whose boxes intersect.
#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "selection/box_frustum.h"
#include "selection/selector.h"
#include "test_hierarchy.h"

namespace tessera::selection {
namespace {

using testing::box;

// Reference: two convex solids meet when a face of one, clipped by the other,
// keeps a point, or when one lies inside the other (checked with a corner).
bool referenceIntersects(const Camera& cam, const Frustum& f, const Box3& b) {
  const FrustumPlanes planes = frustumPlanes(f);
  const glm::dmat3 rot(viewRotation(cam));
  glm::dvec3 c[8];
  for (int i = 0; i < 8; ++i) {
    const glm::dvec3 w((i & 4) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y, (i & 1) ? b.max.z : b.min.z);
    c[i] = rot * (w - cam.position);
  }
  const auto inside = [&](const glm::dvec3& p) {
    for (const glm::dvec4& pl : planes.planes)
      if (glm::dot(glm::dvec3(pl), p) + pl.w < -1e-9) return false;
    return true;
  };
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
  for (const auto& face : faces) {
    std::vector<glm::dvec3> poly{c[face[0]], c[face[1]], c[face[2]], c[face[3]]};
    for (const glm::dvec4& pl : planes.planes) {
      std::vector<glm::dvec3> out;
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const glm::dvec3 &p = poly[k], &q = poly[(k + 1) % poly.size()];
        const double dp = glm::dot(glm::dvec3(pl), p) + pl.w, dq = glm::dot(glm::dvec3(pl), q) + pl.w;
        if (dp >= 0) out.push_back(p);
        if ((dp >= 0) != (dq >= 0)) out.push_back(p + (q - p) * (dp / (dp - dq)));
      }
      poly.swap(out);
      if (poly.empty()) break;
    }
    if (!poly.empty()) return true;
  }
  // The frustum inside the box: test one frustum corner (the near bottom-left).
  const glm::dvec3 corner(f.left, f.bottom, -f.near_m);
  const glm::dmat3 to_world = glm::transpose(rot);
  const glm::dvec3 w = cam.position + to_world * corner;
  return w.x >= b.min.x && w.x <= b.max.x && w.y >= b.min.y && w.y <= b.max.y && w.z >= b.min.z && w.z <= b.max.z &&
         inside(corner);
}

bool referenceInside(const Camera& cam, const Frustum& f, const Box3& b) {
  const FrustumPlanes planes = frustumPlanes(f);
  const glm::dmat3 rot(viewRotation(cam));
  for (int i = 0; i < 8; ++i) {
    const glm::dvec3 w((i & 4) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y, (i & 1) ? b.max.z : b.min.z);
    const glm::dvec3 p = rot * (w - cam.position);
    for (const glm::dvec4& pl : planes.planes)
      if (glm::dot(glm::dvec3(pl), p) + pl.w < 0) return false;
  }
  return true;
}

// The camera-space plane-only test of common/camera.h, for comparison.
bool planeTestKeeps(const Camera& cam, const Frustum& f, const Box3& b) {
  const glm::dmat3 rot(viewRotation(cam));
  const glm::dvec3 axes[3] = {rot[0], rot[1], rot[2]};
  return boxMayBeVisible(frustumPlanes(f), rot * (b.center() - cam.position), axes, b.size() * 0.5);
}

Frustum symmetric(double half_w, double half_h, double near_m, double far_m) {
  Frustum f;
  f.left = -half_w;
  f.right = half_w;
  f.bottom = -half_h;
  f.top = half_h;
  f.near_m = near_m;
  f.far_m = far_m;
  return f;
}

TEST(FrustumCull, KnownBoxes) {
  const Camera cam;                                   // at the origin looking down -z
  const Frustum f = symmetric(1.0, 1.0, 1.0, 100.0);  // 90 degrees both ways
  const FrustumCuller culler(cam, f);
  EXPECT_EQ(culler.classify(box({-1, -1, -11}, {1, 1, -9})), BoxFrustum::kInside);
  EXPECT_EQ(culler.classify(box({-1, -1, 2}, {1, 1, 4})), BoxFrustum::kOutside);         // behind the eye
  EXPECT_EQ(culler.classify(box({-1, -1, -201}, {1, 1, -199})), BoxFrustum::kOutside);   // beyond far
  EXPECT_EQ(culler.classify(box({8, -1, -11}, {12, 1, -9})), BoxFrustum::kIntersect);    // across x = -z
  EXPECT_EQ(culler.classify(box({-1, -1, -1.5}, {1, 1, 0.5})), BoxFrustum::kIntersect);  // around the eye
  // Beyond the far right corner (x = 100, z = -100): the right plane keeps
  // it (x + z <= 0 at x = 101, z = -102) and the far plane keeps it (z up to
  // -99), but where z >= -100 the box starts at x = 101 > -z. The box's own
  // x axis separates it.
  const Box3 beside = box({101, -1, -102}, {105, 1, -99});
  EXPECT_TRUE(planeTestKeeps(cam, f, beside));
  EXPECT_FALSE(referenceIntersects(cam, f, beside));
  EXPECT_EQ(culler.classify(beside), BoxFrustum::kOutside);
}

TEST(FrustumCull, MatchesTheReferenceOnRandomBoxesFarFromTheOrigin) {
  // A 3x2 wall's bottom-right tile: a skewed sub-frustum, seen by a camera
  // 10^7 m from the origin looking down and sideways.
  WallConfig wall;
  wall.bottom_right_m = {3.0, 0, 0};
  wall.top_left_m = {0, 1.6, 0};
  wall.columns = 3;
  wall.rows = 2;
  wall.tile_width_px = 1000;
  wall.tile_height_px = 800;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) wall.tiles.push_back({c, r, r * 3 + c, {}});
  const glm::dvec3 eye(1e7, 2e7, -3e6);
  Camera cam = lookAt(eye, eye + glm::dvec3(1.0, -0.4, -2.0), {0, 1, 0}, 0.9);
  cam.near_m = 0.5;
  cam.far_m = 60.0;
  const Frustum f = tileFrustum(wall, cam, 5);
  const FrustumCuller culler(cam, f);

  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-50.0, 50.0), size(0.05, 8.0);
  int outside = 0, inside = 0, plane_only_false_keeps = 0;
  for (int i = 0; i < 20000; ++i) {
    const glm::dvec3 c = eye + glm::dvec3(pos(rng), pos(rng), pos(rng));
    const glm::dvec3 h(size(rng), size(rng), size(rng));
    const Box3 b = box(c - h, c + h);
    const bool ref = referenceIntersects(cam, f, b);
    const BoxFrustum got = culler.classify(b);
    ASSERT_EQ(got != BoxFrustum::kOutside, ref) << "box " << i;
    ASSERT_EQ(got == BoxFrustum::kInside, referenceInside(cam, f, b)) << "box " << i;
    outside += !ref;
    inside += got == BoxFrustum::kInside;
    plane_only_false_keeps += !ref && planeTestKeeps(cam, f, b);
  }
  // The sample exercises all three answers and the corner cases the plane
  // test gets wrong.
  EXPECT_GT(outside, 1000);
  EXPECT_GT(inside, 20);
  EXPECT_GT(20000 - outside - inside, 500);
  EXPECT_GT(plane_only_false_keeps, 20);
}

TEST(FrustumCull, SelectorKeepsExactlyTheLeavesThatIntersect) {
  const glm::dvec3 o(-4e6, 1e7, 5e5);
  const dataset::Hierarchy h = testing::makeOctree(box(o + glm::dvec3(-40), o + glm::dvec3(40)), 3);
  Camera cam = lookAt(o + glm::dvec3(-30, 12, 35), o + glm::dvec3(5, -3, 0), {0, 1, 0}, 0.7);
  cam.near_m = 0.2;
  cam.far_m = 70.0;
  SelectionView view;
  view.camera = cam;
  view.frustum = symmetric(0.2 * std::tan(0.35) * 1.6, 0.2 * std::tan(0.35), 0.2, 70.0);
  view.frustum.left *= 0.3;  // make it off-axis
  SelectionSettings s;
  s.visibility = VisibilityMode::kAll;
  s.lod = false;
  Selector sel(h);
  sel.begin(view, s);
  std::set<std::uint32_t> got, want;
  for (const DrawItem& d : sel.draws()) got.insert(d.node);
  for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
    if (h.nodes[i].child_count == 0 && referenceIntersects(cam, view.frustum, h.nodes[i].box)) want.insert(i);
  }
  EXPECT_EQ(got, want);
  EXPECT_GT(want.size(), 20u);
  EXPECT_LT(want.size(), 400u);
  EXPECT_EQ(sel.stats().nodes_drawn, want.size());
  EXPECT_GT(sel.stats().culled_frustum, 0u);
  // Frustum culling off: every leaf.
  s.frustum_culling = false;
  sel.begin(view, s);
  EXPECT_EQ(sel.draws().size(), 512u);
  EXPECT_EQ(sel.stats().culled_frustum, 0u);
}

}  // namespace
}  // namespace tessera::selection
