// Visibility priorities by sparse ray casting (iWalk, seeds/000 ch. 4.3.1):
// rays through a coarse grid of the view start with contribution 1, pass the
// HLOD cut front to back, give each node they enter their current
// contribution, and are attenuated by each drawn node they cross according to
// its visibility coefficient for the sample direction nearest to the ray.
// A node is modelled as a uniform absorber whose mean transmittance over its
// projection is 1 - coverage: crossing a chord of length s lets
// (1 - coverage)^(s / L) through, L = volume / projected area being the mean
// chord. Cost: O(rays x nodes entered per ray), each entry one slab test per child.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "selection/selector.h"

namespace tessera::selection {
namespace {

// The parameter interval [t0, t1] of the ray eye + t dir inside `box`,
// intersected with [lo, hi]; false when empty. Differences are taken before
// the division so that huge coordinates keep their precision.
bool slab(const Box3& box, const glm::dvec3& eye, const glm::dvec3& dir, const glm::dvec3& inv_dir, double lo,
          double hi, double& t0, double& t1) {
  for (int a = 0; a < 3; ++a) {
    const double lo_d = box.min[a] - eye[a], hi_d = box.max[a] - eye[a];
    if (dir[a] == 0.0) {
      if (lo_d > 0.0 || hi_d < 0.0) return false;
      continue;
    }
    double ta = lo_d * inv_dir[a], tb = hi_d * inv_dir[a];
    if (ta > tb) std::swap(ta, tb);
    lo = std::max(lo, ta);
    hi = std::min(hi, tb);
    if (lo > hi) return false;
  }
  t0 = lo;
  t1 = hi;
  return true;
}

// Transmittance of a node with coverage `coverage` along a chord of `length`.
float transmittance(const Box3& box, const glm::dvec3& dir, double length, double coverage) {
  if (coverage <= 0.0) return 1.0f;
  const glm::dvec3 s = box.size();
  const double volume = s.x * s.y * s.z;
  const double area = s.y * s.z * std::abs(dir.x) + s.x * s.z * std::abs(dir.y) + s.x * s.y * std::abs(dir.z);
  const double scale = std::max({s.x, s.y, s.z});
  // A flat box is crossed all at once: its whole coverage applies.
  const double depth = area > 0.0 && volume > 1e-12 * scale * scale * scale ? length * area / volume : 1.0;
  return static_cast<float>(std::pow(1.0 - std::min(coverage, 1.0), depth));
}

}  // namespace

void Selector::castRays() {
  const int cols = view_.ray_columns, rows = view_.ray_rows;
  if (cols <= 0 || rows <= 0) return;
  const Frustum& f = view_.frustum;
  const glm::dmat3 to_world = glm::mat3_cast(glm::normalize(view_.camera.orientation));
  const glm::dvec3 eye = view_.camera.position;
  const dataset::NodeRecord& root = h_.nodes[0];
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      const glm::dvec3 cam = glm::normalize(glm::dvec3(f.left + (i + 0.5) / cols * (f.right - f.left),
                                                       f.bottom + (j + 0.5) / rows * (f.top - f.bottom), -f.near_m));
      const glm::dvec3 dir = to_world * cam;
      const glm::dvec3 inv_dir(dir.x != 0.0 ? 1.0 / dir.x : 0.0, dir.y != 0.0 ? 1.0 / dir.y : 0.0,
                               dir.z != 0.0 ? 1.0 / dir.z : 0.0);
      // Only the part of the ray between the near and far planes is drawn.
      const double t_near = f.near_m / -cam.z, t_far = f.far_m / -cam.z;
      ++stats_.rays;
      double t0, t1;
      if (!slab(root.box, eye, dir, inv_dir, t_near, t_far, t0, t1)) continue;
      // Coefficients are stored for directions pointing towards the viewer.
      const std::size_t sample = dataset::nearestSampleDirection(glm::vec3(-dir));
      float contribution = 1.0f;
      traceRay(0, t0, t1, dir, inv_dir, sample, contribution);
    }
  }
}

void Selector::traceRay(std::uint32_t node, double t0, double t1, const glm::dvec3& dir, const glm::dvec3& inv_dir,
                        std::size_t sample, float& contribution) {
  if (settings_.cone_culling && coneAway(node)) return;  // wholly back-facing: transparent
  NodeState& s = state(node);
  ++stats_.ray_node_visits;
  ++s.ray_hits;
  s.ray_sum += contribution;
  s.ray_max = std::max(s.ray_max, contribution);
  const LodChoice choice = lodChoice(node);
  const dataset::NodeRecord& n = h_.nodes[node];
  if (choice.action == LodAction::kDraw) {
    contribution *= transmittance(n.box, dir, t1 - t0, n.visibility[sample] / 255.0);
    return;
  }
  if (choice.action != LodAction::kRefine) return;
  struct Hit {
    double t0, t1;
    std::uint32_t node;
  };
  std::array<Hit, dataset::kMaxChildren> hits;
  std::size_t count = 0;
  for (std::uint32_t c = n.first_child; c < n.first_child + n.child_count; ++c) {
    double c0, c1;
    if (slab(h_.nodes[c].box, view_.camera.position, dir, inv_dir, t0, t1, c0, c1)) hits[count++] = {c0, c1, c};
  }
  // Front to back, ties by node id; insertion sort of at most 8 entries.
  for (std::size_t k = 1; k < count; ++k) {
    const Hit x = hits[k];
    std::size_t m = k;
    for (; m > 0 && (hits[m - 1].t0 > x.t0 || (hits[m - 1].t0 == x.t0 && hits[m - 1].node > x.node)); --m) {
      hits[m] = hits[m - 1];
    }
    hits[m] = x;
  }
  for (std::size_t k = 0; k < count && contribution >= settings_.ray_cutoff; ++k) {
    traceRay(hits[k].node, hits[k].t0, hits[k].t1, dir, inv_dir, sample, contribution);
  }
}

}  // namespace tessera::selection
