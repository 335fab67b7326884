// The client's window layer. With GLFW and an X server (xvfb-run in CTest) it
// opens a GL 2.1 window, shows a mosaic and reports no input; without DISPLAY
// open() fails with a message that says what to do; a build without GLFW
// (window_absent.cpp) fails with a message naming the build option.
#include "client/window.h"

#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

namespace tessera::client {
namespace {

bool isStub(const std::string& error) { return error.find("without GLFW") != std::string::npos; }

TEST(MosaicWindow, OpensShowsAndPolls) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no DISPLAY (run under xvfb-run -a)";
  MosaicWindow window;
  std::string error;
  if (!window.open("tessera-client window test", 320, 200, error)) {
    if (isStub(error)) GTEST_SKIP() << "built without GLFW";
    FAIL() << error;
  }
  int width = 0, height = 0;
  window.framebufferSize(width, height);
  EXPECT_GT(width, 0);
  EXPECT_GT(height, 0);
  RgbImage image(160, 100, 90);
  for (int frame = 0; frame < 3; ++frame) {
    window.show(image);
    window.setTitle("frame " + std::to_string(frame));
    WindowInput input;
    window.poll(0.01, input);
    EXPECT_FALSE(input.close_requested);
    EXPECT_FALSE(input.toggle_orbit);
    EXPECT_EQ(input.look_dx_px, 0.0);
    EXPECT_EQ(input.scroll, 0.0);
  }
}

TEST(MosaicWindow, WithoutADisplayOpenFailsWithAMessage) {
  const char* display = std::getenv("DISPLAY");
  const std::string saved = display != nullptr ? display : "";
  unsetenv("DISPLAY");
  std::string error;
  {
    MosaicWindow window;
    EXPECT_FALSE(window.open("no display", 64, 64, error));
  }
  if (display != nullptr) setenv("DISPLAY", saved.c_str(), 1);
  if (isStub(error)) {
    EXPECT_NE(error.find("--path"), std::string::npos) << error;
  } else {
    EXPECT_NE(error.find("DISPLAY"), std::string::npos) << error;
  }
}

}  // namespace
}  // namespace tessera::client
