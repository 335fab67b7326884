// The mosaic window on GLFW 3.3 with a GL 2.1 compatibility context: the image
// is uploaded as one texture and drawn as a letterboxed quad. Input arrives
// through GLFW callbacks and accumulates until the next poll().
#include "client/window.h"

#include <algorithm>

#include <GLFW/glfw3.h>

namespace tessera::client {

namespace {

std::string& lastGlfwError() {
  static std::string error;
  return error;
}

void onGlfwError(int code, const char* description) {
  lastGlfwError() = "GLFW error " + std::to_string(code) + ": " + description;
}

}  // namespace

struct MosaicWindow::Impl {
  GLFWwindow* window_ = nullptr;
  bool glfw_initialised_ = false;
  GLuint texture_ = 0;
  int texture_width_ = 0, texture_height_ = 0;
  WindowInput pending_;
  bool dragging_ = false;
  double cursor_x_ = 0.0, cursor_y_ = 0.0;

  static Impl& of(GLFWwindow* window) { return *static_cast<Impl*>(glfwGetWindowUserPointer(window)); }

  static void onKey(GLFWwindow* window, int key, int, int action, int) {
    Impl& impl = of(window);
    if (action != GLFW_PRESS) return;
    if (key == GLFW_KEY_ESCAPE) impl.pending_.close_requested = true;
    if (key == GLFW_KEY_O) impl.pending_.toggle_orbit = !impl.pending_.toggle_orbit;
    if (key == GLFW_KEY_R) impl.pending_.refit = true;
  }

  static void onMouseButton(GLFWwindow* window, int button, int action, int) {
    Impl& impl = of(window);
    if (button != GLFW_MOUSE_BUTTON_LEFT) return;
    impl.dragging_ = action == GLFW_PRESS;
    glfwGetCursorPos(window, &impl.cursor_x_, &impl.cursor_y_);
  }

  static void onCursor(GLFWwindow* window, double x, double y) {
    Impl& impl = of(window);
    if (impl.dragging_) {
      impl.pending_.look_dx_px += x - impl.cursor_x_;
      impl.pending_.look_dy_px += y - impl.cursor_y_;
    }
    impl.cursor_x_ = x;
    impl.cursor_y_ = y;
  }

  static void onScroll(GLFWwindow* window, double, double dy) { of(window).pending_.scroll += dy; }

  static void onFramebufferSize(GLFWwindow* window, int, int) { of(window).pending_.resized = true; }
};

MosaicWindow::MosaicWindow() : impl_(std::make_unique<Impl>()) {}

MosaicWindow::~MosaicWindow() {
  if (impl_->window_ != nullptr) {
    glfwMakeContextCurrent(impl_->window_);
    if (impl_->texture_ != 0) glDeleteTextures(1, &impl_->texture_);
    glfwDestroyWindow(impl_->window_);
  }
  if (impl_->glfw_initialised_) glfwTerminate();
}

bool MosaicWindow::open(const std::string& title, int width_px, int height_px, std::string& error) {
  glfwSetErrorCallback(onGlfwError);
  if (glfwInit() != GLFW_TRUE) {
    error = "cannot start GLFW (is DISPLAY set? run under xvfb-run for tests): " + lastGlfwError();
    return false;
  }
  impl_->glfw_initialised_ = true;
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 2);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 1);
  impl_->window_ = glfwCreateWindow(std::max(width_px, 64), std::max(height_px, 64), title.c_str(), nullptr, nullptr);
  if (impl_->window_ == nullptr) {
    error = "cannot open a window with an OpenGL 2.1 context: " + lastGlfwError();
    return false;
  }
  glfwSetWindowUserPointer(impl_->window_, impl_.get());
  glfwSetKeyCallback(impl_->window_, Impl::onKey);
  glfwSetMouseButtonCallback(impl_->window_, Impl::onMouseButton);
  glfwSetCursorPosCallback(impl_->window_, Impl::onCursor);
  glfwSetScrollCallback(impl_->window_, Impl::onScroll);
  glfwSetFramebufferSizeCallback(impl_->window_, Impl::onFramebufferSize);
  glfwMakeContextCurrent(impl_->window_);
  glfwSwapInterval(1);
  glGenTextures(1, &impl_->texture_);
  glBindTexture(GL_TEXTURE_2D, impl_->texture_);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return true;
}

