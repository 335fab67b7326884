// The selector on hierarchies built in memory: the on-screen error of every
// drawn node is under the threshold and the cut is the coarsest one (computed
// here independently), adjacent tiles of a bezel-free wall agree on every
// node across their seam, the triangle budget stops the front at a prefix of
// the priority order, priorities follow the visibility coefficients, levels
// that are not resident fall back, and coordinates 10^7 m from the origin
// choose as at the origin.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "selection/selector.h"
#include "test_hierarchy.h"

namespace tessera::selection {
namespace {

using testing::box;

WallConfig grid(int columns, int rows) {
  WallConfig w;
  w.bottom_right_m = {1.25 * columns, 0, 0};
  w.top_left_m = {0, 1.0 * rows, 0};
  w.columns = columns;
  w.rows = rows;
  w.tile_width_px = 1280;
  w.tile_height_px = 1024;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) w.tiles.push_back({c, r, r * columns + c, {}});
  return w;
}

// The distance and projected error, written out again from their definitions.
double testDistance(const Box3& b, const glm::dvec3& e) {
  double s = 0;
  for (int a = 0; a < 3; ++a) {
    const double g = e[a] < b.min[a] ? b.min[a] - e[a] : e[a] > b.max[a] ? e[a] - b.max[a] : 0.0;
    s += g * g;
  }
  return std::sqrt(s);
}
double testErrorPx(const dataset::NodeRecord& n, int level, const Camera& cam, double ppr) {
  const double d = std::max(testDistance(n.box, cam.position), cam.near_m);
  return n.levels[level].error_m * ppr / d;
}
double testWallPpr(const WallConfig& w, const Camera& cam) {
  return w.wallHeightPx() / (2.0 * std::tan(cam.fov_y_rad / 2));
}

std::vector<Camera> cameras(const glm::dvec3& o) {
  std::vector<Camera> out;
  const glm::dvec3 eyes[] = {{0, 0, 400}, {20, 30, 150}, {-90, 10, 70}, {5, -3, 20}, {0.5, 1.5, -2.5}};
  for (const glm::dvec3& e : eyes) {
    Camera c = lookAt(o + e, o + glm::dvec3(1, 2, -3), {0, 1, 0}, 0.8);
    c.near_m = 0.05;
    c.far_m = 2000;
    out.push_back(c);
  }
  return out;
}

TEST(Selector, EveryDrawIsUnderTheThresholdAndTheCutIsTheCoarsest) {
  const dataset::Hierarchy h = testing::makeOctree(box({-64, -64, -64}, {64, 64, 64}), 4);
  const WallConfig wall = grid(2, 2);
  for (double threshold : {1.0, 4.0}) {
    for (const Camera& cam : cameras({0, 0, 0})) {
      const SelectionView view = tileView(wall, cam, 1);
      const double ppr = testWallPpr(wall, cam);
      SelectionSettings s;
      s.visibility = VisibilityMode::kAll;
      s.threshold_px = threshold;
      Selector sel(h);
      sel.begin(view, s);
      std::set<std::uint32_t> drawn;
      for (const DrawItem& d : sel.draws()) {
        const dataset::NodeRecord& n = h.nodes[d.node];
        drawn.insert(d.node);
        EXPECT_EQ(d.level, d.wanted_level);
        const double px = testErrorPx(n, d.level, cam, ppr);
        if (n.child_count > 0 || d.level > 0) {
          EXPECT_LE(px, threshold) << "node " << d.node << " level " << d.level;
        }
        // The coarsest that qualifies: the next coarser one would not.
        if (d.level + 1 < n.level_count) {
          EXPECT_GT(testErrorPx(n, d.level + 1, cam, ppr), threshold);
        }
        // Its parent was refined because even its finest level was too coarse.
        if (n.parent != dataset::kNoParent) {
          EXPECT_GT(testErrorPx(h.nodes[n.parent], 0, cam, ppr), threshold);
        }
      }
      // A cut: every leaf the tile sees has exactly one drawn node on its path.
      const FrustumCuller culler(cam, view.frustum);
      std::size_t seen = 0;
      for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
        if (h.nodes[i].child_count != 0 || culler.classify(h.nodes[i].box) == BoxFrustum::kOutside) continue;
        ++seen;
        int on_path = 0;
        for (std::uint32_t a = i; a != dataset::kNoParent; a = h.nodes[a].parent) on_path += drawn.count(a);
        EXPECT_EQ(on_path, 1) << "leaf " << i;
      }
      EXPECT_GT(seen, 0u);
    }
  }
}

