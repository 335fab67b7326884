// The conservative front (cPLP) through its data interface: boxes out,
// visible/occluded flags in, until the front is empty. The image-space test
// is another component's (render/); here a CPU test double stands in
// for it: OccluderDouble answers from the geometry the selection has handed
// out so far, treating chosen nodes as opaque quads on their front faces.
#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "selection/selector.h"
#include "test_hierarchy.h"

namespace tessera::selection {
namespace {

using testing::box;

// TEST DOUBLE of the GL occlusion test, valid only for a camera at the origin
// looking down -z: a box is occluded when it lies wholly behind the front
// face (z = box.max.z) of a drawn occluder node and all eight of its corners
// project inside that face's projection.
class OccluderDouble {
 public:
  OccluderDouble(const dataset::Hierarchy& h, std::set<std::uint32_t> occluders)
      : h_(h), occluders_(std::move(occluders)) {}

  // "Renders" draws()[drawn_..]: records the ones that occlude.
  void drawNew(const Selector& sel) {
    for (; drawn_ < sel.draws().size(); ++drawn_) {
      if (occluders_.count(sel.draws()[drawn_].node)) depth_.push_back(h_.nodes[sel.draws()[drawn_].node].box);
    }
  }

  std::vector<std::uint32_t> test(const OcclusionBatch& batch) const {
    std::vector<std::uint32_t> out;
    for (const OcclusionCandidate& c : batch.candidates) out.push_back(hidden(c.box) ? 0u : 1u);
    return out;
  }

 private:
  bool hidden(const Box3& b) const {
    for (const Box3& q : depth_) {
      const double zq = -q.max.z;  // depth of the quad
      if (-b.max.z <= zq) continue;
      bool all = true;
      for (int i = 0; i < 8 && all; ++i) {
        const double x = (i & 4) ? b.max.x : b.min.x, y = (i & 2) ? b.max.y : b.min.y;
        const double z = -((i & 1) ? b.max.z : b.min.z);
        all = x / z >= q.min.x / zq && x / z <= q.max.x / zq && y / z >= q.min.y / zq && y / z <= q.max.y / zq;
      }
      if (all) return true;
    }
    return false;
  }

  const dataset::Hierarchy& h_;
  std::set<std::uint32_t> occluders_;
  std::vector<Box3> depth_;
  std::size_t drawn_ = 0;
};

// 1: an opaque wall 5 m ahead; 2, 3: boxes hidden behind it; 4, 5: boxes
// that reach past its edge; 6: a transparent box around the eye.
dataset::Hierarchy wallScene() {
  const std::vector<Box3> leaves = {box({-4, -4, -5.1}, {4, 4, -5}),    box({-1, -1, -11}, {1, 1, -9}),
                                    box({2, -1, -12}, {3, 1, -10}),     box({7, -1, -11}, {8, 1, -9}),
                                    box({8.5, -1, -11}, {9.5, 1, -10}), box({-0.5, -0.5, -1.5}, {0.5, 0.5, 0.5})};
  std::uint32_t id = 1;
  return testing::makeFlat(box({-4, -4, -12}, {9.5, 4, 0.5}), leaves, [&](dataset::NodeRecord& n, bool) {
    testing::setLevels(n, {0.0f}, {100});
    n.visibility.fill(id == 6 ? 0 : 255);
    ++id;
  });
}

SelectionView view() {
  SelectionView v;
  v.frustum.left = v.frustum.bottom = -1.0;
  v.frustum.right = v.frustum.top = 1.0;
  v.frustum.near_m = v.camera.near_m = 1.0;
  v.frustum.far_m = v.camera.far_m = 100.0;
  v.ray_columns = v.ray_rows = 16;
  return v;
}

std::set<std::uint32_t> nodes(const Selector& sel) {
  std::set<std::uint32_t> out;
  for (const DrawItem& d : sel.draws()) out.insert(d.node);
  return out;
}

TEST(Conservative, TestsTheRestOfTheFrontAfterTheBudget) {
  const dataset::Hierarchy h = wallScene();
  SelectionSettings s;
  s.visibility = VisibilityMode::kConservative;
  s.triangle_budget = 100;  // the wall only
  Selector sel(h);
  sel.begin(view(), s);
  ASSERT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.draws()[0].node, 1u);
  EXPECT_TRUE(sel.stats().budget_reached);
  EXPECT_FALSE(sel.done());

