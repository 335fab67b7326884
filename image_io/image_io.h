// Image files through OpenImageIO (PNG, EXR, ...; chosen by extension), and
// the image comparison the stitching test and benchmarks use.
#pragma once

#include <string>

#include "common/image.h"

namespace tessera {

// Writes `image` to `path`, first to `path.tmp` then renamed, so a reader
// never sees a half-written file. Returns false and sets `error` on failure.
bool writeImage(const std::string& path, const RgbImage& image, std::string& error);
bool readImage(const std::string& path, RgbImage& image, std::string& error);

struct ImageDifference {
  double psnr_db = 0.0;
  double rms = 0.0;           // 0..1
  double max_error = 0.0;     // 0..1
  long long pixels_over = 0;  // pixels whose error exceeds the threshold
  long long pixels_total = 0;
};

// Compares two images of equal size (ImageBufAlgo::compare). `threshold` is
// on the 0..1 scale.
bool compareImages(const RgbImage& a, const RgbImage& b, double threshold, ImageDifference& out, std::string& error);

// Draws `text` with its top-left at (x, y) in pixels, `height_px` tall, in
// `rgb` (ImageBufAlgo::render_text with a system font). Returns false when no
// font is available; the image is then unchanged.
bool drawText(RgbImage& image, int x, int y, const std::string& text, int height_px, const float rgb[3]);

}  // namespace tessera