using DrawSet = std::map<std::uint32_t, int>;  // node -> level
DrawSet drawSet(const Selector& sel) {
  DrawSet out;
  for (const DrawItem& d : sel.draws()) out[d.node] = d.level;
  return out;
}

// Nodes drawn by tile a whose boxes reach into tile b must be drawn by b at
// the same level; returns the number of such nodes checked, or -1 on a mismatch.
int seamMismatches(const dataset::Hierarchy& h, const DrawSet& a, const DrawSet& b, const FrustumCuller& b_culler,
                   int& checked) {
  int bad = 0;
  for (const auto& [node, level] : a) {
    if (b_culler.classify(h.nodes[node].box) == BoxFrustum::kOutside) continue;
    ++checked;
    const auto it = b.find(node);
    if (it == b.end() || it->second != level) ++bad;
  }
  return bad;
}

TEST(Selector, AdjacentTilesAgreeAcrossTheirSeams) {
  const glm::dvec3 o(3e6, -2e6, 1e7);
  const dataset::Hierarchy h = testing::makeOctree(box(o - glm::dvec3(64), o + glm::dvec3(64)), 4);
  const WallConfig wall = grid(2, 2);
  const int pairs[4][2] = {{0, 1}, {2, 3}, {0, 2}, {1, 3}};  // left-right and top-bottom neighbours
  int checked = 0;
  for (const Camera& cam : cameras(o)) {
    SelectionSettings s;
    s.visibility = VisibilityMode::kApproximate;  // through the front, no budget
    std::vector<DrawSet> tiles;
    std::vector<FrustumCuller> cullers;
    for (int t = 0; t < 4; ++t) {
      Selector sel(h);
      const SelectionView v = tileView(wall, cam, t);
      sel.begin(v, s);
      tiles.push_back(drawSet(sel));
      cullers.emplace_back(cam, v.frustum);
    }
    for (const auto& p : pairs) {
      EXPECT_EQ(seamMismatches(h, tiles[p[0]], tiles[p[1]], cullers[p[1]], checked), 0);
      EXPECT_EQ(seamMismatches(h, tiles[p[1]], tiles[p[0]], cullers[p[0]], checked), 0);
    }
    // Each tile draws what one renderer of the whole wall draws inside it.
    Selector whole(h);
    whole.begin(wallView(wall, cam), s);
    const DrawSet all = drawSet(whole);
    for (int t = 0; t < 4; ++t) {
      DrawSet expect;
      for (const auto& [node, level] : all)
        if (cullers[t].classify(h.nodes[node].box) != BoxFrustum::kOutside) expect[node] = level;
      EXPECT_EQ(tiles[t], expect) << "tile " << t;
    }
  }
  EXPECT_GT(checked, 100);

  // The check has teeth: a tile choosing from its own pixel density (half
  // the wall's) disagrees with its neighbour at the seam.
  const Camera cam = cameras(o)[1];
  SelectionSettings s;
  SelectionView own = tileView(wall, cam, 0);
  own.pixels_per_radian *= 0.5;
  Selector a(h), b(h);
  a.begin(own, s);
  const SelectionView right = tileView(wall, cam, 1);
  b.begin(right, s);
  int teeth = 0;
  EXPECT_GT(seamMismatches(h, drawSet(a), drawSet(b), FrustumCuller(cam, right.frustum), teeth), 0);
}

