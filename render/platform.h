// Where a renderer's OpenGL 4.5 core context comes from: a headless EGL
// context on the surfaceless Mesa platform, or a GLFW window on a screen (or
// none, for a headless renderer that draws on the CPU).
// The renderer always draws into its own framebuffer object; a platform only
// creates the context and, for windows, shows that framebuffer.
//
// All calls to one platform instance must come from the thread that called
// init(); the context stays current on that thread.
#pragma once

#include <memory>
#include <string>

namespace tessera {

struct WindowOptions {
  std::string title = "Tessera";
  int monitor = 0;
  int x = 0, y = 0;
  bool fullscreen = false;
  // Ask for a quad-buffered (stereo) window; quadBuffered() says whether
  // the display gave one.
  bool stereo = false;
};

class Platform {
 public:
  virtual ~Platform() = default;
  // Creates the context (and window) and makes it current. Returns false and
  // sets `error` (naming the EGL/GLFW call that failed) on failure.
  virtual bool init(int width_px, int height_px, std::string& error) = 0;
  // Shows the framebuffer `fbo` of the given size: for a window, a blit to the
  // back buffer and a swap; nothing for headless.
  virtual void present(unsigned fbo, int width_px, int height_px) = 0;
  // Whether present() shows anything (false for headless): a renderer that
  // draws on the CPU needs to copy its image into a framebuffer only then.
  virtual bool showsFrames() const = 0;
  // Whether the window has left and right back buffers (WindowOptions::stereo
  // and a display that offers them).
  virtual bool quadBuffered() const { return false; }
  // Shows `left_fbo` to the left eye and `right_fbo` to the right one, then
  // swaps; without quad buffers the left one alone.
  virtual void presentStereo(unsigned left_fbo, unsigned right_fbo, int width_px, int height_px) {
    (void)right_fbo;
    present(left_fbo, width_px, height_px);
  }
  // Processes window events; true once the user asked to close the window.
  virtual bool pollCloseRequested() = 0;
  virtual const char* name() const = 0;
};

std::unique_ptr<Platform> makeHeadlessPlatform();
// Headless with no context: for a renderer that never calls OpenGL (the ray
// tracer); present() shows nothing.
std::unique_ptr<Platform> makeNoContextPlatform();
// nullptr when the build has no GLFW (TESSERA_WITH_GLFW=OFF).
std::unique_ptr<Platform> makeWindowPlatform(const WindowOptions& options);

}  // namespace tessera
