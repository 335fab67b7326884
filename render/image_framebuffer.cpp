// A CPU image shown through a framebuffer object (image_framebuffer.h): one
// glTextureSubImage2D of the rows in GL's order into an RGBA8 texture that
// is the framebuffer's colour attachment. Cost per upload: a copy of the
// image (3 bytes a pixel) and the driver's texture upload; llvmpipe's is a
// memcpy into its tiled layout.
#include "render/image_framebuffer.h"

#include <cassert>
#include <cstdio>
#include <cstring>

#include <GL/gl.h>
#include <GL/glext.h>

#include "render/gl_common.h"

namespace tessera {

ImageFramebuffer::~ImageFramebuffer() { release(); }

void ImageFramebuffer::release() {
  if (framebuffer_ != 0) glDeleteFramebuffers(1, &framebuffer_);
  if (texture_ != 0) glDeleteTextures(1, &texture_);
  framebuffer_ = texture_ = 0;
  width_ = height_ = 0;
}

bool ImageFramebuffer::init(int width_px, int height_px, std::string& error) {
  release();
  if (!gl::checkTargetSize(width_px, height_px, error)) return false;
  width_ = width_px;
  height_ = height_px;
  glCreateTextures(GL_TEXTURE_2D, 1, &texture_);
  glTextureStorage2D(texture_, 1, GL_RGBA8, width_px, height_px);
  glCreateFramebuffers(1, &framebuffer_);
  glNamedFramebufferTexture(framebuffer_, GL_COLOR_ATTACHMENT0, texture_, 0);
  glNamedFramebufferReadBuffer(framebuffer_, GL_COLOR_ATTACHMENT0);
  const GLenum status = glCheckNamedFramebufferStatus(framebuffer_, GL_READ_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04X", status);
    error = std::string("image framebuffer (an RGBA8 texture) is incomplete: status ") + code;
    release();
    return false;
  }
  rows_.resize(static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px) * 3);
  return true;
}

void ImageFramebuffer::upload(const RgbImage& image) {
  assert(framebuffer_ != 0 && "ImageFramebuffer::init() must succeed before upload()");
  assert(image.width == width_ && image.height == height_ && "an image of the framebuffer's size");
  const std::size_t row_bytes = static_cast<std::size_t>(width_) * 3;
  for (int y = 0; y < height_; ++y) {
    std::memcpy(rows_.data() + static_cast<std::size_t>(height_ - 1 - y) * row_bytes, image.row(y), row_bytes);
  }
  GLint alignment = 4;
  glGetIntegerv(GL_UNPACK_ALIGNMENT, &alignment);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glBindBuffer(GL_PIXEL_UNPACK_BUFFER, 0);
  glTextureSubImage2D(texture_, 0, 0, 0, width_, height_, GL_RGB, GL_UNSIGNED_BYTE, rows_.data());
  glPixelStorei(GL_UNPACK_ALIGNMENT, alignment);
}

}  // namespace tessera