dataset::Hierarchy variedCoverageOctree(int depth) {
  return testing::makeOctree(box({-64, -64, -64}, {64, 64, 64}), depth, [](dataset::NodeRecord& n, bool leaf) {
    testing::defaultLevels(n, leaf);
    // Coverage that varies from node to node, so priorities do too.
    for (std::size_t k = 0; k < n.visibility.size(); ++k) {
      n.visibility[k] = static_cast<std::uint8_t>(40 + (static_cast<int>(n.box.min.x + n.box.min.y * 3 + k) & 127));
    }
  });
}

TEST(Selector, PlpFillsItsBudgetInFallingValuePerTriangle) {
  const dataset::Hierarchy h = variedCoverageOctree(4);
  const SelectionView view = tileView(grid(2, 2), cameras({0, 0, 0})[2], 2, 0.004);
  SelectionSettings s;
  s.visibility = VisibilityMode::kApproximate;
  s.triangle_budget = h.total_triangles * 4;  // everything fits, in the budgeted order
  Selector sel(h);
  sel.begin(view, s);
  const std::vector<DrawItem> all = sel.draws();
  ASSERT_GT(all.size(), 20u);
  EXPECT_FALSE(sel.stats().budget_reached);
  for (std::size_t i = 1; i < all.size(); ++i) EXPECT_GE(all[i - 1].priority, all[i].priority);
  EXPECT_GT(all.front().priority, all.back().priority);
  // A node k with a smaller one after it, and a budget that ends just short
  // of k: k is left out and the rest of the front still fills the budget.
  // (Not the first node, which PLP takes whatever its size.)
  std::size_t k = 0, j = 0;
  for (std::size_t a = 1; a < all.size() && j == 0; ++a) {
    for (std::size_t b = a + 1; b < all.size(); ++b) {
      if (all[b].triangles < all[a].triangles) {
        k = a, j = b;
        break;
      }
    }
  }
  ASSERT_GT(j, 0u) << "the test scene needs levels of several sizes";
  std::uint64_t before = 0;
  for (std::size_t i = 0; i < k; ++i) before += all[i].triangles;
  s.triangle_budget = before + all[k].triangles - 1;
  sel.begin(view, s);
  const std::vector<DrawItem> got = sel.draws();
  ASSERT_GT(got.size(), k);
  for (std::size_t i = 0; i < k; ++i) EXPECT_EQ(got[i].node, all[i].node);
  for (std::size_t i = 1; i < got.size(); ++i) EXPECT_GE(got[i - 1].priority, got[i].priority);
  EXPECT_LE(sel.stats().triangles_wanted, s.triangle_budget);
  EXPECT_TRUE(sel.stats().budget_reached);
  EXPECT_TRUE(sel.done());
  std::set<std::uint32_t> drawn;
  for (const DrawItem& d : got) drawn.insert(d.node);
  EXPECT_EQ(drawn.count(all[k].node), 0u);
  EXPECT_EQ(drawn.count(all[j].node), 1u);
  // Filled: every node left out is larger than what the budget has left.
  const std::uint64_t room = s.triangle_budget - sel.stats().triangles_wanted;
  std::size_t left_out = 0;
  for (const DrawItem& d : all) {
    if (drawn.count(d.node) != 0) continue;
    ++left_out;
    EXPECT_GT(d.triangles, room) << "node " << d.node << " would have fit";
  }
  EXPECT_EQ(sel.stats().front_left, left_out);
  // The same selection twice gives the same draws, in the same order.
  sel.begin(view, s);
  ASSERT_EQ(sel.draws().size(), got.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(sel.draws()[i].node, got[i].node);
}

// The testing aid behind test_ooc_approximate.py's negative control: PLP as
// it first filled its budget, in mean ray contribution order and stopped at
// the first node over the budget, is exactly cPLP's seed without its tests;
// at some budgets the front that goes on past that node fills more of it.
TEST(Selector, StopAtBudgetIsTheConservativeSeedWithoutTests) {
  const dataset::Hierarchy h = variedCoverageOctree(4);
  const SelectionView view = tileView(grid(2, 2), cameras({0, 0, 0})[2], 2, 0.004);
  SelectionSettings s;
  s.visibility = VisibilityMode::kApproximate;
  Selector all(h);
  all.begin(view, s);  // no budget: what the view wants
  const std::uint64_t wanted = all.stats().triangles_wanted;
  int filled_more = 0;
  for (const std::uint64_t budget : {wanted / 8, wanted / 5, wanted / 3, wanted / 2, wanted * 2 / 3}) {
    SCOPED_TRACE(budget);
    s.triangle_budget = budget;
    s.visibility = VisibilityMode::kConservative;
    s.stop_at_budget = false;
    Selector seed(h);
    seed.begin(view, s);
    ASSERT_TRUE(seed.stats().budget_reached);
    ASSERT_FALSE(seed.done()) << "cPLP stops with a front left to test";
    s.visibility = VisibilityMode::kApproximate;
    s.stop_at_budget = true;
    Selector stopped(h);
    stopped.begin(view, s);
    EXPECT_TRUE(stopped.done());
    EXPECT_TRUE(stopped.stats().budget_reached);
    EXPECT_GT(stopped.stats().front_left, 0u);
    ASSERT_EQ(stopped.draws().size(), seed.draws().size());
    for (std::size_t i = 0; i < seed.draws().size(); ++i) {
      EXPECT_EQ(stopped.draws()[i].node, seed.draws()[i].node) << i;
      EXPECT_EQ(stopped.draws()[i].level, seed.draws()[i].level) << i;
    }
    s.stop_at_budget = false;
    Selector filled(h);
    filled.begin(view, s);
    EXPECT_LE(filled.stats().triangles_wanted, budget);
    filled_more += filled.stats().triangles_wanted > stopped.stats().triangles_wanted;
  }
  EXPECT_GT(filled_more, 0) << "no budget where the filled front differs: the test sees nothing";
}

// Looking down -z from the origin, 90 degrees wide, with one priority ray
// through the middle of each half of the view.
SelectionView twoRayView() {
  SelectionView v;
  v.frustum.left = v.frustum.bottom = -0.1;
  v.frustum.right = v.frustum.top = 0.1;
  v.frustum.near_m = v.camera.near_m = 0.1;
  v.frustum.far_m = v.camera.far_m = 100;
  v.ray_columns = 2;
  v.ray_rows = 1;
  return v;
}

TEST(Selector, PlpTakesTheCheaperOfTwoEquallyVisibleNodesFirst) {
  // Two 2 m cubes side by side, one priority ray through the middle of each;
  // the first has ten times the triangles.
  const dataset::Hierarchy h = testing::makeFlat(box({-3.5, -1, -6}, {3.5, 1, -4}),
                                                 {box({-3.5, -1, -6}, {-1.5, 1, -4}), box({1.5, -1, -6}, {3.5, 1, -4})},
                                                 [](dataset::NodeRecord& n, bool) {
                                                   testing::setLevels(n, {0.0f}, {n.box.min.x < 0 ? 1000u : 100u});
                                                 });
  const SelectionView v = twoRayView();
  SelectionSettings s;
  s.visibility = VisibilityMode::kApproximate;
  Selector sel(h);
  sel.begin(v, s);  // no budget: mean contributions, a tie broken by node id
  EXPECT_EQ(sel.priority(1), 1.0f);
  EXPECT_EQ(sel.priority(2), 1.0f);
  ASSERT_EQ(sel.draws().size(), 2u);
  EXPECT_EQ(sel.draws()[0].node, 1u);
  // A budget for one of them: the one with fewer triangles per ray.
  s.triangle_budget = 1050;
  sel.begin(v, s);
  EXPECT_FLOAT_EQ(sel.priority(1), 1.0f / 1000);
  EXPECT_FLOAT_EQ(sel.priority(2), 1.0f / 100);
  ASSERT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.draws()[0].node, 2u);
  EXPECT_EQ(sel.stats().front_left, 1u);
  s.triangle_budget = 1100;
  sel.begin(v, s);
  ASSERT_EQ(sel.draws().size(), 2u);
  EXPECT_EQ(sel.draws()[0].node, 2u);
  EXPECT_EQ(sel.draws()[1].node, 1u);
}

