// The per-tile selection front: hierarchical frustum and normal-cone culling,
// HLOD refinement by screen-space error (seeds/001 sec. 6.2), a priority
// front bounded by a triangle budget (PLP, seeds/000 ch. 4.2-4.3.1, filling
// it by value for cost, a share kept for the coarsest levels of what it
// leaves out; priorities in selector_rays.cpp), the conservative
// continuation of a front stopped at the budget with batched
// image-space tests (cPLP, ch. 4.3.2), and the fallback to resident geometry.
// Cost: O(v log v) for v visited nodes, plus O(depth) per draw for the
// fallback bookkeeping.
#include "selection/selector.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <limits>

#include "common/clock.h"
#include "selection/normal_cone.h"

namespace tessera::selection {
namespace {

// The front pops the highest priority first, and of equal priorities the
// smallest node id, so a frame's order is fully determined.
bool lowerInFront(float pa, std::uint32_t na, float pb, std::uint32_t nb) {
  if (pa != pb) return pa < pb;
  return na > nb;
}

class Timer {
 public:
  explicit Timer(double& total_ms) : total_ms_(total_ms), start_(std::chrono::steady_clock::now()) {}
  ~Timer() { total_ms_ += msSince(start_); }

 private:
  double& total_ms_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace

Selector::Selector(const dataset::Hierarchy& hierarchy) : h_(hierarchy) {}

Selector::NodeState& Selector::state(std::uint32_t node) {
  NodeState& s = state_[node];
  if (s.stamp != frame_) {
    s = NodeState{};
    s.stamp = frame_;
  }
  return s;
}

LodChoice Selector::lodChoice(std::uint32_t node) {
  assert(node < h_.nodes.size());
  NodeState& s = state(node);
  if (!s.lod_known) {
    const dataset::NodeRecord& n = h_.nodes[node];
    s.lod = chooseLevel(n, distanceToBox(n.box, view_.camera.position), lod_params_);
    s.lod_known = true;
  }
  return s.lod;
}

bool Selector::fillsBudget() const {
  return settings_.visibility == VisibilityMode::kApproximate && settings_.triangle_budget > 0;
}

float Selector::priority(std::uint32_t node) {
  const LodChoice choice = lodChoice(node);
  const NodeState& s = state(node);
  if (s.ray_hits == 0) return 0.0f;
  if (fillsBudget() && !settings_.stop_at_budget) {
    // Value for cost: the rays' summed contribution (the node's expected
    // visible pixels, in rays) per triangle of the wanted level. Refining
    // draws nothing, so a node that a ray reached refines first.
    if (choice.action != LodAction::kDraw) return std::numeric_limits<float>::max();
    const std::uint32_t triangles = h_.nodes[node].levels[choice.level].triangle_count;
    return s.ray_sum / static_cast<float>(std::max<std::uint32_t>(triangles, 1));
  }
  if (choice.action != LodAction::kDraw) return s.ray_max;
  // The mean, kept under the maximum that float rounding of the sum might pass.
  return std::min(s.ray_sum / static_cast<float>(s.ray_hits), s.ray_max);
}

bool Selector::coneAway(std::uint32_t node) {
  NodeState& s = state(node);
  if (!s.cone_known) {
    const dataset::NodeRecord& n = h_.nodes[node];
    s.cone_away = coneFacesAway(n.box, n.cone_axis, n.cone_cos, view_.camera.position);
    s.cone_known = true;
  }
  return s.cone_away;
}

bool Selector::markedAway(std::uint32_t node) {
  return settings_.cone_marking && !settings_.cone_culling && coneAway(node);
}

void Selector::push(std::uint32_t node, bool parent_inside) {
  front_.push_back({priority(node), node, parent_inside, false});
  std::push_heap(front_.begin(), front_.end(), [](const FrontEntry& a, const FrontEntry& b) {
    return lowerInFront(a.priority, a.node, b.priority, b.node);
  });
}

Selector::FrontEntry Selector::pop() {
  std::pop_heap(front_.begin(), front_.end(), [](const FrontEntry& a, const FrontEntry& b) {
    return lowerInFront(a.priority, a.node, b.priority, b.node);
  });
  const FrontEntry e = front_.back();
  front_.pop_back();
  return e;
}

void Selector::begin(const SelectionView& view, const SelectionSettings& settings, ResidencyFn resident) {
  assert(view.camera.near_m > 0.0 && view.frustum.near_m > 0.0);
  view_ = view;
  settings_ = settings;
  resident_ = std::move(resident);
  lod_params_ = {view.pixels_per_radian, view.camera.near_m, settings.threshold_px, settings.lod};
  culler_.emplace(view.camera, view.frustum);
  if (state_.size() != h_.nodes.size()) {
    state_.assign(h_.nodes.size(), NodeState{});
    frame_ = 0;
  }
  if (++frame_ == 0) {  // the stamps wrapped: forget them all
    std::fill(state_.begin(), state_.end(), NodeState{});
    frame_ = 1;
  }
  front_.clear();
  draws_.clear();
  undrawn_.clear();
  fetches_.clear();
  outstanding_.clear();
  stats_ = SelectionStats{};
  Timer timer(stats_.select_ms);
  if (h_.nodes.empty()) return;

  if (settings_.visibility != VisibilityMode::kAll) castRays();
  push(0, false);
  const bool budgeted = settings_.visibility != VisibilityMode::kAll && settings_.triangle_budget > 0;
  // PLP draws its highest-priority node even when that node alone is over
  // the budget, so that a budget under one node's triangles still shows the
  // most likely visible geometry rather than nothing. cPLP needs no such
  // rule: what the budget leaves out is tested and drawn after.
  const bool first_always = settings_.visibility == VisibilityMode::kApproximate;
  // PLP keeps coarse_share of its budget for the nodes the rest leaves out.
  const bool coarse_fill = fillsBudget() && !settings_.stop_at_budget && settings_.lod && settings_.coarse_share > 0.0;
  const std::uint64_t main_budget = coarse_fill
                                        ? static_cast<std::uint64_t>(static_cast<double>(settings_.triangle_budget) *
                                                                     (1.0 - std::min(settings_.coarse_share, 1.0)))
                                        : settings_.triangle_budget;
  left_out_.clear();
  while (!front_.empty()) {
    FrontEntry e = pop();
    if (!e.checked && !survivesCulling(e.node, e.parent_inside)) continue;
    const LodChoice choice = lodChoice(e.node);
    if (budgeted && choice.action == LodAction::kDraw && !(first_always && stats_.triangles_wanted == 0) &&
        stats_.triangles_wanted + h_.nodes[e.node].levels[choice.level].triangle_count > main_budget) {
      stats_.budget_reached = true;
      if (fillsBudget() && settings_.stop_at_budget) {  // the weaker front of a negative control
        stats_.front_left += 1 + front_.size();
        front_.clear();
        break;
      }
      if (fillsBudget()) {  // PLP leaves this node out for now; a smaller one may still fit
        left_out_.push_back(e);
        continue;
      }
      // cPLP goes on from this node with image-space tests.
      e.checked = true;
      front_.push_back(e);
      std::push_heap(front_.begin(), front_.end(), [](const FrontEntry& a, const FrontEntry& b) {
        return lowerInFront(a.priority, a.node, b.priority, b.node);
      });
      break;
    }
    expand(e.node);
  }
  if (coarse_fill) {
    drawCoarsestLeftOut();
  } else {
    stats_.front_left += left_out_.size();
  }
  // Only cPLP stops with a front left, for its tests; PLP and kAll take
  // the front until it is empty.
  assert(front_.empty() || settings_.visibility == VisibilityMode::kConservative);
}

void Selector::drawCoarsestLeftOut() {
  for (const FrontEntry& e : left_out_) {
    const dataset::NodeRecord& n = h_.nodes[e.node];
    const int level = n.level_count - 1;
    // A node no priority ray reached is most likely hidden.
    if (e.priority <= 0.0f || stats_.triangles_wanted + n.levels[level].triangle_count > settings_.triangle_budget) {
      ++stats_.front_left;
      continue;
    }
    ++stats_.nodes_visible;
    ++stats_.coarse_fill;
    stats_.triangles_wanted += n.levels[level].triangle_count;
    emit(e.node, level);
  }
}

bool Selector::survivesCulling(std::uint32_t node, bool parent_inside) {
  ++stats_.nodes_visited;
  NodeState& s = state(node);
  s.inside = parent_inside;
  const dataset::NodeRecord& n = h_.nodes[node];
  if (settings_.frustum_culling && !parent_inside) {
    const BoxFrustum c = culler_->classify(n.box);
    if (c == BoxFrustum::kOutside) {
      ++stats_.culled_frustum;
      return false;
    }
    s.inside = c == BoxFrustum::kInside;
  }
  if (settings_.cone_culling && coneAway(node)) {
    ++stats_.culled_cone;
    return false;
  }
  return true;
}

void Selector::expand(std::uint32_t node) {
  ++stats_.nodes_visible;
  const LodChoice choice = lodChoice(node);
  const dataset::NodeRecord& n = h_.nodes[node];
  switch (choice.action) {
    case LodAction::kSkip:
      break;
    case LodAction::kDraw:
      stats_.triangles_wanted +=
          h_.isPoints() ? n.levels[choice.level].vertex_count : n.levels[choice.level].triangle_count;
      emit(node, choice.level);
      break;
    case LodAction::kRefine: {
      const bool inside = state(node).inside;
      for (std::uint32_t c = n.first_child; c < n.first_child + n.child_count; ++c) push(c, inside);
      break;
    }
  }
}

void Selector::addDraw(std::uint32_t node, int level, std::uint32_t wanted_node, int wanted_level) {
  const dataset::LevelRecord& drawn = h_.nodes[node].levels[level];
  const std::uint32_t tris = h_.isPoints() ? drawn.vertex_count : drawn.triangle_count;
  // Tested on the node drawn: tessera-build gives inner nodes no cone, so an
  // ancestor standing in for a leaf is not marked.
  const bool away = markedAway(node);
  draws_.push_back({node, level, wanted_node, wanted_level, tris, priority(wanted_node), away});
  ++stats_.nodes_drawn;
  stats_.triangles_drawn += tris;
  if (away) ++stats_.marked_cone, stats_.triangles_marked_cone += tris;
  for (std::uint32_t a = node; a != dataset::kNoParent; a = h_.nodes[a].parent) ++state(a).emitted_below;
}

void Selector::emit(std::uint32_t node, int level) {
  const auto resident = [&](std::uint32_t n, int l) { return !resident_ || resident_(n, l); };
  const bool wanted_resident = resident(node, level);
  if (!wanted_resident) {
    ++stats_.stalls;
    fetches_.push_back({node, level, priority(node)});
  }
  const dataset::NodeRecord& rec = h_.nodes[node];
  for (std::uint32_t a = rec.parent; a != dataset::kNoParent; a = h_.nodes[a].parent) {
    if (state(a).substitute) {
      ++stats_.covered;
      return;
    }
  }
  if (wanted_resident) {
    addDraw(node, level, node, level);
    return;
  }
  for (int l = level + 1; l < rec.level_count; ++l) {
    if (resident(node, l)) {
      ++stats_.fallback_coarser;
      addDraw(node, l, node, level);
      return;
    }
  }
  // An ancestor's HLOD covers this node's whole region, and its siblings'
  // too; it may stand in only while nothing inside it has been drawn, or the
  // two would overlap.
  for (std::uint32_t a = rec.parent; a != dataset::kNoParent; a = h_.nodes[a].parent) {
    NodeState& s = state(a);
    if (s.emitted_below > 0) break;
    const dataset::NodeRecord& an = h_.nodes[a];
    for (int l = 0; l < an.level_count; ++l) {
      if (resident(a, l)) {
        ++stats_.fallback_ancestor;
        s.substitute = true;
        addDraw(a, l, node, level);
        coverUndrawn(a);
        return;
      }
    }
  }
  ++stats_.fallback_none;
  undrawn_.push_back({node, level, node, level, rec.levels[level].triangle_count, priority(node), markedAway(node)});
}

// An ancestor that became resident during the selection stands in for a
// subtree in which some wanted draws found nothing resident before: they are
// covered now, and no longer undrawn.
void Selector::coverUndrawn(std::uint32_t ancestor) {
  const auto inside = [&](const DrawItem& d) {
    for (std::uint32_t a = h_.nodes[d.node].parent; a != dataset::kNoParent; a = h_.nodes[a].parent) {
      if (a == ancestor) return true;
    }
    return false;
  };
  const auto end = std::remove_if(undrawn_.begin(), undrawn_.end(), inside);
  const auto now_covered = static_cast<std::uint64_t>(undrawn_.end() - end);
  stats_.covered += now_covered;
  stats_.fallback_none -= now_covered;
  undrawn_.erase(end, undrawn_.end());
}

bool Selector::done() const { return front_.empty() && outstanding_.empty(); }

OcclusionBatch Selector::takeBatch(std::size_t max_boxes) {
  assert(max_boxes > 0);
  assert(settings_.visibility == VisibilityMode::kConservative || front_.empty());
  Timer timer(stats_.select_ms);
  OcclusionBatch batch;
  while (!front_.empty() && batch.candidates.size() < max_boxes) {
    const FrontEntry e = pop();
    if (!e.checked && !survivesCulling(e.node, e.parent_inside)) continue;
    const Box3& box = h_.nodes[e.node].box;
    if (culler_->reachesNearPlane(box)) {
      ++stats_.near_plane_visible;
      expand(e.node);
      continue;
    }
    batch.candidates.push_back({e.node, box});
  }
  if (!batch.candidates.empty()) {
    batch.id = next_batch_id_++;
    outstanding_.push_back(batch.id);
    ++stats_.occlusion_batches;
    stats_.occlusion_tests += batch.candidates.size();
  }
  return batch;
}

void Selector::submitBatch(const OcclusionBatch& batch, std::span<const std::uint32_t> visible) {
  assert(visible.size() == batch.candidates.size());
  const auto it = std::find(outstanding_.begin(), outstanding_.end(), batch.id);
  assert(it != outstanding_.end() && "a batch is submitted once, in the frame that took it");
  if (it == outstanding_.end()) return;
  outstanding_.erase(it);
  Timer timer(stats_.select_ms);
  for (std::size_t i = 0; i < batch.candidates.size(); ++i) {
    const std::uint32_t node = batch.candidates[i].node;
    assert(node < h_.nodes.size());
    if (visible[i] != 0) {
      expand(node);
    } else {
      ++stats_.culled_occlusion;
    }
  }
}

}  // namespace tessera::selection
