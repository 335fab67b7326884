// Screen-space-error level selection: project each level's stored Hausdorff
// error to the nearest point of the node's box and keep the coarsest level
// under the pixel threshold (Guthe et al., seeds/001 sec. 6.2). Cost: O(levels)
// per node.
#include "selection/lod.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace tessera::selection {

double distanceToBox(const Box3& box, const glm::dvec3& eye) {
  double sum = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double below = box.min[a] - eye[a];
    const double above = eye[a] - box.max[a];
    const double gap = std::max({below, above, 0.0});
    sum += gap * gap;
  }
  return std::sqrt(sum);
}

double projectedErrorPx(double error_m, double distance_m, double near_m, double pixels_per_radian) {
  assert(near_m > 0.0 && "the near plane must be in front of the eye");
  return error_m * pixels_per_radian / std::max(distance_m, near_m);
}

LodChoice chooseLevel(const dataset::NodeRecord& node, double distance_m, const LodParams& params) {
  const bool leaf = node.child_count == 0;
  if (node.level_count == 0) return {leaf ? LodAction::kSkip : LodAction::kRefine, -1};
  if (!params.enabled) return leaf ? LodChoice{LodAction::kDraw, 0} : LodChoice{LodAction::kRefine, -1};
  // Errors grow with the level index, so scan from the coarsest down.
  for (int l = node.level_count - 1; l >= 0; --l) {
    const double px = projectedErrorPx(node.levels[l].error_m, distance_m, params.near_m, params.pixels_per_radian);
    if (px <= params.threshold_px) return {LodAction::kDraw, l};
  }
  return leaf ? LodChoice{LodAction::kDraw, 0} : LodChoice{LodAction::kRefine, -1};
}

}  // namespace tessera::selection