TEST(Selector, PlpKeepsAShareOfItsBudgetForTheCoarsestLevelsOfWhatItLeavesOut) {
  // Two 2 m cubes side by side, one priority ray through the middle of each,
  // and a third above them in view that no ray reaches. Level 0 (exact) is
  // wanted; level 1 is coarse.
  const dataset::Hierarchy h =
      testing::makeFlat(box({-3.5, -1, -6}, {3.5, 4, -4}),
                        {box({-3.5, -1, -6}, {-1.5, 1, -4}), box({1.5, -1, -6}, {3.5, 1, -4}),
                         box({-1, 2, -6}, {1, 4, -4})},
                        [](dataset::NodeRecord& n, bool) {
                          const bool big = n.box.min.x < 0;
                          testing::setLevels(n, {0.0f, 10.0f}, {big ? 1000u : 100u, big ? 40u : 10u});
                        });
  const SelectionView v = twoRayView();
  SelectionSettings s;
  s.visibility = VisibilityMode::kApproximate;
  s.triangle_budget = 1050;
  Selector sel(h);
  const auto drawn = [&] {
    std::vector<std::pair<std::uint32_t, int>> out;
    for (const DrawItem& d : sel.draws()) {
      EXPECT_EQ(d.level, d.wanted_level);
      out.emplace_back(d.node, d.level);
    }
    return out;
  };
  using Drawn = std::vector<std::pair<std::uint32_t, int>>;
  // No share: the cheaper cube at level 0 and nothing else (1000 + 100 and
  // 1000 + 1000 do not fit).
  sel.begin(v, s);
  ASSERT_GT(sel.priority(1), 0.0f);
  ASSERT_EQ(sel.priority(3), 0.0f);
  EXPECT_EQ(drawn(), (Drawn{{2, 0}}));
  EXPECT_EQ(sel.stats().front_left, 2u);
  EXPECT_EQ(sel.stats().coarse_fill, 0u);
  // A share: the front fills 1050 x 0.9 = 945 the same way; then the left-out
  // cube a ray reached gets its coarsest level; the one no ray reached does not.
  s.coarse_share = 0.1;
  sel.begin(v, s);
  EXPECT_EQ(drawn(), (Drawn{{2, 0}, {1, 1}}));
  EXPECT_EQ(sel.stats().coarse_fill, 1u);
  EXPECT_EQ(sel.stats().front_left, 1u);
  EXPECT_EQ(sel.stats().triangles_wanted, 140u);
  // The whole budget still bounds the coarse levels: 100 + 40 > 120.
  s.triangle_budget = 120;
  sel.begin(v, s);
  EXPECT_EQ(drawn(), (Drawn{{2, 0}}));
  EXPECT_EQ(sel.stats().front_left, 2u);
  EXPECT_LE(sel.stats().triangles_wanted, s.triangle_budget);
  // Without levels of detail, only level 0 is drawn: no share is kept.
  s.triangle_budget = 1050;
  s.lod = false;
  sel.begin(v, s);
  EXPECT_EQ(drawn(), (Drawn{{2, 0}}));
  EXPECT_EQ(sel.stats().coarse_fill, 0u);
  s.lod = true;
  // Conservative visibility ignores the share: its budget seeds the tests.
  s.visibility = VisibilityMode::kConservative;
  s.coarse_share = 0.5;
  SelectionSettings no_share = s;
  no_share.coarse_share = 0.0;
  sel.begin(v, no_share);
  const Drawn without = drawn();
  sel.begin(v, s);
  EXPECT_EQ(drawn(), without);
  EXPECT_EQ(sel.stats().coarse_fill, 0u);
}

