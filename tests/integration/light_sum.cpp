// test_light_sum: sums tile images in light at their places on the wall and
// compares the sum with a reference image of the whole wall, as a person
// standing before overlapping projectors sees them. For test_projectors.py.
//
//   test_light_sum GAMMA REFERENCE.png TILE.png X Y [TILE.png X Y ...]
//
// Prints, for the pixels lit by two tiles or more ("overlap") and for the
// rest ("single"): how many, the ratio of their summed light to the
// reference's light, and the share whose summed value (the light back to a
// value) differs from the reference's by more than one step, and the largest
// difference. Exit 1 when an image cannot be read or a tile leaves the wall.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "image_io/image_io.h"

int main(int argc, char** argv) {
  if (argc < 6 || (argc - 3) % 3 != 0) {
    std::fprintf(stderr, "usage: test_light_sum GAMMA REFERENCE.png TILE.png X Y [TILE.png X Y ...]\n");
    return 1;
  }
  const double gamma = std::atof(argv[1]);
  std::string error;
  tessera::RgbImage reference;
  if (!tessera::readImage(argv[2], reference, error)) {
    std::fprintf(stderr, "test_light_sum: %s\n", error.c_str());
    return 1;
  }
  const std::size_t pixels = static_cast<std::size_t>(reference.width) * reference.height;
  std::vector<double> light(pixels * 3, 0.0);
  std::vector<int> lit(pixels, 0);
  for (int a = 3; a + 2 < argc; a += 3) {
    tessera::RgbImage tile;
    if (!tessera::readImage(argv[a], tile, error)) {
      std::fprintf(stderr, "test_light_sum: %s\n", error.c_str());
      return 1;
    }
    const int x0 = std::atoi(argv[a + 1]), y0 = std::atoi(argv[a + 2]);
    if (x0 < 0 || y0 < 0 || x0 + tile.width > reference.width || y0 + tile.height > reference.height) {
      std::fprintf(stderr, "test_light_sum: %s at (%d, %d) leaves the %dx%d wall\n", argv[a], x0, y0, reference.width,
                   reference.height);
      return 1;
    }
    for (int y = 0; y < tile.height; ++y) {
      for (int x = 0; x < tile.width; ++x) {
        const std::size_t i = static_cast<std::size_t>(y0 + y) * reference.width + x0 + x;
        ++lit[i];
        for (int k = 0; k < 3; ++k) light[i * 3 + k] += std::pow(tile.row(y)[3 * x + k] / 255.0, gamma);
      }
    }
  }
  struct Part {
    std::size_t pixels = 0, over_one_step = 0;
    double light = 0.0, reference_light = 0.0, largest = 0.0;
  } parts[2];
  for (std::size_t i = 0; i < pixels; ++i) {
    if (lit[i] == 0) continue;
    Part& part = parts[lit[i] > 1 ? 1 : 0];
    ++part.pixels;
    bool over = false;
    for (int k = 0; k < 3; ++k) {
      const double want = reference.pixels[i * 3 + k];
      const double got = 255.0 * std::pow(std::min(1.0, light[i * 3 + k]), 1.0 / gamma);
      part.light += light[i * 3 + k];
      part.reference_light += std::pow(want / 255.0, gamma);
      part.largest = std::max(part.largest, std::abs(got - want));
      over = over || std::abs(got - want) > 1.0;
    }
    part.over_one_step += over;
  }
  const char* names[2] = {"single", "overlap"};
  for (int p = 0; p < 2; ++p) {
    const Part& part = parts[p];
    std::printf("%s_pixels %zu\n%s_light_ratio %.6f\n%s_over_one_step %.6f\n%s_largest %.1f\n", names[p], part.pixels,
                names[p], part.reference_light > 0 ? part.light / part.reference_light : 0.0, names[p],
                part.pixels ? static_cast<double>(part.over_one_step) / part.pixels : 0.0, names[p], part.largest);
  }
  return 0;
}
