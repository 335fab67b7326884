// Prints how the errors a dataset stores compare with the deviations of its
// levels measured independently: for each level of each node (whose subtree
// holds at most --max-triangles finest triangles), the sampled two-sided
// Hausdorff distance between that level and the finest geometry under the
// node (level 0 of the leaves of its subtree): the largest distance from
// points on either surface (every vertex and --samples area-weighted random
// points) to the nearest triangle of the other, split into its two sides:
// "away" (from the level to the finest: geometry the level adds or moves)
// and "missing" (from the finest to the level: geometry the level lost). Per
// depth: the levels, their stored error against the measured deviation
// (quantiles of the ratio), and how many store less than was measured. The
// selection takes a level's stored error as how far it may be from the
// finest geometry. A benchmark that prints figures, never a timed test.
//   tessera-bench-level-error DATASET [--max-triangles N] [--samples N] [--seed S] [--list]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "dataset/dataset_reader.h"

using namespace tessera;

namespace {

struct Triangles {
  std::vector<glm::dvec3> corners;  // three a triangle, world metres
};

void append(const dataset::NodeGeometry& g, const glm::dvec3& origin, Triangles& out) {
  for (std::uint32_t i : g.indices) out.corners.push_back(origin + glm::dvec3(g.positions[i]));
}

// The closest point of triangle abc to p (by the Voronoi regions of its
// vertices, edges and face).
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

// Nearest-triangle distances through a uniform grid of cells, each listing
// the triangles whose boxes overlap it; a query searches shells of cells
// outwards until the nearest found is closer than the next shell.
class TriangleGrid {
 public:
  explicit TriangleGrid(const Triangles& t) : t_(t) {
    lo_ = glm::dvec3(1e300), hi_ = glm::dvec3(-1e300);
    for (const glm::dvec3& p : t.corners) lo_ = glm::min(lo_, p), hi_ = glm::max(hi_, p);
    const std::size_t count = t.corners.size() / 3;
    const glm::dvec3 size = glm::max(hi_ - lo_, glm::dvec3(1e-9));
    cell_ = std::cbrt(size.x * size.y * size.z / std::max<double>(1.0, static_cast<double>(count)));
    cell_ = std::max({cell_, size.x / 256.0, size.y / 256.0, size.z / 256.0});
    for (int a = 0; a < 3; ++a) n_[a] = std::max(1, static_cast<int>(std::ceil(size[a] / cell_)));
    cells_.resize(static_cast<std::size_t>(n_[0]) * n_[1] * n_[2]);
    for (std::size_t i = 0; i < count; ++i) {
      glm::dvec3 bmin = t.corners[3 * i], bmax = bmin;
      for (int k = 1; k < 3; ++k)
        bmin = glm::min(bmin, t.corners[3 * i + k]), bmax = glm::max(bmax, t.corners[3 * i + k]);
      const glm::ivec3 c0 = cellOf(bmin), c1 = cellOf(bmax);
      for (int z = c0.z; z <= c1.z; ++z)
        for (int y = c0.y; y <= c1.y; ++y)
          for (int x = c0.x; x <= c1.x; ++x) cells_[index(x, y, z)].push_back(static_cast<std::uint32_t>(i));
    }
  }

  double distance(const glm::dvec3& p) const {
    const glm::ivec3 c = cellOf(p);
    double best = 1e300;
    const int most = std::max({n_[0], n_[1], n_[2]});
    for (int r = 0; r <= most; ++r) {
      // Every point of shell r is at least r - 1 cells from p.
      if (r > 0 && static_cast<double>(r - 1) * cell_ >= best) break;
      for (int z = c.z - r; z <= c.z + r; ++z)
        for (int y = c.y - r; y <= c.y + r; ++y)
          for (int x = c.x - r; x <= c.x + r; ++x) {
            if (std::max({std::abs(x - c.x), std::abs(y - c.y), std::abs(z - c.z)}) != r) continue;
            if (x < 0 || y < 0 || z < 0 || x >= n_[0] || y >= n_[1] || z >= n_[2]) continue;
            for (std::uint32_t i : cells_[index(x, y, z)]) {
              const glm::dvec3 q =
                  closestOnTriangle(p, t_.corners[3 * i], t_.corners[3 * i + 1], t_.corners[3 * i + 2]);
              best = std::min(best, glm::length(p - q));
            }
          }
    }
    return best;
  }

