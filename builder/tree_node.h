// One node of the octree being built and the results its tasks leave for
// the writer: encoded levels, errors, coefficients, and the coarse level its
// parent's HLOD gathers (001 sec. 4.1). Plain data; no cost of its own.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "builder/lod_simplifier.h"
#include "builder/visibility_coefficients.h"
#include "common/mesh.h"
#include "dataset/payload_codec.h"

namespace tessera::builder {

// The tree shape above and including `shaped` nodes is fixed; results are
// filled by the tasks and read by the emitter, all under Builder::mutex_.
struct TreeNode {
  Box3 box;
  Box3 region;  // the octree cell after its shrink steps (cells.tsc)
  int cell_depth = 0;
  int depth = 0;
  bool leaf = false;
  bool depth_capped = false;
  TreeNode* parent = nullptr;
  std::vector<std::unique_ptr<TreeNode>> children;  // octant order
  std::uint64_t key = 0;                            // scheduling priority: lower first

  bool shaped = false;  // children (or leafness) known
  bool levels_ready = false;
  bool visibility_ready = false;
  int children_pending = 0;

  // Results.
  std::vector<dataset::EncodedPayload> payloads;
  std::vector<float> errors_m;
  std::vector<std::uint64_t> level_triangles;
  LodLevel coarsest;  // for the parent's HLOD, moved out by it
  VisibilityCoefficients visibility{};
  NormalCone cone;
  bool has_cone = false;
  bool visibility_measured = false;
};

// The bytes of a node's encoded levels, charged to the build's budget until
// they are written.
inline std::uint64_t resultBytes(const TreeNode& n) {
  std::uint64_t b = 0;
  for (const auto& p : n.payloads) b += p.bytes.size();
  return b;
}

// The bytes of a mesh waiting for the GL thread, charged the same way.
inline std::uint64_t meshBytes(const Mesh& m) {
  return m.positions.size() * sizeof(glm::dvec3) + m.normals.size() * sizeof(glm::vec3) +
         m.colors.size() * sizeof(Rgba8) + m.indices.size() * sizeof(std::uint32_t);
}

}  // namespace tessera::builder