TEST(Selector, ABudgetUnderOneNodeStillDrawsTheHighestPriorityNode) {
  const dataset::Hierarchy h = variedCoverageOctree(3);
  const SelectionView view = tileView(grid(2, 2), cameras({0, 0, 0})[2], 2, 0.004);
  SelectionSettings s;
  s.visibility = VisibilityMode::kApproximate;
  s.triangle_budget = h.total_triangles * 4;  // everything fits, in the budgeted order
  Selector sel(h);
  sel.begin(view, s);
  const std::vector<DrawItem> full = sel.draws();
  ASSERT_GT(full.size(), 2u);
  ASSERT_GT(full[0].triangles, 1u);
  EXPECT_FALSE(sel.stats().budget_reached);
  // PLP: the first node alone, over the budget; nothing after it.
  s.triangle_budget = 1;
  sel.begin(view, s);
  ASSERT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.draws()[0].node, full[0].node);
  EXPECT_EQ(sel.draws()[0].level, full[0].level);
  EXPECT_TRUE(sel.stats().budget_reached);
  EXPECT_EQ(sel.stats().front_left, full.size() - 1);
}

// Two leaves on the view axis, 2 m cubes at z in [-3, -1] and [-7, -5], and a
// third off to the side; one priority ray straight down -z.
dataset::Hierarchy occluderScene(std::uint8_t near_coverage, bool near_first) {
  const Box3 near_box = box({-1, -1, -3}, {1, 1, -1}), far_box = box({-1, -1, -7}, {1, 1, -5});
  const Box3 side = box({3, -1, -7}, {5, 1, -5});
  const std::vector<Box3> leaves =
      near_first ? std::vector<Box3>{near_box, far_box, side} : std::vector<Box3>{far_box, near_box, side};
  return testing::makeFlat(box({-1, -1, -7}, {5, 1, -1}), leaves, [&](dataset::NodeRecord& n, bool) {
    testing::setLevels(n, {0.0f}, {100});
    n.visibility.fill(n.box.max.z == -1 ? near_coverage : 255);
  });
}

