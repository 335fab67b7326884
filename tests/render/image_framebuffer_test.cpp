// ImageFramebuffer: an image made on the CPU, uploaded, is in its
// framebuffer as a renderer's own image is in the renderer's (rows in GL's
// bottom-to-top order), so the platform's blit shows it the right way up
// (a window shows it: tests/render/window_platform_test.cpp); a size the
// driver cannot hold is refused with a message; headless, nothing is shown.
#include <cstdint>
#include <string>
#include <vector>

#include <GL/gl.h>
#include <GL/glext.h>
#include <gtest/gtest.h>

#include "render/image_framebuffer.h"
#include "render/scene_renderer.h"
#include "render_test_util.h"

namespace tessera {
namespace {

using test::GlTest;

// The framebuffer's colour, as glReadPixels gives it (bottom row first), RGB.
std::vector<std::uint8_t> framebufferRgb(unsigned framebuffer, int width, int height) {
  std::vector<std::uint8_t> rgba(static_cast<std::size_t>(width) * height * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  std::vector<std::uint8_t> rgb;
  for (std::size_t i = 0; i < rgba.size(); i += 4) rgb.insert(rgb.end(), {rgba[i], rgba[i + 1], rgba[i + 2]});
  return rgb;
}

class ImageFramebufferTest : public GlTest {};

TEST_F(ImageFramebufferTest, AHeadlessPlatformShowsNothing) { EXPECT_FALSE(platform_->showsFrames()); }

TEST_F(ImageFramebufferTest, AnUploadedImageIsInTheFramebufferAsTheRenderersOwn) {
  // An image whose rows and columns differ: a red quad in the top left of
  // the view, a green one in the bottom right, on the sky. 67 columns: rows
  // of an odd number of bytes.
  constexpr int kWidth = 67, kHeight = 40;
  const Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0);
  const double aspect = double(kWidth) / kHeight;
  Mesh mesh;
  test::addQuadZ(mesh, {-1.0, 0.8, -5.0}, 0.6, 0.4, {220, 40, 40, 255});
  test::addQuadZ(mesh, {1.2, -0.9, -5.0}, 0.5, 0.3, {40, 220, 40, 255});
  SceneRenderer renderer;
  std::string error;
  ASSERT_TRUE(renderer.init(kWidth, kHeight, error)) << error;
  renderer.setMesh(mesh);
  renderer.draw(camera, test::symmetricFrustum(camera, aspect));
  const RgbImage image = renderer.readback();
  const std::uint8_t* red = image.row(13) + 3 * 25;  // the red quad's centre, rows top to bottom
  EXPECT_GT(red[0], 150);
  EXPECT_LT(red[1], 80);

  ImageFramebuffer shown;
  ASSERT_TRUE(shown.init(kWidth, kHeight, error)) << error;
  EXPECT_NE(shown.framebuffer(), 0u);
  EXPECT_EQ(shown.width(), kWidth);
  EXPECT_EQ(shown.height(), kHeight);
  shown.upload(image);
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
  const std::vector<std::uint8_t> expected = framebufferRgb(renderer.framebuffer(), kWidth, kHeight);
  EXPECT_EQ(framebufferRgb(shown.framebuffer(), kWidth, kHeight), expected);

  // A second upload replaces the first: the image flipped top to bottom
  // is no longer the renderer's.
  RgbImage flipped(kWidth, kHeight);
  for (int y = 0; y < kHeight; ++y) {
    std::copy(image.row(y), image.row(y) + 3 * kWidth, flipped.row(kHeight - 1 - y));
  }
  shown.upload(flipped);
  EXPECT_NE(framebufferRgb(shown.framebuffer(), kWidth, kHeight), expected);
}

TEST_F(ImageFramebufferTest, ASizeTheDriverCannotHoldIsRefused) {
  ImageFramebuffer shown;
  std::string error;
  EXPECT_FALSE(shown.init(0, 10, error));
  EXPECT_NE(error.find("render size 0x10 is not positive"), std::string::npos) << error;
  EXPECT_FALSE(shown.init(1 << 20, 4, error));
  EXPECT_NE(error.find("exceeds the driver's limit"), std::string::npos) << error;
  EXPECT_EQ(shown.framebuffer(), 0u);
}

}  // namespace
}  // namespace tessera
