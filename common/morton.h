// Morton (Z-order) codes: the bits of three coordinates interleaved, so that
// points sorted by their code lie near their neighbours in the sort. Used to
// order a point payload's points (dataset/) and the builder's cells
// (points/).
#pragma once

#include <cstdint>

namespace tessera {

// The low 21 bits of x spread to every third bit.
constexpr std::uint64_t spreadBits3(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | (x << 32)) & 0x1f00000000ffffull;
  x = (x | (x << 16)) & 0x1f0000ff0000ffull;
  x = (x | (x << 8)) & 0x100f00f00f00f00full;
  x = (x | (x << 4)) & 0x10c30c30c30c30c3ull;
  x = (x | (x << 2)) & 0x1249249249249249ull;
  return x;
}

// x's bits at 3k + 2, y's at 3k + 1, z's at 3k (21 bits of each at most).
constexpr std::uint64_t mortonCode3(std::uint64_t x, std::uint64_t y, std::uint64_t z) {
  return (spreadBits3(x) << 2) | (spreadBits3(y) << 1) | spreadBits3(z);
}

static_assert(mortonCode3(1, 0, 0) == 4 && mortonCode3(0, 1, 0) == 2 && mortonCode3(0, 0, 1) == 1);
static_assert(mortonCode3(0x1fffff, 0x1fffff, 0x1fffff) == 0x7fffffffffffffffull);

}  // namespace tessera
