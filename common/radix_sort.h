// Least-significant-digit radix sort of 64-bit keys by their low bits:
// linear in the keys, where std::sort's comparisons were a measurable share
// of the builder (sorting edges and triangles of every gathering).
#pragma once
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace tessera {

// Sorts `keys` by their low `bits` bits (keys must be under 2^bits; the
// order among equal low bits is kept), 11 bits a pass, through `scratch`:
// the same order as std::sort for such keys, in ceil(bits / 11) passes.
inline void radixSort(std::vector<std::uint64_t>& keys, int bits, std::vector<std::uint64_t>& scratch) {
  constexpr int kDigitBits = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kDigitBits;
  scratch.resize(keys.size());
  std::vector<std::size_t> count(kBuckets);
  for (int shift = 0; shift < bits; shift += kDigitBits) {
    std::fill(count.begin(), count.end(), 0);
    for (const std::uint64_t k : keys) ++count[(k >> shift) & (kBuckets - 1)];
    std::size_t at = 0;
    for (std::size_t& c : count) at += std::exchange(c, at);
    for (const std::uint64_t k : keys) scratch[count[(k >> shift) & (kBuckets - 1)]++] = k;
    keys.swap(scratch);
  }
}

// The number of bits `largest` needs (at least one).
inline int bitsFor(std::uint64_t largest) {
  int bits = 1;
  while (bits < 64 && (largest >> bits) != 0) ++bits;
  return bits;
}

}  // namespace tessera
