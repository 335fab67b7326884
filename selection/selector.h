// The choice of what one tile draws in one frame: frustum culling against the
// tile's sub-frustum, optional normal-cone back-face culling, screen-space-
// error level of detail over the HLOD tree, and a front of nodes ordered by a
// visibility priority that stops at a triangle budget (PLP, iWalk seeds/000
// ch. 4.2-4.3.1) or goes on with image-space tests until it is empty (cPLP,
// ch. 4.3.2). Levels that are not in memory fall back to coarser resident
// geometry and become fetch requests.
//
// Use, for one frame:
//
//   selector.begin(view, settings, resident);   // culling, LOD, the budgeted front
//   draw selector.draws();                      // fills colour and depth
//   while (!selector.done()) {                  // kConservative only
//     OcclusionBatch b = selector.takeBatch(256);  // may append draws: draw them first
//     test b's boxes against the depth buffer (another batch may be taken meanwhile)
//     selector.submitBatch(b, flags);           // appends the draws of visible nodes
//     draw the new draws
//   }
//
// draws() is only ever appended to during a frame, so a renderer keeps the
// count it has drawn and draws the rest after each call.
//
// Every tile of a wall makes the same level-of-detail choice for a node
// (invariant 1): the choice depends on the node, the camera and the whole
// wall's pixel density only. The visibility priority, the budget and the
// residency fallback are per tile and may differ; the priority never changes a
// level of detail.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "dataset/dataset_format.h"
#include "selection/box_frustum.h"
#include "selection/lod.h"
#include "selection/selection_view.h"