SelectionView axisView() {
  SelectionView v;
  v.frustum.left = v.frustum.bottom = -0.1;
  v.frustum.right = v.frustum.top = 0.1;
  v.frustum.near_m = 0.1;
  v.camera.near_m = 0.1;
  v.frustum.far_m = v.camera.far_m = 100;
  v.ray_columns = v.ray_rows = 1;
  return v;
}

TEST(Selector, PrioritiesAccumulateOpacityAlongTheRays) {
  SelectionSettings s;
  s.visibility = VisibilityMode::kApproximate;
  for (bool near_first : {true, false}) {
    const std::uint32_t near_id = near_first ? 1 : 2, far_id = near_first ? 2 : 1;
    // Half covered: the ray crosses 2 m of a 2 m cube, its mean chord, so
    // exactly 1 - 128/255 of it reaches the far cube.
    const dataset::Hierarchy h = occluderScene(128, near_first);
    Selector sel(h);
    sel.begin(axisView(), s);
    EXPECT_EQ(sel.priority(near_id), 1.0f);
    EXPECT_FLOAT_EQ(sel.priority(far_id), static_cast<float>(1.0 - 128 / 255.0));
    EXPECT_EQ(sel.priority(3), 0.0f);  // no ray reached it
    ASSERT_EQ(sel.draws().size(), 3u);
    EXPECT_EQ(sel.draws()[0].node, near_id);
    EXPECT_EQ(sel.draws()[1].node, far_id);
    EXPECT_EQ(sel.stats().rays, 1u);
    // Opaque: the ray stops there; the far cube ties with the side one at 0
    // and the smaller id goes first.
    const dataset::Hierarchy opaque = occluderScene(255, near_first);
    Selector op(opaque);
    op.begin(axisView(), s);
    EXPECT_EQ(op.priority(far_id), 0.0f);
    ASSERT_EQ(op.draws().size(), 3u);
    EXPECT_EQ(op.draws()[0].node, near_id);
    EXPECT_EQ(op.draws()[1].node, std::min(far_id, 3u));
    // A budget of one node's triangles draws the occluder only.
    SelectionSettings budget = s;
    budget.triangle_budget = 150;
    op.begin(axisView(), budget);
    ASSERT_EQ(op.draws().size(), 1u);
    EXPECT_EQ(op.draws()[0].node, near_id);
    EXPECT_EQ(op.stats().front_left, 2u);
  }
}

