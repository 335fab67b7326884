// Prints how the errors a dataset stores compare with the deviations of its
// levels measured independently: for each level of each node (whose subtree
// holds at most --max-triangles finest triangles), the sampled two-sided
// Hausdorff distance between that level and the finest geometry under the
// node (level 0 of the leaves of its subtree): the largest distance from
// points on either surface (every vertex, --samples points spread by area and
// as many in triangles picked uniformly; common/surface_distance.h) to the
// nearest triangle of the other, split into its two sides:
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
#include <string>
#include <vector>

#include "dataset/level_deviation.h"

using namespace tessera;

namespace {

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
  std::uint64_t seed = 11;
  bool list = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--max-triangles" && i + 1 < argc) {
      max_triangles = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--samples" && i + 1 < argc) {
      samples = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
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
  dataset::DeviationSampling sampling;
  sampling.max_triangles = max_triangles;
  sampling.samples = samples;
  sampling.seed = seed;
  std::vector<dataset::LevelDeviation> measured;
  std::uint64_t skipped = 0;
  const auto each = [&](const dataset::LevelDeviation& m) {
    measured.push_back(m);
    if (!list) return;
    std::printf("node %u depth %u %s (%.3g m) level %u: %u triangles, stored %.4g m, away %.4g m, missing %.4g m\n",
                m.node, m.depth, m.leaf ? "leaf" : "inner", m.size_m, m.level, m.triangles, m.stored_m, m.away_m,
                m.missing_m);
  };
  if (!dataset::measureLevelDeviations(reader, sampling, each, skipped, error)) {
    std::fprintf(stderr, "%s: %s\n", argv[0], error.c_str());
    return 1;
  }
  std::printf(
      "%s: %zu levels measured (%llu left out: subtrees over %llu triangles); sampled two-sided Hausdorff "
      "distance to the finest geometry under the node, every vertex and %zu points a side by area and as many by "
      "triangle\n",
      dir.c_str(), measured.size(), static_cast<unsigned long long>(skipped),
      static_cast<unsigned long long>(max_triangles), samples);
  std::printf("%-6s %-6s %7s %12s %12s %12s %12s %12s %10s\n", "depth", "kind", "levels", "stored/meas", "min", "max",
              "away med m", "missing med", "below");
  std::map<std::pair<std::uint32_t, bool>, std::vector<const dataset::LevelDeviation*>> groups;
  for (const dataset::LevelDeviation& m : measured) groups[{m.depth, m.leaf}].push_back(&m);
  for (const auto& [key, ms] : groups) {
    std::vector<double> ratio, away, missing;
    std::size_t below = 0;
    for (const dataset::LevelDeviation* m : ms) {
      if (m->measured() > 0.0) ratio.push_back(m->stored_m / m->measured());
      away.push_back(m->away_m);
      missing.push_back(m->missing_m);
      below += m->stored_m < m->measured();
    }
    std::printf("%-6u %-6s %7zu %12.3f %12.3f %12.3f %12.4g %12.4g %6zu/%zu\n", key.first,
                key.second ? "leaf" : "inner", ms.size(), quantile(ratio, 0.5), quantile(ratio, 0.0),
                quantile(ratio, 1.0), quantile(away, 0.5), quantile(missing, 0.5), below, ms.size());
  }
  return 0;
}