 private:
  glm::ivec3 cellOf(const glm::dvec3& p) const {
    glm::ivec3 c;
    for (int a = 0; a < 3; ++a) c[a] = std::clamp(static_cast<int>(std::floor((p[a] - lo_[a]) / cell_)), 0, n_[a] - 1);
    return c;
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * n_[1] + static_cast<std::size_t>(y)) * n_[0] + static_cast<std::size_t>(x);
  }

  const Triangles& t_;
  glm::dvec3 lo_, hi_;
  double cell_ = 1.0;
  int n_[3] = {1, 1, 1};
  std::vector<std::vector<std::uint32_t>> cells_;
};

// Every vertex of `t` and `samples` more points spread over it by area.
std::vector<glm::dvec3> samplePoints(const Triangles& t, std::size_t samples, std::mt19937& random) {
  std::vector<glm::dvec3> points(t.corners.begin(), t.corners.end());
  std::vector<double> area_sum;
  double total = 0.0;
  for (std::size_t i = 0; i + 2 < t.corners.size(); i += 3) {
    total += 0.5 * glm::length(glm::cross(t.corners[i + 1] - t.corners[i], t.corners[i + 2] - t.corners[i]));
    area_sum.push_back(total);
  }
  if (total <= 0.0) return points;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (std::size_t s = 0; s < samples; ++s) {
    const std::size_t tri = static_cast<std::size_t>(
        std::lower_bound(area_sum.begin(), area_sum.end(), unit(random) * total) - area_sum.begin());
    double u = unit(random), v = unit(random);
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    const std::size_t i = 3 * std::min(tri, area_sum.size() - 1);
    points.push_back(t.corners[i] + u * (t.corners[i + 1] - t.corners[i]) + v * (t.corners[i + 2] - t.corners[i]));
  }
  return points;
}

// The largest distance from the points sampled on `from` to `to`: one side
// of the sampled Hausdorff distance.
double oneSided(const Triangles& from, const TriangleGrid& to, std::size_t samples, std::mt19937& random) {
  double d = 0.0;
  for (const glm::dvec3& p : samplePoints(from, samples, random)) d = std::max(d, to.distance(p));
  return d;
}

