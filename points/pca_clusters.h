// One coarser level of a point set: the PCA-split clustering of seed 003
// (Hopf and Ertl, sec. 4, Fig. 3) and each cluster's representative
// (eqs. 1-2), the splat that stands for its points.
//
// Clustering: start from one cluster; split the cluster of the largest
// distortion D^2 = sum |x_i - X|^2 in two by the plane through its centroid X
// normal to the principal axis of its points (the eigenvector of the largest
// eigenvalue of sum (x_i - X)(x_i - X)^T), until there are `target`
// clusters or no cluster has a distortion left (coincident points). The
// seed keeps the clusters in a skip list sorted by distortion; a binary heap
// gives the same O(log n) take-the-largest. A cluster is a range of one
// index array, split in place, and one pass over it partitions it and sums
// both halves' moments (size-weighted and plain sums of x and x x^T, taken
// about the parent's centroid for precision), so each split costs one pass
// over the cluster's points and nothing else: O(n log(target)) in all.
// Deterministic.
//
// Representative of cluster j (sizes s are radii here; every formula is
// invariant to the factor 2):
//   position  X_j = sum s_i x_i / sum s_i (eq. 1's weighted centroid; the
//             plain mean when every s_i is 0)
//   radius    scattered data (eq. 2): s_j = s_m + 0.5 sqrt(sum_{i != m}
//             s_i |x_i - X_j| / (|I_j| - 1)), m the largest point; the
//             extraction of the seed loses how far its radical reaches, and
//             this reading is the one whose units are metres and that the
//             text describes (a weighted average of sizes and distances,
//             scaled by 1/2, added to the largest size).
//             surfaces: s_j = max(s_m, sqrt(sum s_i^2)), the discs' area.
//   weight    w_j = sum s_i^2 w_i / s_j^2: the flux sum s_i^2 w_i is kept
//             (eq. 1), so cumulative blending of a level gives the light of
//             the points it stands for. Where w_j would pass kMaxWeight
//             (many points at one place), the radius grows to keep w_j
//             there: the seed's answer to saturation (sec. 4).
//   colour, scalar  flux-weighted means (weights s_i^2 w_i), rounded.
//   normal    the flux-weighted sum of the unit normals, made unit (zero
//             when they cancel or none is known).
//   extent    max_i (|x_i - X_j| + e_i): a bound on the distance from the
//             representative to every input point below it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "points/point_set.h"

namespace tessera::points {

constexpr double kMaxWeight = 1024.0;

enum class RadiusRule {
  kScattered,  // eq. 2: particles, blended
  kSurface,    // the area of the discs: samples of surfaces, opaque
};

struct ClusterStats {
  std::size_t clusters = 0;
  std::size_t splits = 0;
  // Clusters left with more than one point because their points coincide
  // (no axis to split along) when the target was not reached.
  std::size_t unsplittable = 0;
};

// The representatives of the PCA-split clustering of `in` into at most
// `target` clusters (at least 1), in the order of the index array (clusters
// split in place stay near each other). `cluster_of`, when given, receives
// each input point's cluster.
//
// `runs` > 0 (a speed-up for points in a spatially coherent order, such as
// Morton order): the splits start from runs of that many consecutive points
// instead of from one cluster, so a set clustered to a quarter of its size
// in runs of 64 costs about log2(16) passes over its points, not log2(n / 4);
// every cluster then lies inside one run. 0: the seed's algorithm as it is.
PointSet clusterPoints(const PointSet& in, std::size_t target, RadiusRule rule, ClusterStats* stats = nullptr,
                       std::vector<std::uint32_t>* cluster_of = nullptr, std::size_t runs = 0);

// The representative of the points `indices` of `in` (at least one), as
// clusterPoints makes it; appended to `out`.
void appendRepresentative(const PointSet& in, const std::uint32_t* indices, std::size_t count, RadiusRule rule,
                          PointSet& out);

// The principal axis (unit) of the symmetric 3x3 matrix `a` (row major):
// the eigenvector of its largest eigenvalue, by power iteration from the
// column of the largest diagonal entry; +x for the zero matrix.
glm::dvec3 principalAxis(const double a[9]);

}  // namespace tessera::points
