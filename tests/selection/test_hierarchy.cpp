#include "test_hierarchy.h"

#include <algorithm>
#include <deque>
#include <string>

#include <gtest/gtest.h>

namespace tessera::selection::testing {

Box3 box(const glm::dvec3& min, const glm::dvec3& max) {
  Box3 b;
  b.min = min;
  b.max = max;
  return b;
}

void setLevels(dataset::NodeRecord& node, const std::vector<float>& errors_m,
               const std::vector<std::uint32_t>& triangles) {
  node.levels = {};
  node.level_count = static_cast<std::uint8_t>(errors_m.size());
  for (std::size_t l = 0; l < errors_m.size(); ++l) {
    dataset::LevelRecord& r = node.levels[l];
    r.triangle_count = triangles.at(l);
    r.vertex_count = triangles.at(l) * 3;
    r.pack = 0;
    r.offset = dataset::kPackHeaderBytes;
    r.length = 1;
    r.error_m = errors_m[l];
  }
}

void defaultLevels(dataset::NodeRecord& node, bool leaf) {
  const glm::dvec3 s = node.box.size();
  const float side = static_cast<float>(std::max({s.x, s.y, s.z}));
  if (leaf) {
    setLevels(node, {0.0f, side / 256, side / 64}, {1000, 250, 60});
  } else {
    setLevels(node, {side / 128, side / 32}, {1000, 250});
  }
}

void finish(dataset::Hierarchy& h) {
  h.bounds = h.nodes.at(0).box;
  h.total_triangles = 0;
  for (const dataset::NodeRecord& n : h.nodes) {
    if (n.child_count == 0 && n.level_count > 0) h.total_triangles += n.levels[0].triangle_count;
  }
  h.pack_bytes = {dataset::kPackHeaderBytes + 1};
  std::string error;
  ASSERT_TRUE(dataset::validateHierarchy(h, "test hierarchy", error)) << error;
}

dataset::Hierarchy makeOctree(const Box3& root, int depth, const FillFn& fill) {
  dataset::Hierarchy h;
  struct Item {
    Box3 box;
    std::uint32_t parent;
    int depth;
  };
  std::deque<Item> queue{{root, dataset::kNoParent, 0}};
  while (!queue.empty()) {
    const Item it = queue.front();
    queue.pop_front();
    const std::uint32_t id = static_cast<std::uint32_t>(h.nodes.size());
    dataset::NodeRecord n;
    n.box = it.box;
    n.origin = it.box.min;
    n.parent = it.parent;
    n.depth = static_cast<std::uint8_t>(it.depth);
    n.visibility.fill(255);
    const bool leaf = it.depth == depth;
    if (!leaf) {
      n.child_count = 8;
      // Children come after everything already queued (breadth first).
      n.first_child = static_cast<std::uint32_t>(h.nodes.size() + 1 + queue.size());
      const glm::dvec3 mid = it.box.center();
      for (int x = 0; x < 2; ++x)
        for (int y = 0; y < 2; ++y)
          for (int z = 0; z < 2; ++z) {
            Box3 c;
            c.min = {x ? mid.x : it.box.min.x, y ? mid.y : it.box.min.y, z ? mid.z : it.box.min.z};
            c.max = {x ? it.box.max.x : mid.x, y ? it.box.max.y : mid.y, z ? it.box.max.z : mid.z};
            queue.push_back({c, id, it.depth + 1});
          }
    }
    if (fill) {
      fill(n, leaf);
    } else {
      defaultLevels(n, leaf);
    }
    h.nodes.push_back(n);
  }
  finish(h);
  return h;
}

dataset::Hierarchy makeFlat(const Box3& root, const std::vector<Box3>& children, const FillFn& fill) {
  dataset::Hierarchy h;
  dataset::NodeRecord r;
  r.box = root;
  r.origin = root.min;
  r.visibility.fill(255);
  r.child_count = static_cast<std::uint8_t>(children.size());
  r.first_child = 1;
  h.nodes.push_back(r);
  for (const Box3& b : children) {
    dataset::NodeRecord n;
    n.box = b;
    n.origin = b.min;
    n.parent = 0;
    n.depth = 1;
    n.visibility.fill(255);
    fill(n, true);
    h.nodes.push_back(n);
  }
  finish(h);
  return h;
}

}  // namespace tessera::selection::testing
