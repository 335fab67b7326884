// Normal-cone back-face culling: exact angle budgets on either side of 90
// degrees, the never-cull cases, a sampled check that a culled node has no
// face turned to the eye, and the selector dropping back-facing leaves.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "selection/normal_cone.h"
#include "selection/selector.h"
#include "test_hierarchy.h"

namespace tessera::selection {
namespace {

using testing::box;

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(NormalCone, AngleBudget) {
  // A unit cube 10 m down -z: radius sqrt(3)/2, spread asin(0.0866) = 4.968 deg.
  const Box3 b = box({-0.5, -0.5, -10.5}, {0.5, 0.5, -9.5});
  const glm::dvec3 eye(0, 0, 0);
  const double spread = std::asin(std::sqrt(3.0) / 2 / 10) / kDeg;
  // Normals pointing away from the eye (-z): back-facing while
  // half-angle + spread < 90.
  const glm::vec3 away(0, 0, -1);
  EXPECT_TRUE(coneFacesAway(b, away, static_cast<float>(std::cos((89.0 - spread) * kDeg)), eye));
  EXPECT_FALSE(coneFacesAway(b, away, static_cast<float>(std::cos((90.5 - spread) * kDeg)), eye));
  EXPECT_TRUE(coneFacesAway(b, away, 1.0f, eye));  // one flat face turned away
  // Tilting the axis by g uses up g of the budget.
  const glm::vec3 tilted(static_cast<float>(std::sin(30 * kDeg)), 0.0f, static_cast<float>(-std::cos(30 * kDeg)));
  EXPECT_TRUE(coneFacesAway(b, tilted, static_cast<float>(std::cos((59.0 - spread) * kDeg)), eye));
  EXPECT_FALSE(coneFacesAway(b, tilted, static_cast<float>(std::cos((60.5 - spread) * kDeg)), eye));
  // Facing the eye, or edge-on, never.
  EXPECT_FALSE(coneFacesAway(b, glm::vec3(0, 0, 1), 1.0f, eye));
  EXPECT_FALSE(coneFacesAway(b, glm::vec3(1, 0, 0), 1.0f, eye));
}

TEST(NormalCone, NeverCullCases) {
  const Box3 b = box({-0.5, -0.5, -10.5}, {0.5, 0.5, -9.5});
  EXPECT_FALSE(coneFacesAway(b, glm::vec3(0, 0, -1), -1.0f, {0, 0, 0}));     // the dataset's "no cone"
  EXPECT_FALSE(coneFacesAway(b, glm::vec3(0, 0, -1), 0.0f, {0, 0, 0}));      // a hemisphere of normals
  EXPECT_FALSE(coneFacesAway(b, glm::vec3(0, 0, 0), 1.0f, {0, 0, 0}));       // no axis
  EXPECT_FALSE(coneFacesAway(b, glm::vec3(0, 0, -1), 1.0f, {0, 0, -10}));    // eye inside
  EXPECT_FALSE(coneFacesAway(b, glm::vec3(0, 0, -1), 1.0f, {0.8, 0, -10}));  // eye inside the sphere
}

TEST(NormalCone, CulledNodesHaveNoFaceTurnedToTheEye) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(-20.0, 20.0), half(0.1, 3.0), cosine(0.0, 1.0);
  int culled = 0;
  for (int i = 0; i < 4000; ++i) {
    const glm::dvec3 c(pos(rng), pos(rng), pos(rng)), h(half(rng), half(rng), half(rng));
    const Box3 b = box(c - h, c + h);
    glm::dvec3 axis(u(rng), u(rng), u(rng));
    if (glm::length(axis) < 0.1) continue;
    axis = glm::normalize(axis);
    const float cc = static_cast<float>(cosine(rng));
    const glm::dvec3 eye(pos(rng) * 0.2, pos(rng) * 0.2, pos(rng) * 0.2);
    if (!coneFacesAway(b, glm::vec3(axis), cc, eye)) continue;
    ++culled;
    // Sample normals on the cone's rim (the worst case) and points of the box.
    const glm::dvec3 p =
        glm::normalize(glm::cross(axis, std::abs(axis.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0)));
    const glm::dvec3 q = glm::cross(axis, p);
    const double sin_a = std::sqrt(1.0 - static_cast<double>(cc) * cc);
    for (int k = 0; k < 64; ++k) {
      const double phi = 2 * std::numbers::pi * k / 64;
      const glm::dvec3 n = axis * static_cast<double>(cc) + (p * std::cos(phi) + q * std::sin(phi)) * sin_a;
      for (int m = 0; m < 27; ++m) {
        const glm::dvec3 f(m % 3 * 0.5, m / 3 % 3 * 0.5, m / 9 * 0.5);
        const glm::dvec3 point = b.min + f * b.size();
        ASSERT_GT(glm::dot(n, point - eye), 0.0) << "case " << i;
      }
    }
  }
  EXPECT_GT(culled, 100);
}

TEST(NormalCone, SelectorDropsBackFacingLeaves) {
  // Four leaves in a row down -z, their faces turned +z (towards the eye)
  // except leaves 2 and 4, turned -z.
  std::vector<Box3> leaves;
  for (int i = 0; i < 4; ++i) leaves.push_back(box({-2.0 + i, -0.5, -10.5}, {-1.0 + i, 0.5, -9.5}));
  int k = 0;
  const dataset::Hierarchy h =
      testing::makeFlat(box({-2, -0.5, -10.5}, {2, 0.5, -9.5}), leaves, [&](dataset::NodeRecord& n, bool) {
        testing::setLevels(n, {0.0f}, {100});
        n.cone_axis = glm::vec3(0, 0, k % 2 ? -1.0f : 1.0f);
        n.cone_cos = 0.9f;
        ++k;
      });
  SelectionView view;
  view.frustum.left = view.frustum.bottom = -1.0;
  view.frustum.right = view.frustum.top = 1.0;
  view.frustum.near_m = 0.1;
  SelectionSettings s;
  s.visibility = VisibilityMode::kAll;
  s.cone_culling = true;
  Selector sel(h);
  sel.begin(view, s);
  ASSERT_EQ(sel.draws().size(), 2u);
  EXPECT_EQ(sel.draws()[0].node, 1u);
  EXPECT_EQ(sel.draws()[1].node, 3u);
  EXPECT_EQ(sel.stats().culled_cone, 2u);
  s.cone_culling = false;
  sel.begin(view, s);
  ASSERT_EQ(sel.draws().size(), 4u);
  for (const DrawItem& d : sel.draws()) EXPECT_FALSE(d.cone_away);
  // Marking selects what no culling selects, and flags the leaves culling drops.
  s.cone_marking = true;
  sel.begin(view, s);
  ASSERT_EQ(sel.draws().size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(sel.draws()[i].node, i + 1);
    EXPECT_EQ(sel.draws()[i].cone_away, i % 2 == 1) << "leaf " << i + 1;
  }
  EXPECT_EQ(sel.stats().culled_cone, 0u);
  EXPECT_EQ(sel.stats().marked_cone, 2u);
  EXPECT_EQ(sel.stats().triangles_marked_cone, 200u);
  // Culling wins over marking.
  s.cone_culling = true;
  sel.begin(view, s);
  ASSERT_EQ(sel.draws().size(), 2u);
  EXPECT_EQ(sel.stats().marked_cone, 0u);
}

}  // namespace
}  // namespace tessera::selection