// A root with its own levels and two leaves, all wanted at level 0 from 2 m.
dataset::Hierarchy residencyScene() {
  return testing::makeFlat(box({-2, -1, -6}, {2, 1, -4}), {box({-2, -1, -6}, {0, 1, -4}), box({0, -1, -6}, {2, 1, -4})},
                           [](dataset::NodeRecord& n, bool) {
                             testing::setLevels(n, {0.0f, 0.1f, 0.5f}, {800, 200, 50});
                           });
}

dataset::Hierarchy residencySceneWithRootLevels() {
  dataset::Hierarchy h = residencyScene();
  testing::setLevels(h.nodes[0], {1.0f, 2.0f}, {300, 80});
  testing::finish(h);
  return h;
}

SelectionView nearView() {
  SelectionView v;
  v.frustum.left = v.frustum.bottom = -0.1;
  v.frustum.right = v.frustum.top = 0.1;
  v.frustum.near_m = v.camera.near_m = 0.1;
  v.pixels_per_radian = 1000;
  return v;
}

TEST(Selector, NonResidentLevelsFallBackToCoarserOnes) {
  const dataset::Hierarchy h = residencySceneWithRootLevels();
  SelectionSettings s;
  s.visibility = VisibilityMode::kAll;
  Selector sel(h);
  sel.begin(nearView(), s, [](std::uint32_t node, int level) { return !(node == 1 && level == 0); });
  ASSERT_EQ(sel.draws().size(), 2u);
  EXPECT_EQ(sel.draws()[0].node, 1u);
  EXPECT_EQ(sel.draws()[0].level, 1);
  EXPECT_EQ(sel.draws()[0].wanted_level, 0);
  EXPECT_EQ(sel.draws()[0].triangles, 200u);
  EXPECT_EQ(sel.draws()[1].node, 2u);
  EXPECT_EQ(sel.draws()[1].level, 0);
  ASSERT_EQ(sel.fetchRequests().size(), 1u);
  EXPECT_EQ(sel.fetchRequests()[0].node, 1u);
  EXPECT_EQ(sel.fetchRequests()[0].level, 0);
  EXPECT_EQ(sel.stats().stalls, 1u);
  EXPECT_EQ(sel.stats().fallback_coarser, 1u);
  EXPECT_EQ(sel.stats().triangles_wanted, 1600u);
  EXPECT_EQ(sel.stats().triangles_drawn, 1000u);
  EXPECT_TRUE(sel.undrawn().empty());  // the coarser level stands in
  // Everything resident: no stalls, no requests.
  sel.begin(nearView(), s);
  EXPECT_EQ(sel.stats().stalls, 0u);
  EXPECT_TRUE(sel.fetchRequests().empty());
}

