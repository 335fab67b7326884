// RGB8 image helpers: integer box-filter downsampling (the thumbnails), blit
// and nearest-neighbour resize (the mosaic). O(source pixels).
#include "common/image.h"

#include <algorithm>
#include <cassert>
#include <cstring>

namespace tessera {

RgbImage downsample(const RgbImage& src, int factor) {
  assert(factor >= 1);
  if (factor == 1) return src;
  const int w = (src.width + factor - 1) / factor, h = (src.height + factor - 1) / factor;
  RgbImage dst(w, h);
  std::vector<std::uint32_t> sum(static_cast<std::size_t>(w) * 3);
  for (int oy = 0; oy < h; ++oy) {
    std::fill(sum.begin(), sum.end(), 0u);
    const int y0 = oy * factor, y1 = std::min(src.height, y0 + factor);
    for (int y = y0; y < y1; ++y) {
      // Box by box along the row: no division per pixel (the thumbnails are
      // made every frame, from every tile).
      const std::uint8_t* p = src.row(y);
      for (int ox = 0; ox < w; ++ox) {
        const int n = std::min(factor, src.width - ox * factor);
        std::uint32_t r = 0, g = 0, b = 0;
        for (int k = 0; k < n; ++k, p += 3) r += p[0], g += p[1], b += p[2];
        std::uint32_t* s = &sum[static_cast<std::size_t>(ox) * 3];
        s[0] += r, s[1] += g, s[2] += b;
      }
    }
    std::uint8_t* out = dst.row(oy);
    for (int ox = 0; ox < w; ++ox) {
      const int x0 = ox * factor, x1 = std::min(src.width, x0 + factor);
      const std::uint32_t count = static_cast<std::uint32_t>((x1 - x0) * (y1 - y0));
      for (int c = 0; c < 3; ++c) out[ox * 3 + c] = static_cast<std::uint8_t>((sum[ox * 3 + c] + count / 2) / count);
    }
  }
  return dst;
}

void blit(const RgbImage& src, RgbImage& dst, int x, int y) {
  const int x0 = std::max(0, x), x1 = std::min(dst.width, x + src.width);
  if (x1 <= x0) return;
  for (int sy = std::max(0, -y); sy < src.height && y + sy < dst.height; ++sy) {
    std::memcpy(dst.row(y + sy) + x0 * 3, src.row(sy) + (x0 - x) * 3, static_cast<std::size_t>(x1 - x0) * 3);
  }
}

RgbImage resizeNearest(const RgbImage& src, int w, int h) {
  RgbImage dst(w, h);
  if (src.width == 0 || src.height == 0) return dst;
  for (int y = 0; y < h; ++y) {
    const int sy = static_cast<int>(static_cast<long long>(y) * src.height / h);
    for (int x = 0; x < w; ++x) {
      const int sx = static_cast<int>(static_cast<long long>(x) * src.width / w);
      std::memcpy(dst.row(y) + x * 3, src.row(sy) + sx * 3, 3);
    }
  }
  return dst;
}

}  // namespace tessera
