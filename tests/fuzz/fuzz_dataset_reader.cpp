// Fuzz target: a whole dataset directory through DatasetReader
// (dataset/dataset_reader.h): open() and loadLevel() of every level.
// Input: u32 n, then n bytes of hierarchy.tsh, then the bytes of
// packs/pack_0000.tsp; both are written to a scratch directory (real files:
// the reader opens a directory). To let mutations reach the payload
// decoder, the harness reseals the hierarchy's trailer and, when the
// resealed hierarchy decodes, sets every level's checksum that points into
// pack 0 to the XXH64 of the bytes it names. Checked: refusals name a file;
// levels that load satisfy the payload contract (dataset_fuzz.h).
#include <filesystem>
#include <string>
#include <vector>

#include "dataset/dataset_reader.h"
#include "tests/fuzz/dataset_fuzz.h"

namespace {

using namespace tessera;
using namespace tessera::dataset;

// At most this many level loads per input, to keep executions fast.
constexpr int kMaxLoads = 64;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static fuzz::ScratchDir scratch;
  static const std::string dir = [] {
    const std::string d = scratch.path() + "/input.tess";
    std::filesystem::create_directories(d + "/packs");
    return d;
  }();
  if (size < 4) return 0;
  std::uint32_t n = 0;
  std::memcpy(&n, data, 4);
  const std::size_t hierarchy_size = std::min<std::size_t>(n, size - 4);
  std::vector<std::uint8_t> hierarchy(data + 4, data + 4 + hierarchy_size);
  const std::uint8_t* pack = data + 4 + hierarchy_size;
  const std::size_t pack_size = size - 4 - hierarchy_size;

  fuzz::reseal(hierarchy);
  Hierarchy h;
  std::string error;
  if (decodeHierarchy(hierarchy.data(), hierarchy.size(), "h", h, error)) {
    for (NodeRecord& node : h.nodes) {
      for (std::size_t l = 0; l < node.level_count; ++l) {
        LevelRecord& r = node.levels[l];
        if (r.pack == 0 && r.offset <= pack_size && r.length <= pack_size - r.offset) {
          r.checksum = checksum64(pack + r.offset, r.length);
        }
      }
    }
    hierarchy = encodeHierarchy(h);
  }
  fuzz::writeFile(dir + "/hierarchy.tsh", hierarchy.data(), hierarchy.size());
  fuzz::writeFile(dir + "/" + packFileName(0), pack, pack_size);

  DatasetReader reader;
  if (!reader.open(dir, error)) {
    FUZZ_CHECK(error.rfind(dir + "/", 0) == 0);
    return 0;
  }
  const Hierarchy& opened = reader.hierarchy();
  int loads = 0;
  for (std::uint32_t i = 0; i < opened.nodes.size() && loads < kMaxLoads; ++i) {
    const NodeRecord& node = opened.nodes[i];
    for (std::uint32_t l = 0; l < node.level_count && loads < kMaxLoads; ++l, ++loads) {
      NodeGeometry g;
      if (!reader.loadLevel(i, l, g, error)) {
        FUZZ_CHECK(!error.empty());
        continue;
      }
      PayloadExpectation e;
      e.box = node.box;
      e.origin = node.origin;
      e.vertex_count = node.levels[l].vertex_count;
      e.triangle_count = node.levels[l].triangle_count;
      e.has_normals = opened.hasNormals();
      e.has_colors = opened.hasColors();
      fuzz::checkGeometry(g, e);
    }
  }
  NodeGeometry g;
  FUZZ_CHECK(!reader.loadLevel(static_cast<std::uint32_t>(opened.nodes.size()), 0, g, error));
  return 0;
}
