// A small mutation fuzzer: random byte flips, overwrites, truncations and
// extensions of a real hierarchy file and of real payloads. The decoders must
// never crash (run under TESSERA_SANITIZE for memory errors) and always
// answer either ok or an error with a message. Deterministic seed.
#include <random>

#include <gtest/gtest.h>
#include <xxhash.h>

#include "tests/dataset/dataset_test_util.h"

namespace tessera::dataset {
namespace {
using test::ScratchDir;

void mutate(std::vector<std::uint8_t>& b, std::mt19937_64& rng) {
  const int kind = static_cast<int>(rng() % 6);
  const auto pos = [&] { return b.empty() ? 0 : static_cast<std::size_t>(rng() % b.size()); };
  switch (kind) {
    case 0:
    case 1:  // a few bit flips
      for (int k = 0, n = 1 + static_cast<int>(rng() % 4); k < n && !b.empty(); ++k) b[pos()] ^= 1u << (rng() % 8);
      break;
    case 2:  // a random byte
      if (!b.empty()) b[pos()] = static_cast<std::uint8_t>(rng());
      break;
    case 3:  // an interesting 32-bit value
      if (b.size() >= 4) {
        const std::uint32_t values[] = {0, 1, 0xffffffffu, 0x7fffffffu, 0x80000000u, 65535, 65536};
        const std::uint32_t v = values[rng() % 7];
        std::memcpy(&b[pos() / 4 * 4 % (b.size() - 3)], &v, 4);
      }
      break;
    case 4:  // truncate
      b.resize(pos());
      break;
    case 5:  // extend
      b.insert(b.begin() + static_cast<std::ptrdiff_t>(pos()), 1 + rng() % 16, static_cast<std::uint8_t>(rng()));
      break;
  }
}

// Recomputes the trailer checksum so that mutations reach the field checks.
void reseal(std::vector<std::uint8_t>& b) {
  if (b.size() < kHeaderBytes + kTrailerBytes) return;
  const std::uint64_t sum = XXH64(b.data(), b.size() - kTrailerBytes, 0);
  std::memcpy(&b[b.size() - kTrailerBytes], &sum, 8);
}

TEST(DatasetFuzz, HierarchyMutationsNeverCrash) {
  ScratchDir scratch;
  std::string error;
  WriterOptions options;
  options.has_colors = true;
  ASSERT_TRUE(test::writeSmallDataset(scratch / "f.tess", options, error)) << error;
  const std::vector<std::uint8_t> good = test::readFile(scratch / "f.tess/hierarchy.tsh");
  std::mt19937_64 rng(12345);
  int accepted = 0, refused = 0;
  for (int i = 0; i < 1000; ++i) {
    std::vector<std::uint8_t> b = good;
    for (int k = 0, n = 1 + static_cast<int>(rng() % 3); k < n; ++k) mutate(b, rng);
    if (i % 4 != 0) reseal(b);  // most cases get past the checksum
    Hierarchy h;
    error.clear();
    if (decodeHierarchy(b.data(), b.size(), "f.tsh", h, error)) {
      ++accepted;
      EXPECT_TRUE(validateHierarchy(h, "f.tsh", error)) << error;
    } else {
      ++refused;
      EXPECT_EQ(error.rfind("f.tsh: byte ", 0), 0u) << error;
    }
  }
  EXPECT_GT(refused, 500);
  RecordProperty("accepted", accepted);
}

TEST(DatasetFuzz, PayloadMutationsNeverCrash) {
  // Real payloads with every attribute, compressed and not.
  Mesh m = test::boxMesh(Box3{{0, 0, 0}, {1, 2, 3}});
  for (int k = 0; k < 5; ++k) {  // more vertices than one codec group
    Mesh more = test::boxMesh(Box3{{0.1 * k, 0.1, 0.2}, {0.1 * k + 0.5, 1.5, 2.5}},
                              {Rgba8{static_cast<std::uint8_t>(k * 40), 7, 9, 255}});
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    m.positions.insert(m.positions.end(), more.positions.begin(), more.positions.end());
    m.normals.insert(m.normals.end(), more.normals.begin(), more.normals.end());
    m.colors.insert(m.colors.end(), more.colors.begin(), more.colors.end());
    for (std::uint32_t i : more.indices) m.indices.push_back(base + i);
  }
  const Box3 box{{0, 0, 0}, {1, 2, 3}};
  std::mt19937_64 rng(777);
  int ok = 0;
  for (bool compress : {false, true}) {
    PayloadOptions po;
    po.keep_colors = true;
    po.compress = compress;
    po.normal_bits = compress ? 16 : 8;
    EncodedPayload enc;
    std::string error;
    ASSERT_TRUE(encodePayload(MeshView::of(m), box, po, enc, error)) << error;
    PayloadExpectation ex;
    ex.box = box;
    ex.origin = box.center();
    ex.vertex_count = enc.vertex_count;
    ex.triangle_count = enc.triangle_count;
    ex.has_normals = ex.has_colors = true;
    for (int i = 0; i < 500; ++i) {
      std::vector<std::uint8_t> b = enc.bytes;
      for (int k = 0, n = 1 + static_cast<int>(rng() % 3); k < n; ++k) mutate(b, rng);
      NodeGeometry g;
      error.clear();
      if (decodePayload(b.data(), b.size(), ex, g, error)) {
        ++ok;
        ASSERT_EQ(g.vertexCount(), ex.vertex_count);
        for (std::uint32_t idx : g.indices) ASSERT_LT(idx, g.vertexCount());
      } else {
        EXPECT_EQ(error.rfind("payload byte ", 0), 0u) << error;
      }
    }
  }
  RecordProperty("decoded", ok);
}

}  // namespace
}  // namespace tessera::dataset
