// An image made on the CPU (a ray-traced tile) in a framebuffer object, so
// that a platform shows it as it shows a GL renderer's: upload() copies an
// RgbImage into an RGBA8 texture attached to the framebuffer, rows turned to
// GL's bottom-to-top order, and Platform::present(framebuffer(), width(),
// height()) blits it. The image itself stays the caller's: readbacks,
// thumbnails and captures come from it, never from this framebuffer.
//
// All calls must come from the thread whose GL context is current.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/image.h"

namespace tessera {

class ImageFramebuffer {
 public:
  ImageFramebuffer() = default;
  ~ImageFramebuffer();
  ImageFramebuffer(const ImageFramebuffer&) = delete;
  ImageFramebuffer& operator=(const ImageFramebuffer&) = delete;

  // Needs a current OpenGL 4.5 context. Creates the texture and the
  // framebuffer for images of width_px x height_px. Returns false with
  // `error` (the size refused, an incomplete framebuffer) on failure.
  bool init(int width_px, int height_px, std::string& error);
  // Copies `image` (rows top to bottom, of the size given to init()) into
  // the texture. After init().
  void upload(const RgbImage& image);

  unsigned framebuffer() const { return framebuffer_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  void release();

  unsigned framebuffer_ = 0, texture_ = 0;
  int width_ = 0, height_ = 0;
  std::vector<std::uint8_t> rows_;  // the image bottom row first, for one upload
};

}  // namespace tessera