TEST(Selector, AnAncestorStandsInForItsWholeSubtree) {
  const dataset::Hierarchy h = residencySceneWithRootLevels();
  SelectionSettings s;
  s.visibility = VisibilityMode::kAll;
  Selector sel(h);
  // Nothing of leaf 1 is resident; the root's finest level is.
  sel.begin(nearView(), s, [](std::uint32_t node, int) { return node != 1; });
  ASSERT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.draws()[0].node, 0u);
  EXPECT_EQ(sel.draws()[0].level, 0);
  EXPECT_EQ(sel.draws()[0].wanted_node, 1u);
  EXPECT_EQ(sel.stats().fallback_ancestor, 1u);
  EXPECT_EQ(sel.stats().covered, 1u);  // leaf 2, resident, is inside the root's geometry
  ASSERT_EQ(sel.fetchRequests().size(), 1u);
  EXPECT_EQ(sel.fetchRequests()[0].node, 1u);
  EXPECT_TRUE(sel.undrawn().empty());

  // Leaf 1 drawn first: the root may no longer stand in for leaf 2, which
  // is then not drawn at all.
  sel.begin(nearView(), s, [](std::uint32_t node, int) { return node != 2; });
  ASSERT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.draws()[0].node, 1u);
  EXPECT_EQ(sel.stats().fallback_none, 1u);
  EXPECT_EQ(sel.stats().stalls, 1u);
  ASSERT_EQ(sel.fetchRequests().size(), 1u);
  EXPECT_EQ(sel.fetchRequests()[0].node, 2u);
  // What a renderer that waits for leaf 2 may draw once it is resident.
  ASSERT_EQ(sel.undrawn().size(), 1u);
  EXPECT_EQ(sel.undrawn()[0].node, 2u);
  EXPECT_EQ(sel.undrawn()[0].level, 0);
  EXPECT_EQ(sel.undrawn()[0].wanted_node, 2u);
  EXPECT_EQ(sel.undrawn()[0].wanted_level, 0);
  EXPECT_EQ(sel.undrawn()[0].triangles, h.nodes[2].levels[0].triangle_count);

  // The root becomes resident between leaf 1 (undrawn then) and leaf 2: it
  // stands in for leaf 2 and covers leaf 1, which is then no longer undrawn
  // (drawing it late would overlap the root's geometry).
  bool asked_for_2 = false;
  sel.begin(nearView(), s, [&](std::uint32_t node, int) {
    if (node == 2) asked_for_2 = true;
    return node == 0 && asked_for_2;
  });
  ASSERT_EQ(sel.draws().size(), 1u);
  EXPECT_EQ(sel.draws()[0].node, 0u);
  EXPECT_EQ(sel.draws()[0].wanted_node, 2u);
  EXPECT_TRUE(sel.undrawn().empty());
  EXPECT_EQ(sel.stats().covered, 1u);
  EXPECT_EQ(sel.stats().fallback_none, 0u);
  EXPECT_EQ(sel.stats().stalls, 2u);
  EXPECT_EQ(sel.fetchRequests().size(), 2u);

  // No ancestor with geometry: nothing to fall back to.
  const dataset::Hierarchy bare = residencyScene();
  Selector b(bare);
  b.begin(nearView(), s, [](std::uint32_t node, int) { return node != 1; });
  ASSERT_EQ(b.draws().size(), 1u);
  EXPECT_EQ(b.draws()[0].node, 2u);
  EXPECT_EQ(b.stats().fallback_none, 1u);
}

TEST(Selector, FarFromTheOriginChoosesAsAtTheOrigin) {
  const glm::dvec3 o(1e7, -1e7, 1e7);
  const dataset::Hierarchy here = testing::makeOctree(box({-64, -64, -64}, {64, 64, 64}), 4);
  const dataset::Hierarchy there = testing::makeOctree(box(o - glm::dvec3(64), o + glm::dvec3(64)), 4);
  const WallConfig wall = grid(2, 2);
  const std::vector<Camera> at_origin = cameras({0, 0, 0}), far = cameras(o);
  SelectionSettings s;
  s.visibility = VisibilityMode::kApproximate;
  for (std::size_t c = 0; c < at_origin.size(); ++c) {
    Selector a(here), b(there);
    a.begin(tileView(wall, at_origin[c], 3), s);
    b.begin(tileView(wall, far[c], 3), s);
    EXPECT_EQ(drawSet(a), drawSet(b)) << "camera " << c;
    EXPECT_FALSE(a.draws().empty());
  }
}

}  // namespace
}  // namespace tessera::selection