namespace tessera::selection {

enum class VisibilityMode : std::uint8_t {
  kAll,           // no visibility estimate: every node that survives culling, in node order, no budget
  kApproximate,   // PLP: the front in priority order, filling the triangle budget
  kConservative,  // cPLP: the front in priority order up to the budget, then image-space tests until it is empty
};

struct SelectionSettings {
  VisibilityMode visibility = VisibilityMode::kApproximate;
  // Triangles of the wanted levels the budgeted front may select; 0: no
  // limit. The wanted triangles never exceed it, with one exception:
  // kApproximate always takes its first drawable node, however large.
  // kApproximate leaves out a node that would exceed it and goes on with the
  // rest of the front (a smaller node may fit); kConservative stops there
  // and tests the rest. Ignored by kAll and by the test phase of
  // kConservative.
  std::uint64_t triangle_budget = 0;
  // kApproximate: the share of the budget kept for coarse levels. The front
  // fills triangle_budget x (1 - coarse_share) at the wanted levels; then
  // each node it left out that a priority ray reached gets its coarsest
  // level, in priority order, while the whole budget allows. A distant
  // region the wanted levels cannot afford is drawn roughly instead of not
  // at all. 0, or lod false: left out.
  double coarse_share = 0.0;
  bool frustum_culling = true;
  bool cone_culling = false;  // only for one-sided scenes
  // The selection of cone_culling false, with the draws of wholly
  // back-facing leaves marked (DrawItem::cone_away) for a renderer that culls
  // back faces and leaves them out of its main pass. Ignored when
  // cone_culling is set.
  bool cone_marking = false;
  bool lod = true;            // false: leaves at level 0, inner nodes always refined
  double threshold_px = 1.0;  // largest projected error on screen
  double ray_cutoff = 0.01;   // a priority ray stops when its contribution falls below this
  // Testing aid, the weaker front a negative control must fail: kApproximate
  // as iWalk's PLP first filled its budget (seeds/000 ch. 4.3.1), in mean
  // ray contribution order and stopped at the first node over the budget
  // (the rest left out, coarse_share ignored).
  bool stop_at_budget = false;
};

// Whether `level` of `node` is in memory and may be drawn this frame. Called
// from the thread that drives the selector. Empty: everything is resident.
using ResidencyFn = std::function<bool(std::uint32_t node, int level)>;

// One node level to draw. (node, level) is what to draw; (wanted_node,
// wanted_level) what the selection chose. They differ after a residency
// fallback: a coarser level of the same node, or an ancestor's level drawn in
// place of its whole subtree.
struct DrawItem {
  std::uint32_t node = 0;
  int level = 0;
  std::uint32_t wanted_node = 0;
  int wanted_level = 0;
  std::uint32_t triangles = 0;  // of (node, level)
  float priority = 0.0f;        // the wanted node's visibility priority
  // With SelectionSettings::cone_marking: every face of (node, level) is
  // back-facing from the eye (its normal cone).
  bool cone_away = false;
};

// A wanted level that was not resident, in the order the selection wanted
// them (highest priority first within each phase).
struct FetchRequest {
  std::uint32_t node = 0;
  int level = 0;
  float priority = 0.0f;
};

// Boxes (world metres) whose visibility against the depth buffer drawn so far
// the renderer must report, in order.
struct OcclusionCandidate {
  std::uint32_t node = 0;
  Box3 box;
};
struct OcclusionBatch {
  std::uint64_t id = 0;
  std::vector<OcclusionCandidate> candidates;
};

struct SelectionStats {
  std::uint64_t nodes_visited = 0;  // popped from the front and tested
  std::uint64_t nodes_visible = 0;  // visited and not culled (inner nodes included)
  std::uint64_t nodes_drawn = 0;    // draw items
  // Of the wanted levels of all visible wanted draws, and of the draw items:
  // triangles, or points for a point dataset.
  std::uint64_t triangles_wanted = 0;
  std::uint64_t triangles_drawn = 0;
  std::uint64_t culled_frustum = 0;
  std::uint64_t culled_cone = 0;
  std::uint64_t marked_cone = 0;            // draw items marked cone_away
  std::uint64_t triangles_marked_cone = 0;  // of those items
  std::uint64_t culled_occlusion = 0;
  std::uint64_t occlusion_tests = 0;  // boxes handed out in batches
  std::uint64_t occlusion_batches = 0;
  std::uint64_t near_plane_visible = 0;  // front nodes reaching the near plane: taken as visible untested
  bool budget_reached = false;
  std::uint64_t front_left = 0;         // front nodes the budget left out (kApproximate)
  std::uint64_t coarse_fill = 0;        // left-out nodes drawn at their coarsest level (coarse_share)
  std::uint64_t stalls = 0;             // wanted levels not resident
  std::uint64_t fallback_coarser = 0;   // drawn at a coarser resident level of the same node
  std::uint64_t fallback_ancestor = 0;  // an ancestor drawn in place of its subtree
  std::uint64_t fallback_none = 0;      // nothing resident to draw in its place
  std::uint64_t covered = 0;            // wanted draws inside an ancestor drawn in their place
  std::uint64_t rays = 0;
  std::uint64_t ray_node_visits = 0;
  double select_ms = 0.0;  // wall time spent inside this selector's calls
};

// Not thread-safe: one thread drives a Selector. Several Selectors (the render
// loop's, the look-ahead thread's) may share one Hierarchy, which they only
// read; it must outlive them. Scratch memory grows to the node count once and
// is reused by later frames.
class Selector {
 public:
  explicit Selector(const dataset::Hierarchy& hierarchy);

  // Starts a selection for `view` and runs it as far as it goes without
  // image-space tests: to the end for kAll, to the budget or the end of the
  // front otherwise. Clears the previous frame's draws, requests and stats.
  // Requires view.camera.near_m > 0 and view.frustum.near_m > 0.
  void begin(const SelectionView& view, const SelectionSettings& settings, ResidencyFn resident = {});

  // True when nothing is left to test: always after begin() except in
  // kConservative, where the front must be emptied and every batch submitted.
  bool done() const;

  // kConservative: pops up to `max_boxes` (> 0) nodes from the front in
  // priority order and returns those that survive culling and need a test.
  // Front nodes that reach the near plane are taken as visible without one,
  // which may append draws and refine nodes. An empty batch (no id) means the
  // front is empty; done() then depends only on batches still outstanding.
  OcclusionBatch takeBatch(std::size_t max_boxes);

