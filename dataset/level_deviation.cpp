// Stored levels against the finest geometry under their nodes (see the header).
#include "dataset/level_deviation.h"

#include <algorithm>
#include <vector>

#include "common/surface_distance.h"

namespace tessera::dataset {

namespace {

bool appendLevel(const DatasetReader& reader, std::uint32_t node, std::uint32_t level, TriangleCorners& out,
                 std::string& error) {
  NodeGeometry g;
  if (!reader.loadLevel(node, level, g, error)) return false;
  const glm::dvec3 origin = reader.hierarchy().nodes[node].origin;
  for (const std::uint32_t i : g.indices) out.push_back(origin + glm::dvec3(g.positions[i]));
  return true;
}

}  // namespace

bool measureLevelDeviations(const DatasetReader& reader, const DeviationSampling& sampling,
                            const std::function<void(const LevelDeviation&)>& each, std::uint64_t& skipped,
                            std::string& error) {
  const Hierarchy& h = reader.hierarchy();
  skipped = 0;
  // The finest triangles under each node, counted (children have larger
  // indices than their parent), then gathered for the nodes measured.
  std::vector<std::uint64_t> finest_count(h.nodes.size(), 0);
  for (std::size_t n = h.nodes.size(); n-- > 0;) {
    const NodeRecord& node = h.nodes[n];
    if (node.child_count == 0) {
      if (node.level_count > 0) finest_count[n] = node.levels[0].triangle_count;
    } else {
      for (std::uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
        finest_count[n] += finest_count[c];
      }
    }
  }
  const SampleCounts counts{true, sampling.samples, sampling.samples};
  std::uint64_t seed = sampling.seed;
  std::vector<TriangleCorners> finest(h.nodes.size());
  for (std::size_t n = h.nodes.size(); n-- > 0;) {
    const NodeRecord& node = h.nodes[n];
    const auto id = static_cast<std::uint32_t>(n);
    if (finest_count[n] > sampling.max_triangles) {
      skipped += node.level_count;
      continue;
    }
    if (node.child_count == 0) {
      if (node.level_count == 0) continue;
      if (!appendLevel(reader, id, 0, finest[n], error)) return false;
    } else {
      for (std::uint32_t c = node.first_child; c < node.first_child + node.child_count; ++c) {
        finest[n].insert(finest[n].end(), finest[c].begin(), finest[c].end());
        TriangleCorners().swap(finest[c]);  // a child's finest triangles are its parent's now
      }
    }
    if (node.level_count == 0 || finest[n].empty()) continue;
    const TriangleGrid finest_grid(finest[n]);
    const glm::dvec3 size = node.box.max - node.box.min;
    for (std::uint32_t l = node.child_count == 0 ? 1 : 0; l < node.level_count; ++l) {
      TriangleCorners level;
      if (!appendLevel(reader, id, l, level, error)) return false;
      if (level.empty()) continue;
      const TriangleGrid level_grid(level);
      LevelDeviation d;
      d.node = id;
      d.level = l;
      d.depth = node.depth;
      d.triangles = node.levels[l].triangle_count;
      d.leaf = node.child_count == 0;
      d.stored_m = node.levels[l].error_m;
      d.away_m = largestDistance(samplePoints(level, counts, seed++), finest_grid);
      d.missing_m = largestDistance(samplePoints(finest[n], counts, seed++), level_grid);
      d.size_m = std::max({size.x, size.y, size.z});
      each(d);
    }
  }
  return true;
}

}  // namespace tessera::dataset
