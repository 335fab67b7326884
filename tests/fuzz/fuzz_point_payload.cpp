// Fuzz target: the point payload decoder (dataset/point_payload.h) and the
// reader's checksum gate in front of it (DatasetReader::decodePointLevel).
// Input: an 8-byte prefix that states what the hierarchy would expect
//   u32 point_count, u8 attributes (bit 0 normals, bit 1 colours, bit 2
//   scalars), u8 box (one of four node boxes below), u8[2] unused
// followed by the payload bytes. Checked: decodePointPayload() either refuses
// with a reason or returns exactly the expected count and attributes,
// positions inside the box (relative to its centre), radii and weights
// finite and >= 0, scalars finite; decodePointLevel() on a one-node point
// hierarchy whose checksum matches gives the same answer, and refuses the
// same bytes under a wrong checksum.
#include <cmath>
#include <cstring>
#include <string>

#include "dataset/dataset_reader.h"
#include "dataset/point_payload.h"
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
      return {{-1, -1, 0}, {1, 1, 0}};  // flat: radii scale from the largest extent
  }
}

// What decodePointPayload() promises for an accepted payload.
void checkPoints(const NodePoints& p, const PointExpectation& e) {
  const std::size_t n = e.point_count;
  FUZZ_CHECK(p.positions.size() == n && p.radii.size() == n && p.weights.size() == n);
  FUZZ_CHECK(p.normals.size() == (e.has_normals ? n : 0));
  FUZZ_CHECK(p.colors.size() == (e.has_colors ? n : 0));
  FUZZ_CHECK(p.scalars.size() == (e.has_scalars ? n : 0));
  for (const glm::vec3& x : p.positions) {
    for (int a = 0; a < 3; ++a) {
      FUZZ_CHECK(std::isfinite(x[a]));
      const double world = e.origin[a] + x[a];
      const double slack = 1e-5 * (std::fabs(e.box.max[a] - e.origin[a]) + std::fabs(e.box.min[a] - e.origin[a])) +
                           1e-6 * std::fabs(e.origin[a]) + 1e-9;
      FUZZ_CHECK(world >= e.box.min[a] - slack && world <= e.box.max[a] + slack);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    FUZZ_CHECK(std::isfinite(p.radii[i]) && p.radii[i] >= 0.0f);
    FUZZ_CHECK(std::isfinite(p.weights[i]) && p.weights[i] >= 0.0f);
  }
  for (float s : p.scalars) FUZZ_CHECK(std::isfinite(s));
  for (std::uint32_t normal : p.normals) FUZZ_CHECK((normal >> 30) == 0);  // w = 0
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kPrefix = 8;
  if (size < kPrefix) return 0;
  PointExpectation expect;
  std::memcpy(&expect.point_count, data, 4);
  expect.has_normals = (data[4] & 1) != 0;
  expect.has_colors = (data[4] & 2) != 0;
  expect.has_scalars = (data[4] & 4) != 0;
  expect.box = boxOf(data[5]);
  expect.origin = expect.box.center();
  const std::uint8_t* payload = data + kPrefix;
  const std::size_t payload_size = size - kPrefix;

  NodePoints direct;
  std::string why;
  const bool ok = decodePointPayload(payload, payload_size, expect, direct, why);
  if (ok) {
    checkPoints(direct, expect);
  } else {
    FUZZ_CHECK(!why.empty());
  }

  // The same bytes as level 0 of the only node of a point dataset.
  Hierarchy h;
  h.source = "fuzz/hierarchy.tsh";
  h.flags = static_cast<std::uint16_t>(kPoints | kScattered | (expect.has_normals ? kHasNormals : 0) |
                                       (expect.has_colors ? kHasColors : 0) | (expect.has_scalars ? kHasScalars : 0));
  h.bounds = expect.box;
  h.pack_bytes = {kPackHeaderBytes + payload_size};
  NodeRecord& n = h.nodes.emplace_back();
  n.box = expect.box;
  n.origin = expect.origin;
  n.level_count = 1;
  LevelRecord& l = n.levels[0];
  l.vertex_count = expect.point_count;
  l.offset = kPackHeaderBytes;
  l.length = static_cast<std::uint32_t>(payload_size);
  l.checksum = checksum64(payload, payload_size);
  NodePoints via_reader;
  std::string error;
  const bool reader_ok = DatasetReader::decodePointLevel(h, 0, 0, payload, payload_size, via_reader, error);
  FUZZ_CHECK(reader_ok == ok);
  if (ok) {
    FUZZ_CHECK(via_reader.positions == direct.positions && via_reader.radii == direct.radii &&
               via_reader.weights == direct.weights && via_reader.normals == direct.normals &&
               via_reader.scalars == direct.scalars && via_reader.colors.size() == direct.colors.size());
  } else {
    FUZZ_CHECK(error.rfind("fuzz/packs/pack_0000.tsp: byte 64: node 0 level 0: ", 0) == 0);
  }
  l.checksum ^= 1;
  FUZZ_CHECK(!DatasetReader::decodePointLevel(h, 0, 0, payload, payload_size, via_reader, error));
  FUZZ_CHECK(error.find("checksum mismatch") != std::string::npos);
  return 0;
}
