// The GLFW window platform: under an X server (xvfb-run in CTest) it opens a
// 4.5 core window, the renderer draws into its FBO and present() blits and
// swaps, and so it does for an image made on the CPU (ImageFramebuffer);
// without DISPLAY, init() fails with a message that says what to do. The
// drawing tests skip cleanly when there is no DISPLAY.
#include <cstdlib>
#include <memory>
#include <string>

#include <GL/gl.h>
#include <GL/glext.h>
#include <gtest/gtest.h>

#include "render/image_framebuffer.h"
#include "render/platform.h"
#include "render/scene_renderer.h"

namespace tessera {
namespace {

TEST(WindowPlatform, DrawsAndPresentsUnderX) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no DISPLAY (run under xvfb-run -a)";
  WindowOptions options;
  options.title = "tessera window platform test";
  options.x = 10;
  options.y = 20;
  std::unique_ptr<Platform> platform = makeWindowPlatform(options);
  ASSERT_NE(platform, nullptr) << "this build has GLFW, so a window platform must exist";
  std::string error;
  ASSERT_TRUE(platform->init(64, 48, error)) << error;

  Mesh mesh;
  mesh.positions = {{-0.2, -0.2, -5}, {0.2, -0.2, -5}, {0.2, 0.2, -5}, {-0.2, 0.2, -5}};
  mesh.normals.assign(4, glm::vec3(0, 0, 1));
  mesh.colors.assign(4, Rgba8{20, 200, 100, 255});
  mesh.indices = {0, 1, 2, 0, 2, 3};
  SceneRenderer renderer;
  ASSERT_TRUE(renderer.init(64, 48, error)) << error;
  renderer.setMesh(mesh);
  Camera camera;
  Frustum frustum;
  frustum.near_m = camera.near_m;
  frustum.far_m = camera.far_m;
  frustum.top = 0.01;
  frustum.bottom = -0.01;
  frustum.right = 0.01 * 64.0 / 48.0;
  frustum.left = -frustum.right;
  const RenderStats stats = renderer.draw(camera, frustum);
  EXPECT_EQ(stats.chunks_drawn, 1u);
  for (int frame = 0; frame < 3; ++frame) {
    platform->present(renderer.framebuffer(), renderer.width(), renderer.height());
    EXPECT_FALSE(platform->pollCloseRequested());
  }
  // The blit and swap raise no GL error. (What the X server shows is not
  // read back: Mesa's software GLX does not give the front buffer back.)
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
  const RgbImage image = renderer.readback();
  const std::uint8_t* centre = image.row(24) + 3 * 32;
  EXPECT_NEAR(centre[0], 20, 1);
  EXPECT_NEAR(centre[1], 200, 1);
  EXPECT_NEAR(centre[2], 100, 1);
}

TEST(WindowPlatform, PresentsAnImageMadeOnTheCpu) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no DISPLAY (run under xvfb-run -a)";
  std::unique_ptr<Platform> platform = makeWindowPlatform(WindowOptions{});
  ASSERT_NE(platform, nullptr);
  std::string error;
  ASSERT_TRUE(platform->init(64, 48, error)) << error;
  EXPECT_TRUE(platform->showsFrames());
  RgbImage image(64, 48);
  for (std::size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = static_cast<std::uint8_t>(i * 7);
  ImageFramebuffer shown;
  ASSERT_TRUE(shown.init(64, 48, error)) << error;
  for (int frame = 0; frame < 3; ++frame) {
    shown.upload(image);
    platform->present(shown.framebuffer(), shown.width(), shown.height());
    EXPECT_FALSE(platform->pollCloseRequested());
  }
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
}

TEST(WindowPlatform, NoDisplayIsAClearError) {
  const char* display = std::getenv("DISPLAY");
  const std::string saved = display != nullptr ? display : "";
  unsetenv("DISPLAY");
  std::string error;
  {
    std::unique_ptr<Platform> platform = makeWindowPlatform(WindowOptions{});
    ASSERT_NE(platform, nullptr);
    EXPECT_FALSE(platform->init(64, 48, error));
  }
  if (display != nullptr) setenv("DISPLAY", saved.c_str(), 1);
  EXPECT_NE(error.find("no X display: set DISPLAY or use headless"), std::string::npos) << error;
}

}  // namespace
}  // namespace tessera
