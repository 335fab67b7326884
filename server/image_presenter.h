// Shows a tile's image made on the CPU (a ray-traced tile) on a platform:
// in a window, through an ImageFramebuffer made on first use; headless,
// nothing is uploaded. Shared by the ray-traced tile scenes.
//
// Thread: the one whose Platform context is current.
#pragma once

#include <cstdio>
#include <string>

#include "common/image.h"
#include "render/image_framebuffer.h"
#include "render/platform.h"

namespace tessera {

class ImagePresenter {
 public:
  // `tile` names the tile in the one line printed when the window cannot
  // show images (then nothing more is tried).
  void present(Platform& platform, const RgbImage& image, int tile) {
    if (!platform.showsFrames() || failed_) return;
    if (framebuffer_.framebuffer() == 0) {
      std::string error;
      if (!framebuffer_.init(image.width, image.height, error)) {
        std::fprintf(stderr, "[tile %d] the traced image cannot be shown in the window: %s\n", tile, error.c_str());
        failed_ = true;
        return;
      }
    }
    framebuffer_.upload(image);
    platform.present(framebuffer_.framebuffer(), framebuffer_.width(), framebuffer_.height());
  }

  // The two eyes of a quad-buffered window (Platform::presentStereo).
  void presentStereo(Platform& platform, const RgbImage& left, const RgbImage& right, int tile) {
    if (!platform.showsFrames() || failed_) return;
    if (right_.framebuffer() == 0) {
      std::string error;
      if (!framebuffer_.init(left.width, left.height, error) || !right_.init(right.width, right.height, error)) {
        std::fprintf(stderr, "[tile %d] the eyes' images cannot be shown in the window: %s\n", tile, error.c_str());
        failed_ = true;
        return;
      }
    }
    framebuffer_.upload(left);
    right_.upload(right);
    platform.presentStereo(framebuffer_.framebuffer(), right_.framebuffer(), left.width, left.height);
  }

 private:
  ImageFramebuffer framebuffer_, right_;
  bool failed_ = false;
};

}  // namespace tessera