  // Results for a batch from takeBatch() of this frame, in any order between
  // batches: visible[i] != 0 when some sample of candidates[i]'s box passed
  // the depth test (GL_ANY_SAMPLES_PASSED or a flag written by a box draw).
  // Visible nodes are drawn or refined; occluded ones are culled with their
  // subtrees. visible.size() must equal the candidate count.
  void submitBatch(const OcclusionBatch& batch, std::span<const std::uint32_t> visible);

  const std::vector<DrawItem>& draws() const { return draws_; }
  // Wanted draws with nothing resident to stand in for them (counted in
  // fallback_none): (node, level) is the wanted level, which is not
  // resident. A renderer that waits for it may draw it late; nothing overlaps
  // it (one that an ancestor came to stand in for later is dropped here and
  // counted as covered).
  const std::vector<DrawItem>& undrawn() const { return undrawn_; }
  const std::vector<FetchRequest>& fetchRequests() const { return fetches_; }
  const SelectionStats& stats() const { return stats_; }
  const SelectionView& view() const { return view_; }
  const SelectionSettings& settings() const { return settings_; }

  // The front priority of `node` this frame; 0 when no ray reached it or no
  // rays were cast. Budgeted kApproximate (PLP fills its budget by value for
  // cost): for a node drawn whole, the summed contribution of the rays that
  // reached it per triangle of its wanted level; for a node refined, the
  // largest float, so the front pops drawn nodes in falling priority. Else,
  // in [0, 1]: for a node drawn whole, the mean contribution of the rays; for
  // a node refined, the largest (an upper bound on its descendants').
  float priority(std::uint32_t node);

  // The level-of-detail choice for `node` this frame (see lod.h).
  LodChoice lodChoice(std::uint32_t node);

 private:
  struct NodeState {
    std::uint32_t stamp = 0;
    bool lod_known = false;
    bool cone_known = false;
    bool cone_away = false;
    bool inside = false;      // box wholly inside the frustum
    bool substitute = false;  // drawn in place of its subtree
    LodChoice lod;
    std::uint32_t ray_hits = 0;
    float ray_sum = 0.0f;
    float ray_max = 0.0f;
    std::uint32_t emitted_below = 0;  // draws emitted in this subtree, the node included
  };
  struct FrontEntry {
    float priority;
    std::uint32_t node;
    bool parent_inside;  // the parent's box was wholly inside the frustum
    bool checked;        // culling already passed (put back by the budget)
  };

  NodeState& state(std::uint32_t node);
  bool coneAway(std::uint32_t node);
  bool markedAway(std::uint32_t node);  // DrawItem::cone_away for a draw of `node`
  bool fillsBudget() const;             // budgeted kApproximate
  void push(std::uint32_t node, bool parent_inside);
  FrontEntry pop();
  // PLP after its front: the coarsest levels of left_out_ (coarse_share).
  void drawCoarsestLeftOut();
  bool survivesCulling(std::uint32_t node, bool parent_inside);
  void expand(std::uint32_t node);
  void emit(std::uint32_t node, int level);
  void addDraw(std::uint32_t node, int level, std::uint32_t wanted_node, int wanted_level);
  void coverUndrawn(std::uint32_t ancestor);
  void castRays();
  void traceRay(std::uint32_t node, double t0, double t1, const glm::dvec3& dir, const glm::dvec3& inv_dir,
                std::size_t sample, float& contribution);

  const dataset::Hierarchy& h_;
  SelectionView view_;
  SelectionSettings settings_;
  ResidencyFn resident_;
  LodParams lod_params_;
  std::optional<FrustumCuller> culler_;
  std::vector<NodeState> state_;
  std::uint32_t frame_ = 0;
  std::vector<FrontEntry> front_;     // a binary heap
  std::vector<FrontEntry> left_out_;  // PLP: the nodes over the budget, in priority order
  std::vector<DrawItem> draws_;
  std::vector<DrawItem> undrawn_;
  std::vector<FetchRequest> fetches_;
  SelectionStats stats_;
  std::uint64_t next_batch_id_ = 1;
  std::vector<std::uint64_t> outstanding_;  // ids of batches taken and not yet submitted
};

}  // namespace tessera::selection
