// A tile shown on a real screen: a GLFW 3.3 window (X11) with an OpenGL 4.5
// core context, fullscreen on the chosen monitor or a fixed-size window at a
// desktop position (TileDisplay::position_px). present() blits the renderer's
// FBO and swaps with vsync off (the servers' swap barrier is the sync).
// Cost: one blit per frame.
#include <mutex>
#include <string>

#include <GL/gl.h>
#include <GL/glext.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "render/platform.h"

namespace tessera {
namespace {

// GLFW reports errors through one process-wide callback; keep the last one
// so init() can name it. glfwInit/glfwTerminate are process-wide too.
std::mutex glfw_mutex;
int glfw_users = 0;
std::string last_glfw_error;

void onGlfwError(int code, const char* description) {
  last_glfw_error = "GLFW error " + std::to_string(code) + ": " + (description ? description : "");
}

std::string withGlfwError(const std::string& message) {
  if (last_glfw_error.empty()) return message;
  return message + " (" + last_glfw_error + ")";
}

class WindowPlatform final : public Platform {
 public:
  explicit WindowPlatform(const WindowOptions& options) : options_(options) {}

  ~WindowPlatform() override {
    if (window_ != nullptr) glfwDestroyWindow(window_);
    if (initialized_) {
      std::lock_guard<std::mutex> lock(glfw_mutex);
      if (--glfw_users == 0) glfwTerminate();
    }
  }

  bool init(int width_px, int height_px, std::string& error) override {
    {
      std::lock_guard<std::mutex> lock(glfw_mutex);
      glfwSetErrorCallback(onGlfwError);
      last_glfw_error.clear();
      if (glfw_users == 0 && !glfwInit()) {
        error = withGlfwError("glfwInit failed: no X display: set DISPLAY or use headless");
        return false;
      }
      ++glfw_users;
      initialized_ = true;
    }

    // The monitor matters for fullscreen only; a window goes to its desktop
    // position, whichever monitor shows that.
    GLFWmonitor* monitor = nullptr;
    if (options_.fullscreen) {
      int monitor_count = 0;
      GLFWmonitor** monitors = glfwGetMonitors(&monitor_count);
      if (options_.monitor < 0 || options_.monitor >= monitor_count) {
        error = "monitor " + std::to_string(options_.monitor) + " does not exist; valid 0.." +
                std::to_string(monitor_count - 1) + " (glfwGetMonitors found " + std::to_string(monitor_count) + ")";
        return false;
      }
      monitor = monitors[options_.monitor];
    }

    glfwDefaultWindowHints();
    glfwWindowHint(GLFW_CLIENT_API, GLFW_OPENGL_API);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
    glfwWindowHint(GLFW_DOUBLEBUFFER, GLFW_TRUE);
    // Opaque: the frame's alpha marks back faces (back_faces.h), which a
    // compositor must not show as holes.
    glfwWindowHint(GLFW_ALPHA_BITS, 0);
    // The renderer draws into its own FBO; the window needs no depth buffer.
    glfwWindowHint(GLFW_DEPTH_BITS, 0);
    glfwWindowHint(GLFW_STENCIL_BITS, 0);
    // A wall keeps every fullscreen tile up when another window takes focus.
    glfwWindowHint(GLFW_AUTO_ICONIFY, GLFW_FALSE);
    // Windowed tiles are placed before they are shown.
    glfwWindowHint(GLFW_VISIBLE, options_.fullscreen ? GLFW_TRUE : GLFW_FALSE);

    if (options_.stereo) {
      glfwWindowHint(GLFW_STEREO, GLFW_TRUE);
      window_ = glfwCreateWindow(width_px, height_px, options_.title.c_str(), monitor, nullptr);
      glfwWindowHint(GLFW_STEREO, GLFW_FALSE);
      // No stereo visual on this display: the plain window below, and
      // quadBuffered() says so.
      if (window_ == nullptr) glfwGetError(nullptr);
    }
    if (window_ == nullptr) window_ = glfwCreateWindow(width_px, height_px, options_.title.c_str(), monitor, nullptr);
    if (window_ == nullptr) {
      error = withGlfwError("glfwCreateWindow(" + std::to_string(width_px) + "x" + std::to_string(height_px) +
                            ", OpenGL 4.5 core) failed");
      return false;
    }
    if (!options_.fullscreen) {
      glfwSetWindowPos(window_, options_.x, options_.y);
      glfwShowWindow(window_);
    }
    glfwMakeContextCurrent(window_);
    glfwSwapInterval(0);
    GLboolean stereo = GL_FALSE;
    glGetBooleanv(GL_STEREO, &stereo);
    quad_buffered_ = stereo == GL_TRUE;
    return true;
  }

  bool quadBuffered() const override { return quad_buffered_; }

  void presentStereo(unsigned left_fbo, unsigned right_fbo, int width_px, int height_px) override {
    if (!quad_buffered_) {
      present(left_fbo, width_px, height_px);
      return;
    }
    int target_w = 0, target_h = 0;
    glfwGetFramebufferSize(window_, &target_w, &target_h);
    const GLenum filter = (target_w == width_px && target_h == height_px) ? GL_NEAREST : GL_LINEAR;
    for (const auto& [fbo, buffer] : {std::pair{left_fbo, GL_BACK_LEFT}, std::pair{right_fbo, GL_BACK_RIGHT}}) {
      glNamedFramebufferDrawBuffer(0, buffer);
      glBlitNamedFramebuffer(fbo, 0, 0, 0, width_px, height_px, 0, 0, target_w, target_h, GL_COLOR_BUFFER_BIT, filter);
    }
    glNamedFramebufferDrawBuffer(0, GL_BACK_LEFT);
    glfwSwapBuffers(window_);
  }

  void present(unsigned fbo, int width_px, int height_px) override {
    int target_w = 0, target_h = 0;
    glfwGetFramebufferSize(window_, &target_w, &target_h);
    const GLenum filter = (target_w == width_px && target_h == height_px) ? GL_NEAREST : GL_LINEAR;
    glBlitNamedFramebuffer(fbo, 0, 0, 0, width_px, height_px, 0, 0, target_w, target_h, GL_COLOR_BUFFER_BIT, filter);
    glfwSwapBuffers(window_);
  }

  bool showsFrames() const override { return true; }

  bool pollCloseRequested() override {
    glfwPollEvents();
    return glfwWindowShouldClose(window_) != 0;
  }

  const char* name() const override { return "GLFW window"; }

 private:
  WindowOptions options_;
  GLFWwindow* window_ = nullptr;
  bool initialized_ = false;
  bool quad_buffered_ = false;
};

}  // namespace

std::unique_ptr<Platform> makeWindowPlatform(const WindowOptions& options) {
  return std::make_unique<WindowPlatform>(options);
}

}  // namespace tessera
