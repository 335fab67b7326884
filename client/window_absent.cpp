// The window layer of a build without GLFW (TESSERA_WITH_GLFW=OFF): open()
// fails with a message that names the build option; nothing else runs.
#include "client/window.h"

namespace tessera::client {

struct MosaicWindow::Impl {};

MosaicWindow::MosaicWindow() = default;
MosaicWindow::~MosaicWindow() = default;

bool MosaicWindow::open(const std::string&, int, int, std::string& error) {
  error =
      "tessera-client was built without GLFW (TESSERA_WITH_GLFW=OFF), so it has no window; "
      "use --path FILE for headless playback, or rebuild with -DTESSERA_WITH_GLFW=ON";
  return false;
}

void MosaicWindow::poll(double, WindowInput& input) {
  input = WindowInput{};
  input.close_requested = true;
}

void MosaicWindow::show(const RgbImage&) {}
void MosaicWindow::setTitle(const std::string&) {}

void MosaicWindow::framebufferSize(int& width_px, int& height_px) const {
  width_px = 0;
  height_px = 0;
}

}  // namespace tessera::client