void MosaicWindow::poll(double timeout_s, WindowInput& input) {
  input = WindowInput{};
  if (impl_->window_ == nullptr) {
    input.close_requested = true;
    return;
  }
  glfwWaitEventsTimeout(std::max(timeout_s, 0.0));
  input = impl_->pending_;
  impl_->pending_ = WindowInput{};
  GLFWwindow* w = impl_->window_;
  input.close_requested = input.close_requested || glfwWindowShouldClose(w) == GLFW_TRUE;
  input.move_forward = glfwGetKey(w, GLFW_KEY_W) == GLFW_PRESS;
  input.move_back = glfwGetKey(w, GLFW_KEY_S) == GLFW_PRESS;
  input.move_left = glfwGetKey(w, GLFW_KEY_A) == GLFW_PRESS;
  input.move_right = glfwGetKey(w, GLFW_KEY_D) == GLFW_PRESS;
  input.move_down = glfwGetKey(w, GLFW_KEY_Q) == GLFW_PRESS;
  input.move_up = glfwGetKey(w, GLFW_KEY_E) == GLFW_PRESS;
  input.fast = glfwGetKey(w, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS || glfwGetKey(w, GLFW_KEY_RIGHT_SHIFT) == GLFW_PRESS;
}

void MosaicWindow::show(const RgbImage& image) {
  if (impl_->window_ == nullptr || image.width <= 0 || image.height <= 0) return;
  glfwMakeContextCurrent(impl_->window_);
  int fb_width = 0, fb_height = 0;
  glfwGetFramebufferSize(impl_->window_, &fb_width, &fb_height);
  if (fb_width <= 0 || fb_height <= 0) return;  // minimised
  glViewport(0, 0, fb_width, fb_height);
  glClearColor(0.1f, 0.1f, 0.1f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);

  glBindTexture(GL_TEXTURE_2D, impl_->texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (image.width != impl_->texture_width_ || image.height != impl_->texture_height_) {
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, image.width, image.height, 0, GL_RGB, GL_UNSIGNED_BYTE,
                 image.pixels.data());
    impl_->texture_width_ = image.width;
    impl_->texture_height_ = image.height;
  } else {
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, image.width, image.height, GL_RGB, GL_UNSIGNED_BYTE, image.pixels.data());
  }

  // Letterbox: the largest scale that fits, centred, in normalised coordinates.
  const double scale =
      std::min(static_cast<double>(fb_width) / image.width, static_cast<double>(fb_height) / image.height);
  const auto half_w = static_cast<float>(image.width * scale / fb_width);
  const auto half_h = static_cast<float>(image.height * scale / fb_height);
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  glEnable(GL_TEXTURE_2D);
  glColor3f(1.0f, 1.0f, 1.0f);
  glBegin(GL_QUADS);
  // Texture row 0 is the image's top row.
  glTexCoord2f(0.0f, 1.0f);
  glVertex2f(-half_w, -half_h);
  glTexCoord2f(1.0f, 1.0f);
  glVertex2f(half_w, -half_h);
  glTexCoord2f(1.0f, 0.0f);
  glVertex2f(half_w, half_h);
  glTexCoord2f(0.0f, 0.0f);
  glVertex2f(-half_w, half_h);
  glEnd();
  glDisable(GL_TEXTURE_2D);
  glfwSwapBuffers(impl_->window_);
}

void MosaicWindow::framebufferSize(int& width_px, int& height_px) const {
  width_px = 0;
  height_px = 0;
  if (impl_->window_ != nullptr) glfwGetFramebufferSize(impl_->window_, &width_px, &height_px);
}

void MosaicWindow::setTitle(const std::string& title) {
  if (impl_->window_ != nullptr) glfwSetWindowTitle(impl_->window_, title.c_str());
}

}  // namespace tessera::client
