// Level-of-detail choice by screen-space error (Guthe et al., seeds/001
// sec. 6.2, "HLOD selection"). A node level's object-space error e_m seen from
// distance d_m projects to about e_m * pixels_per_radian / d_m pixels. The
// pixel density is the whole wall's (wallPixelsPerRadian() in
// selection_view.h), never a tile's, and d_m is the distance from the eye to
// the node's box, so every tile of a wall makes the same choice for a node
// (DESIGN invariant 1).
#pragma once

#include <cstdint>

#include <glm/vec3.hpp>

#include "dataset/dataset_format.h"

namespace tessera::selection {

// Euclidean distance in metres from `eye` to the nearest point of `box`; 0
// when the eye is inside or on it. Double precision throughout, so boxes
// 10^7 m from the origin keep millimetre distances (invariant 7).
double distanceToBox(const Box3& box, const glm::dvec3& eye);

// Projected size in pixels of an error of `error_m` metres at `distance_m`.
// The distance is clamped to `near_m` (> 0): nothing nearer than the near
// plane is drawn, so no visible point of a box is closer, and an eye inside a
// box gets the largest error any of its geometry can show, e * ppr / near.
double projectedErrorPx(double error_m, double distance_m, double near_m, double pixels_per_radian);

struct LodParams {
  double pixels_per_radian = 1000.0;  // the whole wall's, see wallPixelsPerRadian()
  double near_m = 0.1;                // the camera's near plane
  double threshold_px = 1.0;          // largest projected error allowed on screen
  bool enabled = true;                // false: every leaf at level 0, inner nodes always refined
};

enum class LodAction : std::uint8_t {
  kSkip,    // nothing to draw here: a leaf without geometry
  kDraw,    // draw `level` of this node (for an inner node, its HLOD of the whole subtree)
  kRefine,  // draw the children instead
};

struct LodChoice {
  LodAction action = LodAction::kSkip;
  int level = -1;  // for kDraw: the wanted level, 0 the finest
};

// The choice for one node seen from `distance_m` (distanceToBox()):
// the coarsest level whose projected error is <= threshold_px. An inner node
// none of whose levels qualifies (or with no levels) is refined; a leaf none
// of whose levels qualifies draws level 0, the best it has.
LodChoice chooseLevel(const dataset::NodeRecord& node, double distance_m, const LodParams& params);

}  // namespace tessera::selection
