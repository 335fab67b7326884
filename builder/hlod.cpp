// Levels of detail of each leaf (iWalk, 000 ch. 3.3: vertex clustering, or
// meshopt's edge collapse) and the HLOD of each inner node (001 sec. 4.1, 4.3:
// the simplified union of one level of each child), each level's error
// measured against what it stands for (level_errors.h), encoded as payloads.
// Cost: O(n log n) simplification a level, a few thousand distance queries.
#include <algorithm>
#include <cassert>
#include <mutex>

#include "builder/builder.h"
#include "builder/level_errors.h"
#include "builder/level_normals.h"
#include "builder/vertex_clustering.h"

namespace tessera::builder {

bool Builder::encodeLevels(TreeNode* node, std::vector<LodLevel>& levels) {
  CpuTimer timer(encode_cpu_);
  node->payloads.resize(levels.size());
  node->errors_m.clear();
  node->level_triangles.clear();
  for (std::size_t l = 0; l < levels.size(); ++l) {
    std::string why;
    if (!dataset::encodePayload(dataset::MeshView::of(levels[l].mesh), node->box, payload_options_, node->payloads[l],
                                why)) {
      fail("node at depth " + std::to_string(node->depth) + " level " + std::to_string(l) + ": " + why);
      return false;
    }
    node->errors_m.push_back(levels[l].error_m);
    node->level_triangles.push_back(levels[l].mesh.triangleCount());
  }
  return true;
}

void Builder::buildLeaf(const std::shared_ptr<LoadedCell>& loaded, const std::uint8_t* records, std::size_t count,
                        TreeNode* node) {
  std::vector<LodLevel> levels(1);
  {
    CpuTimer timer(leaf_cpu_);
    decodeRecords(records, count, layout_, levels[0].mesh);
    if (--loaded->leaves_left == 0) releaseLoaded(*loaded);
    weldVertices(levels[0].mesh);
    levels[0].error_m = 0.f;
    if (options_.lod == LodMethod::kMeshopt) buildLodChain(levels, chain_, node->region);
    if (options_.lod == LodMethod::kCluster) {
      buildClusterChain(levels, std::vector<float>(levels[0].mesh.positions.size(), 0.f), node->box, chain_);
    }
    measureErrors(levels, 1, {&levels[0].mesh}, 0.f, node->box);
    refreshNormals(levels, 1);
  }
  if (!encodeLevels(node, levels)) return;
  Mesh to_measure;
  if (options_.visibility) {  // the normal cone (001 sec. 6.2) and what the GL thread draws
    CpuTimer timer(leaf_cpu_);
    node->cone = computeNormalCone(levels[0].mesh);
    node->has_cone = true;
    std::vector<float> errors_m;
    std::vector<const Mesh*> meshes;
    for (const LodLevel& l : levels) errors_m.push_back(l.error_m), meshes.push_back(&l.mesh);
    to_measure = leafCoverageProxy(meshes, errors_m, node->box);
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (options_.lod != LodMethod::kNone) node->coarsest = hlodInput(levels);
    node->levels_ready = true;
    results_bytes_ += resultBytes(*node);
    if (options_.visibility) {
      results_bytes_ += meshBytes(to_measure);
      visibility_jobs_.push_back({node, std::move(to_measure)});
      visibility_cv_.notify_one();
    } else {
      node->visibility.fill(255);
      node->visibility_ready = true;
    }
    if (node->parent) childDone(node->parent);
  }
  cv_.notify_all();
}

void Builder::childDone(TreeNode* node) {
  if (--node->children_pending > 0) return;
  if (options_.lod == LodMethod::kNone) {
    node->levels_ready = true;  // inner nodes without geometry of their own
    if (node->parent) childDone(node->parent);
    return;
  }
  submitTask(node->key, [this, node] { buildInner(node); });
}

std::size_t Builder::hlodInputLevel(const std::vector<std::uint64_t>& triangle_counts) const {
  assert(!triangle_counts.empty());
  const std::uint64_t share = std::max<std::uint64_t>(options_.max_triangles_per_leaf / 16, 1);
  std::size_t l = 0;
  while (l + 1 < triangle_counts.size() && triangle_counts[l + 1] >= share) ++l;
  return l;
}

LodLevel Builder::hlodInput(std::vector<LodLevel>& levels) const {
  std::vector<std::uint64_t> counts;
  for (const LodLevel& l : levels) counts.push_back(l.mesh.triangleCount());
  return std::move(levels[hlodInputLevel(counts)]);
}

// An inner node's own levels: the simplified union of one level of each child
// (HLOD), then the chain; each level's error = max(those children's levels'
// errors) + its measured distance from their union.
std::vector<LodLevel> Builder::innerLevels(std::vector<LodLevel> coarse, const Box3& box, const Box3& region) const {
  std::vector<const LodLevel*> inputs;
  std::vector<const Mesh*> gathered_meshes;
  std::uint64_t gathered = 0;
  float max_child_error = 0.f;
  for (const LodLevel& l : coarse) {
    inputs.push_back(&l);
    gathered_meshes.push_back(&l.mesh);
    gathered += l.mesh.triangleCount();
    max_child_error = std::max(max_child_error, l.error_m);
  }
  const std::size_t target =
      static_cast<std::size_t>(std::min<std::uint64_t>(options_.max_triangles_per_leaf, gathered / 2));
  if (options_.lod == LodMethod::kCluster) {
    std::vector<LodLevel> levels = clusterGathered(inputs, box, std::max<std::size_t>(target, 1), chain_);
    measureErrors(levels, 0, gathered_meshes, max_child_error, box);
    refreshNormals(levels, 0);
    return levels;
  }
  std::vector<LodLevel> levels;
  levels.push_back(simplifyGathered(inputs, std::max<std::size_t>(target, 1), region));
  buildLodChain(levels, chain_, region);  // cuts locked, as the leaves': a step they stop ends the chain
  measureErrors(levels, 0, gathered_meshes, max_child_error, box);
  refreshNormals(levels, 0);
  return levels;
}

void Builder::measureErrors(std::vector<LodLevel>& levels, std::size_t first, const std::vector<const Mesh*>& finest,
                            float base_error_m, const Box3& box) const {
  if (options_.lod == LodMethod::kNone) return;
  CpuTimer timer(level_error_cpu_);
  measureLevelErrors(levels, first, finest, base_error_m, boxSeed(box));
}

void Builder::refreshNormals(std::vector<LodLevel>& levels, std::size_t first) const {
  if (options_.level_normals_crease_deg < 0.0 || !layout_.normals) return;
  const CreaseNormalRule rule(options_.level_normals_crease_deg);
  for (std::size_t l = first; l < levels.size(); ++l) refreshLevelNormals(levels[l].mesh, rule);
}

void Builder::buildInner(TreeNode* node) {
  std::vector<LodLevel> levels;
  {
    CpuTimer timer(hlod_cpu_);
    std::vector<LodLevel> coarse;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& c : node->children) coarse.push_back(std::move(c->coarsest));
    }
    levels = innerLevels(std::move(coarse), node->box, node->region);
    // A parent's coarsest error is at least its children's coarsest too
    // (their chains may go further than the parent's): a bound raised is
    // still a bound. mergeNode (add) does the same from the written children.
    float children_coarsest = 0.f;
    for (const auto& c : node->children) {
      if (!c->errors_m.empty()) children_coarsest = std::max(children_coarsest, c->errors_m.back());
    }
    if (!levels.empty()) levels.back().error_m = std::max(levels.back().error_m, children_coarsest);
  }
  if (!encodeLevels(node, levels)) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    node->coarsest = hlodInput(levels);
    node->levels_ready = true;
    results_bytes_ += resultBytes(*node);
    if (node->parent) childDone(node->parent);
  }
  cv_.notify_all();
}

}  // namespace tessera::builder
