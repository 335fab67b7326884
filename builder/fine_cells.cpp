// Fine cells of the partition (fine_cells.h). The grid is written here
// because the index must be bit for bit the one the splits' bisection gives
// (a triangle's cell decides its node); a plain floor((x - min) / size) can
// land on the other side of a centre that the bisection rounded.
#include "builder/fine_cells.h"

#include <cassert>

namespace tessera::builder {

std::uint32_t fineCellOf(const glm::dvec3& c, const Box3& region, int levels) {
  std::uint32_t index = 0;
  for (int a = 0; a < 3; ++a) {
    double lo = region.min[a], hi = region.max[a];
    const double x = c[a];
    for (int l = levels - 1; l >= 0; --l) {
      const double mid = (lo + hi) * 0.5;
      const bool upper = x >= mid;
      index |= static_cast<std::uint32_t>(upper) << (3 * l + a);
      (upper ? lo : hi) = mid;
    }
  }
  return index;
}

namespace {

// In order: the centres of [lo, hi] and of its halves, `depth` levels deep.
void appendCentres(double lo, double hi, int depth, std::vector<double>& out) {
  if (depth == 0) return;
  const double mid = (lo + hi) * 0.5;
  appendCentres(lo, mid, depth - 1, out);
  out.push_back(mid);
  appendCentres(mid, hi, depth - 1, out);
}

// The low 10 bits of v, one every third bit.
std::uint32_t spreadBits(std::uint32_t v) {
  v &= 0x3ffu;
  v = (v | v << 16) & 0x30000ffu;
  v = (v | v << 8) & 0x300f00fu;
  v = (v | v << 4) & 0x30c30c3u;
  v = (v | v << 2) & 0x9249249u;
  return v;
}

}  // namespace

FineCellGrid::FineCellGrid(const Box3& region, int levels) : last_((std::uint32_t{1} << levels) - 1) {
  assert(levels >= 1 && levels <= 10);
  for (int a = 0; a < 3; ++a) {
    centres_[a].reserve(last_);
    appendCentres(region.min[a], region.max[a], levels, centres_[a]);
    min_[a] = region.min[a];
    const double size = region.max[a] - region.min[a];
    scale_[a] = size > 0.0 ? static_cast<double>(last_ + 1) / size : 0.0;
  }
}

std::uint32_t FineCellGrid::cellOf(const glm::dvec3& c) const {
  std::uint32_t index = 0;
  for (int a = 0; a < 3; ++a) {
    const std::vector<double>& centres = centres_[a];
    const double x = c[a];
    // The bisection's rank: centres[k - 1] <= x < centres[k].
    const double guess = scale_[a] > 0.0 ? (x - min_[a]) * scale_[a] : static_cast<double>(last_);
    std::uint32_t k = guess <= 0.0                          ? 0u
                      : guess >= static_cast<double>(last_) ? last_
                                                            : static_cast<std::uint32_t>(guess);
    while (k > 0 && !(x >= centres[k - 1])) --k;
    while (k < last_ && x >= centres[k]) ++k;
    index |= spreadBits(k) << a;
  }
  return index;
}

}  // namespace tessera::builder