struct Measured {
  std::uint32_t node = 0, level = 0, depth = 0;
  bool leaf = false;
  double stored_m = 0.0, away_m = 0.0, missing_m = 0.0, size_m = 0.0;
  double deviation() const { return std::max(away_m, missing_m); }
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir;
  std::uint64_t max_triangles = 2000000;
  std::size_t samples = 4000;
  unsigned seed = 11;
  bool list = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--max-triangles" && i + 1 < argc) {
      max_triangles = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--samples" && i + 1 < argc) {
      samples = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
    } else if (a == "--list") {
      list = true;
    } else if (a == "-h" || a == "--help") {
      std::printf("usage: %s DATASET [--max-triangles N (2000000)] [--samples N (4000)] [--seed S] [--list]\n",
                  argv[0]);
      return 0;
    } else if (dir.empty()) {
      dir = a;
    } else {
      std::fprintf(stderr, "%s: unexpected argument %s (--help)\n", argv[0], a.c_str());
      return 1;
    }
  }
  if (dir.empty()) {
    std::fprintf(stderr, "usage: %s DATASET [--max-triangles N] [--samples N] [--seed S] [--list]\n", argv[0]);
    return 1;
  }
  dataset::DatasetReader reader;
  std::string error;
  if (!reader.open(dir, error)) {
    std::fprintf(stderr, "%s: %s\n", argv[0], error.c_str());
    return 1;
  }
  const dataset::Hierarchy& h = reader.hierarchy();
  // The finest triangles under each node, counted, then gathered for the
  // nodes measured (children have larger indices than their parent).
  std::vector<std::uint64_t> finest_count(h.nodes.size(), 0);
  for (std::size_t n = h.nodes.size(); n-- > 0;) {
    const dataset::NodeRecord& node = h.nodes[n];
    if (node.child_count == 0) {
      if (node.level_count > 0) finest_count[n] = node.levels[0].triangle_count;
    } else {
      for (std::uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
        finest_count[n] += finest_count[c];
      }
    }
  }
  std::vector<Triangles> finest(h.nodes.size());
  std::mt19937 random(seed);
  std::vector<Measured> measured;
  std::uint64_t skipped = 0;
  for (std::size_t n = h.nodes.size(); n-- > 0;) {
    const dataset::NodeRecord& node = h.nodes[n];
    if (finest_count[n] > max_triangles) {
      skipped += node.level_count;
      continue;
    }
    if (node.child_count == 0) {
      if (node.level_count == 0) continue;
      dataset::NodeGeometry g;
      if (!reader.loadLevel(static_cast<std::uint32_t>(n), 0, g, error)) {
        std::fprintf(stderr, "%s: %s\n", argv[0], error.c_str());
        return 1;
      }
      append(g, node.origin, finest[n]);
    } else {
      for (std::uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
        finest[n].corners.insert(finest[n].corners.end(), finest[c].corners.begin(), finest[c].corners.end());
      }
    }
    if (node.level_count == 0 || finest[n].corners.empty()) continue;
    const TriangleGrid finest_grid(finest[n]);
    for (std::uint32_t l = node.child_count == 0 ? 1 : 0; l < node.level_count; ++l) {
      dataset::NodeGeometry g;
      if (!reader.loadLevel(static_cast<std::uint32_t>(n), l, g, error)) {
        std::fprintf(stderr, "%s: %s\n", argv[0], error.c_str());
        return 1;
      }
      Triangles level;
      append(g, node.origin, level);
      if (level.corners.empty()) continue;
      const TriangleGrid level_grid(level);
      const glm::dvec3 size = node.box.max - node.box.min;
      Measured m;
      m.node = static_cast<std::uint32_t>(n);
      m.level = l;
      m.depth = node.depth;
      m.leaf = node.child_count == 0;
      m.stored_m = node.levels[l].error_m;
      m.away_m = oneSided(level, finest_grid, samples, random);
      m.missing_m = oneSided(finest[n], level_grid, samples, random);
      m.size_m = std::max({size.x, size.y, size.z});
      measured.push_back(m);
      if (list) {
        std::printf("node %u depth %u %s (%.3g m) level %u: %u triangles, stored %.4g m, away %.4g m, missing %.4g m\n",
                    m.node, m.depth, m.leaf ? "leaf" : "inner", m.size_m, l, node.levels[l].triangle_count, m.stored_m,
                    m.away_m, m.missing_m);
      }
    }
    // A child's finest triangles are its parent's now.
    if (node.child_count > 0) {
      for (std::uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
        Triangles().corners.swap(finest[c].corners);
      }
    }
  }
  std::printf(
      "%s: %zu levels measured (%llu left out: subtrees over %llu triangles); sampled two-sided Hausdorff "
      "distance to the finest geometry under the node, %zu points a side plus every vertex\n",
      dir.c_str(), measured.size(), static_cast<unsigned long long>(skipped),
      static_cast<unsigned long long>(max_triangles), samples);
  std::printf("%-6s %-6s %7s %12s %12s %12s %12s %12s %10s\n", "depth", "kind", "levels", "stored/meas", "min", "max",
              "away med m", "missing med", "below");
  std::map<std::pair<std::uint32_t, bool>, std::vector<const Measured*>> groups;
  for (const Measured& m : measured) groups[{m.depth, m.leaf}].push_back(&m);
  for (const auto& [key, ms] : groups) {
    std::vector<double> ratio, away, missing;
    std::size_t below = 0;
    for (const Measured* m : ms) {
      if (m->deviation() > 0.0) ratio.push_back(m->stored_m / m->deviation());
      away.push_back(m->away_m);
      missing.push_back(m->missing_m);
      below += m->stored_m < m->deviation();
    }
    std::printf("%-6u %-6s %7zu %12.3f %12.3f %12.3f %12.4g %12.4g %6zu/%zu\n", key.first,
                key.second ? "leaf" : "inner", ms.size(), quantile(ratio, 0.5), quantile(ratio, 0.0),
                quantile(ratio, 1.0), quantile(away, 0.5), quantile(missing, 0.5), below, ms.size());
  }
  return 0;
}
