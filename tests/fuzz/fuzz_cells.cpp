// Fuzz target: the cells.tsc decoder (dataset/octree_cells.h). Input:
// byte 0 sets the node count N (1..256) and byte 1 the fan-out F (1..8) of
// a breadth-first tree (each node gets up to F children until N nodes
// exist), the hierarchy shape decodeOctreeCells() checks against; the rest is
// the cells.tsc file, decoded as it is and with its trailer resealed.
// Checked: refusals name the file and a byte offset; accepted cells are one
// per node, finite cubes, each child's cube inside its parent's, deeper
// cells further down the tree; encoding them gives back the same bytes.
#include <cmath>
#include <string>
#include <vector>

#include "dataset/octree_cells.h"
#include "tests/fuzz/dataset_fuzz.h"

namespace {

using namespace tessera::dataset;

Hierarchy treeOf(std::size_t n, std::size_t fan_out) {
  Hierarchy h;
  h.nodes.resize(n);
  std::size_t next = 1;
  for (std::size_t i = 0; i < n && next < n; ++i) {
    const std::size_t c = std::min(fan_out, n - next);
    h.nodes[i].first_child = static_cast<std::uint32_t>(next);
    h.nodes[i].child_count = static_cast<std::uint8_t>(c);
    for (std::size_t k = 0; k < c; ++k) {
      h.nodes[next + k].parent = static_cast<std::uint32_t>(i);
      h.nodes[next + k].depth = static_cast<std::uint8_t>(h.nodes[i].depth + 1);
    }
    next += c;
  }
  return h;
}

void decodeOnce(const std::vector<std::uint8_t>& bytes, const Hierarchy& h) {
  OctreeCells cells;
  std::string error;
  if (!decodeOctreeCells(bytes.data(), bytes.size(), "fuzz/cells.tsc", h, cells, error)) {
    FUZZ_CHECK(error.rfind("fuzz/cells.tsc: byte ", 0) == 0);
    return;
  }
  FUZZ_CHECK(cells.cells.size() == h.nodes.size());
  for (std::size_t i = 0; i < cells.cells.size(); ++i) {
    const OctreeCell& c = cells.cells[i];
    FUZZ_CHECK(std::isfinite(c.min.x) && std::isfinite(c.min.y) && std::isfinite(c.min.z));
    FUZZ_CHECK(std::isfinite(c.size_m) && c.size_m > 0);
    if (i == 0) continue;
    const OctreeCell& p = cells.cells[h.nodes[i].parent];
    FUZZ_CHECK(c.cell_depth > p.cell_depth);
    for (int a = 0; a < 3; ++a) {
      FUZZ_CHECK(c.min[a] >= p.min[a] && c.min[a] + c.size_m <= p.min[a] + p.size_m);
    }
  }
  FUZZ_CHECK(encodeOctreeCells(cells) == bytes);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const Hierarchy h = treeOf(std::size_t{data[0]} + 1, std::size_t{data[1]} % 8 + 1);
  std::vector<std::uint8_t> bytes(data + 2, data + size);
  decodeOnce(bytes, h);
  tessera::fuzz::reseal(bytes);
  decodeOnce(bytes, h);
  return 0;
}
