// Fuzz target: the hierarchy file decoder (dataset/dataset_format.h).
// The input is a hierarchy.tsh file. It is decoded as it is (a mutation
// almost always fails the trailer checksum, which must be refused), then
// with the trailer resealed so that the mutation reaches the field and
// structure checks. Checked: refusals name the file and a byte offset; an
// accepted hierarchy passes validateHierarchy() again and encodes back to
// exactly the bytes it was decoded from.
#include <string>
#include <vector>

#include "tests/fuzz/dataset_fuzz.h"

namespace {

void decodeOnce(const std::vector<std::uint8_t>& bytes) {
  using namespace tessera::dataset;
  Hierarchy h;
  std::string error;
  if (!decodeHierarchy(bytes.data(), bytes.size(), "fuzz/hierarchy.tsh", h, error)) {
    FUZZ_CHECK(error.rfind("fuzz/hierarchy.tsh: byte ", 0) == 0);
    return;
  }
  FUZZ_CHECK(!h.nodes.empty() && h.nodes.size() <= kMaxNodes && h.pack_bytes.size() <= kMaxPacks);
  FUZZ_CHECK(validateHierarchy(h, "fuzz/hierarchy.tsh", error));
  FUZZ_CHECK(encodeHierarchy(h) == bytes);
  for (std::size_t i = 0; i < h.nodes.size(); ++i) {
    const NodeRecord& n = h.nodes[i];
    FUZZ_CHECK(n.level_count <= kMaxLevels && n.child_count <= kMaxChildren);
    if (i > 0) FUZZ_CHECK(n.parent < i);
    if (n.child_count > 0) {
      FUZZ_CHECK(n.first_child > i && std::size_t{n.first_child} + n.child_count <= h.nodes.size());
    }
    for (std::size_t l = 0; l < n.level_count; ++l) {
      const LevelRecord& r = n.levels[l];
      FUZZ_CHECK(r.pack < h.pack_bytes.size());
      FUZZ_CHECK(r.offset <= h.pack_bytes[r.pack] && r.length <= h.pack_bytes[r.pack] - r.offset);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> bytes(data, data + size);
  decodeOnce(bytes);
  tessera::fuzz::reseal(bytes);
  decodeOnce(bytes);
  return 0;
}
