// Fuzz target: the payload decoder (dataset/payload_codec.h) and the
// reader's checksum gate in front of it (DatasetReader::decodeLevel). Input:
// a 12-byte prefix that states what the hierarchy would expect
//   u32 vertex_count, u32 triangle_count, u8 attributes (bit 0 normals,
//   bit 1 colours), u8 box (one of four node boxes below), u8[2] unused
// followed by the payload bytes. Checked: decodePayload() either refuses with
// a reason or returns exactly the expected counts, indices in range and
// positions inside the box (relative to its centre); decodeLevel() on a
// one-node hierarchy whose checksum matches gives the same answer, and
// refuses the same bytes under a wrong checksum.
#include <string>
#include <vector>

#include "dataset/dataset_reader.h"
#include "tests/fuzz/dataset_fuzz.h"

namespace {

using namespace tessera;
using namespace tessera::dataset;

Box3 boxOf(std::uint8_t k) {
  switch (k % 4) {
    case 0:
      return {{0, 0, 0}, {1, 1, 1}};
    case 1:
      return {{-2.5, 10, -7}, {4, 12.5, 3}};
    case 2:
      return {{6.4e6, -3.2e6, 1.0e7}, {6.4e6 + 40, -3.2e6 + 25, 1.0e7 + 0.5}};  // far from the origin
    default:
      return {{-1, -1, 0}, {1, 1, 0}};  // flat
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kPrefix = 12;
  if (size < kPrefix) return 0;
  PayloadExpectation expect;
  std::memcpy(&expect.vertex_count, data, 4);
  std::memcpy(&expect.triangle_count, data + 4, 4);
  expect.has_normals = (data[8] & 1) != 0;
  expect.has_colors = (data[8] & 2) != 0;
  expect.box = boxOf(data[9]);
  expect.origin = expect.box.center();
  const std::uint8_t* payload = data + kPrefix;
  const std::size_t payload_size = size - kPrefix;

  NodeGeometry direct;
  std::string why;
  const bool ok = decodePayload(payload, payload_size, expect, direct, why);
  if (ok) {
    fuzz::checkGeometry(direct, expect);
  } else {
    FUZZ_CHECK(!why.empty());
  }

  // The same bytes as level 0 of the only node of a dataset.
  Hierarchy h;
  h.source = "fuzz/hierarchy.tsh";
  h.flags = static_cast<std::uint16_t>((expect.has_normals ? kHasNormals : 0) | (expect.has_colors ? kHasColors : 0));
  h.bounds = expect.box;
  h.pack_bytes = {kPackHeaderBytes + payload_size};
  NodeRecord& n = h.nodes.emplace_back();
  n.box = expect.box;
  n.origin = expect.origin;
  n.level_count = 1;
  LevelRecord& l = n.levels[0];
  l.vertex_count = expect.vertex_count;
  l.triangle_count = expect.triangle_count;
  l.offset = kPackHeaderBytes;
  l.length = static_cast<std::uint32_t>(payload_size);
  l.checksum = checksum64(payload, payload_size);
  NodeGeometry via_reader;
  std::string error;
  const bool reader_ok = DatasetReader::decodeLevel(h, 0, 0, payload, payload_size, via_reader, error);
  FUZZ_CHECK(reader_ok == ok);
  if (ok) {
    FUZZ_CHECK(via_reader.positions == direct.positions && via_reader.normals == direct.normals &&
               via_reader.indices == direct.indices && via_reader.colors.size() == direct.colors.size());
  } else {
    FUZZ_CHECK(error.rfind("fuzz/packs/pack_0000.tsp: byte 64: node 0 level 0: ", 0) == 0);
  }
  l.checksum ^= 1;
  FUZZ_CHECK(!DatasetReader::decodeLevel(h, 0, 0, payload, payload_size, via_reader, error));
  FUZZ_CHECK(error.find("checksum mismatch") != std::string::npos);
  return 0;
}
