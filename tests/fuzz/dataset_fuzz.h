// Helpers of the dataset fuzz targets: resealing a file's XXH64 trailer (so
// that mutated bytes get past the checksum to the field checks) and the
// contract of a decoded payload.
#pragma once

#include <cmath>
#include <cstring>
#include <vector>

#include "dataset/dataset_format.h"
#include "dataset/payload_codec.h"
#include "tests/fuzz/fuzz_util.h"

namespace tessera::fuzz {

// Rewrites the u64 checksum of a file that ends in the 12-byte trailer
// (u64 XXH64 of all bytes before it, u32 magic); shorter files stay as they are.
inline void reseal(std::vector<std::uint8_t>& b) {
  if (b.size() < dataset::kTrailerBytes) return;
  const std::uint64_t sum = dataset::checksum64(b.data(), b.size() - dataset::kTrailerBytes);
  std::memcpy(b.data() + b.size() - dataset::kTrailerBytes, &sum, sizeof sum);
}

// What decodePayload() promises for an accepted payload.
inline void checkGeometry(const dataset::NodeGeometry& g, const dataset::PayloadExpectation& e) {
  FUZZ_CHECK(g.positions.size() == e.vertex_count);
  FUZZ_CHECK(g.indices.size() == std::size_t{e.triangle_count} * 3);
  for (std::uint32_t i : g.indices) FUZZ_CHECK(i < g.positions.size());
  FUZZ_CHECK(g.normals.size() == (e.has_normals ? g.positions.size() : 0));
  FUZZ_CHECK(g.colors.size() == (e.has_colors ? g.positions.size() : 0));
  // Positions are relative to the origin and inside the box, up to float
  // rounding of the offset.
  for (const glm::vec3& p : g.positions) {
    for (int a = 0; a < 3; ++a) {
      FUZZ_CHECK(std::isfinite(p[a]));
      const double world = e.origin[a] + p[a];
      const double slack = 1e-5 * (std::fabs(e.box.max[a] - e.origin[a]) + std::fabs(e.box.min[a] - e.origin[a])) +
                           1e-6 * std::fabs(e.origin[a]) + 1e-9;
      FUZZ_CHECK(world >= e.box.min[a] - slack && world <= e.box.max[a] + slack);
    }
  }
  for (std::uint32_t n : g.normals) FUZZ_CHECK((n >> 30) == 0);  // w = 0
}

}  // namespace tessera::fuzz