  OccluderDouble gl(h, {1});
  gl.drawNew(sel);
  std::vector<std::uint32_t> tested;
  while (!sel.done()) {
    const OcclusionBatch b = sel.takeBatch(8);
    gl.drawNew(sel);  // the box around the eye is drawn untested
    for (const OcclusionCandidate& c : b.candidates) tested.push_back(c.node);
    if (b.candidates.empty()) continue;
    sel.submitBatch(b, gl.test(b));
    gl.drawNew(sel);
  }
  // Highest priority first (4, 5 seen by rays; 2, 3 behind the wall), and
  // never the box that contains the eye.
  EXPECT_EQ(tested, (std::vector<std::uint32_t>{4, 5, 2, 3}));
  EXPECT_EQ(nodes(sel), (std::set<std::uint32_t>{1, 4, 5, 6}));
  EXPECT_EQ(sel.stats().culled_occlusion, 2u);
  EXPECT_EQ(sel.stats().near_plane_visible, 1u);
  EXPECT_EQ(sel.stats().occlusion_tests, 4u);
  EXPECT_EQ(sel.stats().occlusion_batches, 1u);
}

TEST(Conservative, AllVisibleGivesEverythingAndBatchesMayOverlap) {
  const dataset::Hierarchy h = wallScene();
  SelectionSettings all;
  all.visibility = VisibilityMode::kAll;
  Selector reference(h);
  reference.begin(view(), all);
  const std::set<std::uint32_t> everything = nodes(reference);
  ASSERT_EQ(everything.size(), 6u);

  SelectionSettings s;
  s.visibility = VisibilityMode::kConservative;
  s.triangle_budget = 100;
  Selector sel(h);
  sel.begin(view(), s);
  // Two batches in flight, answered in reverse order.
  while (!sel.done()) {
    const OcclusionBatch first = sel.takeBatch(1);
    const OcclusionBatch second = sel.takeBatch(1);
    if (!second.candidates.empty()) {
      EXPECT_NE(first.id, second.id);
      sel.submitBatch(second, std::vector<std::uint32_t>{1});
    }
    if (!first.candidates.empty()) sel.submitBatch(first, std::vector<std::uint32_t>{1});
  }
  EXPECT_EQ(nodes(sel), everything);
  EXPECT_EQ(sel.stats().culled_occlusion, 0u);
  EXPECT_GE(sel.stats().occlusion_batches, 2u);
}

// The wall of wallScene() and, hidden behind it, an inner node (2) over
// eight leaves (3..10).
dataset::Hierarchy wallAndSubtree() {
  dataset::Hierarchy h;
  const auto add = [&](const Box3& b, std::uint32_t parent, std::uint8_t depth) {
    dataset::NodeRecord n;
    n.box = b;
    n.origin = b.min;
    n.parent = parent;
    n.depth = depth;
    n.visibility.fill(255);
    h.nodes.push_back(n);
  };
  add(box({-4, -4, -20}, {4, 4, -5}), dataset::kNoParent, 0);
  h.nodes[0].first_child = 1;
  h.nodes[0].child_count = 2;
  add(box({-4, -4, -5.1}, {4, 4, -5}), 0, 1);
  testing::setLevels(h.nodes[1], {0.0f}, {100});
  const Box3 inner = box({-2, -2, -20}, {2, 2, -16});
  add(inner, 0, 1);
  h.nodes[2].first_child = 3;
  h.nodes[2].child_count = 8;
  const glm::dvec3 mid = inner.center();
  for (int i = 0; i < 8; ++i) {
    add(box({i & 4 ? mid.x : inner.min.x, i & 2 ? mid.y : inner.min.y, i & 1 ? mid.z : inner.min.z},
            {i & 4 ? inner.max.x : mid.x, i & 2 ? inner.max.y : mid.y, i & 1 ? inner.max.z : mid.z}),
        2, 2);
    testing::setLevels(h.nodes.back(), {0.0f}, {100});
  }
  testing::finish(h);
  return h;
}

TEST(Conservative, OccludedInnerNodesTakeTheirSubtreeWithThem) {
  const dataset::Hierarchy h = wallAndSubtree();
  SelectionSettings s;
  s.visibility = VisibilityMode::kConservative;
  s.triangle_budget = 1;  // nothing fits: everything below the root is tested
  Selector sel(h);
  sel.begin(view(), s);
  EXPECT_TRUE(sel.draws().empty());
  EXPECT_EQ(sel.priority(1), 1.0f);
  EXPECT_EQ(sel.priority(2), 0.0f);  // the rays stop at the wall
  // One box per batch: the wall is tested against an empty depth buffer and
  // drawn; then the inner node is tested against the wall, and with it go
  // its eight leaves, never tested.
  OccluderDouble gl(h, {1});
  std::vector<std::uint32_t> tested;
  while (!sel.done()) {
    const OcclusionBatch b = sel.takeBatch(1);
    if (b.candidates.empty()) continue;
    tested.push_back(b.candidates[0].node);
    sel.submitBatch(b, gl.test(b));
    gl.drawNew(sel);
  }
  EXPECT_EQ(tested, (std::vector<std::uint32_t>{1, 2}));
  ASSERT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.draws()[0].node, 1u);
  EXPECT_EQ(sel.stats().culled_occlusion, 1u);
  // The same boxes in one batch: both are tested before the wall is drawn,
  // so both are visible, and the leaves are tested next, against the wall.
  sel.begin(view(), s);
  OccluderDouble gl2(h, {1});
  tested.clear();
  while (!sel.done()) {
    const OcclusionBatch b = sel.takeBatch(64);
    if (b.candidates.empty()) continue;
    for (const OcclusionCandidate& c : b.candidates) tested.push_back(c.node);
    sel.submitBatch(b, gl2.test(b));
    gl2.drawNew(sel);
  }
  EXPECT_EQ(tested, (std::vector<std::uint32_t>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10}));
  EXPECT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.stats().culled_occlusion, 8u);
}

}  // namespace
}  // namespace tessera::selection
