// An 8-bit RGB image in memory, rows top to bottom, and the few operations the
// servers and client need on it. No file I/O here (see image_io/image_io.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tessera {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  // width*height*3

  RgbImage() = default;
  RgbImage(int w, int h, std::uint8_t fill = 0)
      : width(w), height(h), pixels(static_cast<std::size_t>(w) * h * 3, fill) {}
  std::uint8_t* row(int y) { return pixels.data() + static_cast<std::size_t>(y) * width * 3; }
  const std::uint8_t* row(int y) const { return pixels.data() + static_cast<std::size_t>(y) * width * 3; }
};

// Box-filters `src` by an integer factor (>= 1); the result is
// ceil(width/factor) x ceil(height/factor), edge boxes averaging what they cover.
RgbImage downsample(const RgbImage& src, int factor);

// Copies `src` into `dst` with its top-left corner at (x, y), clipped to dst.
void blit(const RgbImage& src, RgbImage& dst, int x, int y);

// Nearest-neighbour resize to exactly w x h.
RgbImage resizeNearest(const RgbImage& src, int w, int h);

}  // namespace tessera
