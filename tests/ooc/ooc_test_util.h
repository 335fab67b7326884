// Fixtures of the geometry cache tests: real datasets written by
// DatasetWriter into scratch directories, and helpers to damage them.
#pragma once

#include <string>
#include <vector>

#include "dataset/dataset_reader.h"
#include "ooc/level_key.h"
#include "tests/dataset/dataset_test_util.h"

namespace tessera::ooc::test {

// Writes an octree of `depth` + 1 levels of nodes (depth 1: a root and its 8
// children; depth 2: also 8 grandchildren under each child). Every non-root
// node has two levels: level 0 a wavy grid of 32 to 800 triangles whose size
// varies from node to node, level 1 its 12-triangle bounding box surface
// (all level-1 payloads decode to the same size). The root has one level.
bool writeOctreeDataset(const std::string& dir, int depth, std::string& error);

// Every (node, level) of the hierarchy, in node order.
std::vector<LevelKey> allLevels(const dataset::Hierarchy& h);
// The level-1 keys (equal decoded sizes) of the non-root nodes.
std::vector<LevelKey> boxLevels(const dataset::Hierarchy& h);

// Flips one byte in the middle of `key`'s payload in its pack file.
void corruptPayload(const std::string& dataset_dir, const dataset::Hierarchy& h, LevelKey key);

// A dataset in a scratch directory, opened.
struct OpenDataset {
  dataset::test::ScratchDir scratch;
  std::string dir;
  dataset::DatasetReader reader;
  // Writes (depth as above) and opens; false with `error` on failure.
  bool create(int depth, std::string& error);
  const dataset::Hierarchy& hierarchy() const { return reader.hierarchy(); }
  std::uint32_t payloadBytes(LevelKey k) const { return hierarchy().nodes[k.node].levels[k.level].length; }
};

}  // namespace tessera::ooc::test
