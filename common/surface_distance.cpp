// Sampled surface distances through a uniform triangle grid (see the header).
#include "common/surface_distance.h"

#include <algorithm>
#include <cmath>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "common/radix_sort.h"

namespace tessera {

namespace {

// The closest point of triangle abc to p, by the Voronoi regions of its
// vertices, edges and face.
glm::dvec3 closestOnTriangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + ab * (d1 / (d1 - d3));
  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// SplitMix64 (Steele, Lea, Flood 2014): the same numbers on every platform,
// which the standard distributions do not promise.
struct SplitMix {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double unit() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
};

// A box corner as floats, rounded outwards.
glm::vec3 below(const glm::dvec3& v) { return glm::vec3(v) - 1e-6f * glm::max(glm::abs(glm::vec3(v)), glm::vec3(1.f)); }
glm::vec3 above(const glm::dvec3& v) { return glm::vec3(v) + 1e-6f * glm::max(glm::abs(glm::vec3(v)), glm::vec3(1.f)); }

}  // namespace

TriangleGrid::TriangleGrid(const TriangleCorners& corners) : corners_(corners) {
  const std::size_t count = corners.size() / 3;
  glm::dvec3 top(-1e300);
  lo_ = glm::dvec3(1e300);
  for (const glm::dvec3& p : corners) lo_ = glm::min(lo_, p), top = glm::max(top, p);
  if (count == 0) {
    first_.assign(2, 0);
    return;
  }
  const glm::dvec3 size = glm::max(top - lo_, glm::dvec3(1e-9));
  // About eight cells a triangle over the box's volume, at most 256 a side;
  // coarser where the triangles would be listed too often (large triangles
  // over fine cells, or many on one spot): at most 32 listings a triangle.
  cell_ = 0.5 * std::cbrt(size.x * size.y * size.z / static_cast<double>(count));
  cell_ = std::max({cell_, size.x / 256.0, size.y / 256.0, size.z / 256.0});
  std::vector<glm::ivec3> lo_cell(count), hi_cell(count);
  box_lo_.resize(count);
  box_hi_.resize(count);
  for (std::size_t t = 0; t < count; ++t) {
    const glm::dvec3 &a = corners[3 * t], &b = corners[3 * t + 1], &c = corners[3 * t + 2];
    // Float boxes rounded outwards: a rejection by them is never wrong.
    box_lo_[t] = below(glm::min(a, glm::min(b, c)));
    box_hi_[t] = above(glm::max(a, glm::max(b, c)));
  }
  for (;;) {
    for (int a = 0; a < 3; ++a) n_[a] = std::max(1, static_cast<int>(std::ceil(size[a] / cell_)));
    std::uint64_t listings = 0;
    for (std::size_t t = 0; t < count; ++t) {
      lo_cell[t] = cellOf(glm::dvec3(box_lo_[t]));
      hi_cell[t] = cellOf(glm::dvec3(box_hi_[t]));
      const glm::ivec3 span = hi_cell[t] - lo_cell[t] + 1;
      listings +=
          static_cast<std::uint64_t>(span.x) * static_cast<std::uint64_t>(span.y) * static_cast<std::uint64_t>(span.z);
    }
    if (listings <= 32 * static_cast<std::uint64_t>(count) || (n_[0] == 1 && n_[1] == 1 && n_[2] == 1)) break;
    cell_ *= 2.0;
  }
  const std::size_t cells = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
  // Two passes (count, then fill) into one array: no vector per cell.
  seen_.assign(count, 0);
  first_.assign(cells + 1, 0);
  for (std::size_t t = 0; t < count; ++t) {
    for (int z = lo_cell[t].z; z <= hi_cell[t].z; ++z)
      for (int y = lo_cell[t].y; y <= hi_cell[t].y; ++y)
        for (int x = lo_cell[t].x; x <= hi_cell[t].x; ++x) ++first_[index(x, y, z) + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) first_[c + 1] += first_[c];
  items_.resize(first_[cells]);
  std::vector<std::uint32_t> at(first_.begin(), first_.end() - 1);
  for (std::size_t t = 0; t < count; ++t) {
    for (int z = lo_cell[t].z; z <= hi_cell[t].z; ++z)
      for (int y = lo_cell[t].y; y <= hi_cell[t].y; ++y)
        for (int x = lo_cell[t].x; x <= hi_cell[t].x; ++x) items_[at[index(x, y, z)]++] = static_cast<std::uint32_t>(t);
  }
}

glm::ivec3 TriangleGrid::cellOf(const glm::dvec3& p) const {
  glm::ivec3 c;
  for (int a = 0; a < 3; ++a) {
    // Clamped as a double first: a point far outside would overflow an int.
    const double cell = std::clamp(std::floor((p[a] - lo_[a]) / cell_), 0.0, static_cast<double>(n_[a] - 1));
    c[a] = static_cast<int>(cell);
  }
  return c;
}

std::size_t TriangleGrid::index(int x, int y, int z) const {
  return (static_cast<std::size_t>(z) * n_[1] + static_cast<std::size_t>(y)) * n_[0] + static_cast<std::size_t>(x);
}

double TriangleGrid::distance(const glm::dvec3& p, double enough) const {
  if (items_.empty()) return 1e300;
  const glm::ivec3 c = cellOf(p);
  // Squared distances; a triangle whose box is no nearer than the best so
  // far is passed over before its closest point is computed.
  double best2 = 1e300;
  const double enough2 = enough * enough;
  // A triangle listed by several cells is tested once a query.
  if (++query_ == 0) {  // the stamps wrapped round: start again
    std::fill(seen_.begin(), seen_.end(), 0);
    query_ = 1;
  }
  const std::uint32_t stamp = query_;
  const auto test = [&](std::uint32_t t) {
    if (seen_[t] == stamp) return;
    seen_[t] = stamp;
    const glm::vec3 lo = box_lo_[t], hi = box_hi_[t];
    const glm::dvec3 gap = glm::max(glm::max(glm::dvec3(lo) - p, p - glm::dvec3(hi)), glm::dvec3(0.0));
    if (glm::dot(gap, gap) >= best2) return;
    const glm::dvec3 d = p - closestOnTriangle(p, corners_[3 * t], corners_[3 * t + 1], corners_[3 * t + 2]);
    best2 = std::min(best2, glm::dot(d, d));
  };
  const int most = std::max({n_[0], n_[1], n_[2]});
  for (int r = 0; r <= most; ++r) {
    // Every point of shell r is at least r - 1 cells from p.
    const double shell = static_cast<double>(r - 1) * cell_;
    if (r > 0 && shell * shell >= best2) break;
    for (int z = std::max(c.z - r, 0); z <= std::min(c.z + r, n_[2] - 1); ++z)
      for (int y = std::max(c.y - r, 0); y <= std::min(c.y + r, n_[1] - 1); ++y) {
        // On the shell's z and y faces every x; between them its two x ends.
        const int step = (std::abs(z - c.z) == r || std::abs(y - c.y) == r) ? 1 : 2 * r;
        for (int x = c.x - r; x <= c.x + r; x += step) {
          if (x < 0 || x >= n_[0]) continue;
          const std::size_t cell = index(x, y, z);
          for (std::uint32_t k = first_[cell]; k < first_[cell + 1]; ++k) test(items_[k]);
        }
      }
    if (best2 <= enough2) break;
  }
  return std::sqrt(best2);
}

std::vector<glm::dvec3> samplePoints(const TriangleCorners& corners, const SampleCounts& counts, std::uint64_t seed) {
  std::vector<glm::dvec3> points;
  const std::size_t count = corners.size() / 3;
  if (counts.vertices) points.assign(corners.begin(), corners.end());
  if (count == 0) return points;
  SplitMix random{seed};
  const auto inside = [&](std::size_t t) {
    double u = random.unit(), v = random.unit();
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    const glm::dvec3& a = corners[3 * t];
    return a + u * (corners[3 * t + 1] - a) + v * (corners[3 * t + 2] - a);
  };
  if (counts.by_area > 0) {
    std::vector<double> area_sum(count);
    double total = 0.0;
    for (std::size_t t = 0; t < count; ++t) {
      const glm::dvec3& a = corners[3 * t];
      total += 0.5 * glm::length(glm::cross(corners[3 * t + 1] - a, corners[3 * t + 2] - a));
      area_sum[t] = total;
    }
    // Sorted, so the points come in triangle order, found by one walk.
    std::vector<double> at(total > 0.0 ? counts.by_area : 0);
    for (double& a : at) a = random.unit() * total;
    std::sort(at.begin(), at.end());
    std::size_t t = 0;
    for (const double a : at) {
      while (t + 1 < count && area_sum[t] < a) ++t;
      points.push_back(inside(t));
    }
  }
  // In triangle order (neighbouring triangles are mostly near each other:
  // largestDistance() passes over most of a run of close points).
  std::vector<std::size_t> picked(counts.by_triangle);
  for (std::size_t& t : picked)
    t = std::min(static_cast<std::size_t>(random.unit() * static_cast<double>(count)), count - 1);
  std::sort(picked.begin(), picked.end());
  for (const std::size_t t : picked) points.push_back(inside(t));
  return points;
}

namespace {

// Spreads the low 10 bits of v to every third bit (a Morton code's axis).
std::uint32_t spreadBits(std::uint32_t v) {
  v &= 0x3ffu;
  v = (v | (v << 16)) & 0x030000ffu;
  v = (v | (v << 8)) & 0x0300f00fu;
  v = (v | (v << 4)) & 0x030c30c3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

}  // namespace

double largestDistance(const std::vector<glm::dvec3>& points, const TriangleGrid& to, double at_least) {
  if (points.empty()) return at_least;
  // Distance to a surface moves no faster than the point: a point within
  // `largest` of the last point queried, less that point's distance (an
  // upper bound, from the triangle its query stopped at), cannot raise the
  // largest and is passed over. Taken in Morton order (1024 steps an axis
  // over the points' box), consecutive points are close and most are.
  glm::dvec3 lo(1e300), hi(-1e300);
  for (const glm::dvec3& p : points) lo = glm::min(lo, p), hi = glm::max(hi, p);
  const glm::dvec3 scale = 1023.0 / glm::max(hi - lo, glm::dvec3(1e-300));
  // Each key the point's index over its 30-bit Morton code.
  std::vector<std::uint64_t> order(points.size()), scratch;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const glm::dvec3 q = (points[i] - lo) * scale;
    const std::uint64_t code = spreadBits(static_cast<std::uint32_t>(q.x)) |
                               spreadBits(static_cast<std::uint32_t>(q.y)) << 1 |
                               spreadBits(static_cast<std::uint32_t>(q.z)) << 2;
    order[i] = static_cast<std::uint64_t>(i) << 30 | code;
  }
  radixSort(order, 30, scratch);
  double largest = at_least, last_bound = 0.0;
  glm::dvec3 last(0.0);
  bool any = false;
  for (const std::uint64_t key : order) {
    const glm::dvec3& p = points[key >> 30];
    if (any && last_bound + glm::length(p - last) <= largest) continue;
    last_bound = to.distance(p, largest);
    last = p;
    any = true;
    largest = std::max(largest, last_bound);
  }
  return largest;
}
}  // namespace tessera
