// Headless OpenGL 4.5 core context on Mesa's surfaceless EGL platform
// (EGL_MESA_platform_surfaceless, EGL_KHR_surfaceless_context): no window, no
// X server; the renderer draws into its own FBO. Cost: one context, ~90 MB.
#include <cstdio>
#include <mutex>
#include <string>

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include "render/platform.h"

namespace tessera {
namespace {

const char* eglErrorName(EGLint code) {
  switch (code) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    default:
      return "unknown EGL error";
  }
}

// "eglCreateContext failed: EGL error 0x3009 (EGL_BAD_MATCH)" plus a hint.
std::string eglFailure(const char* call, const std::string& hint = {}) {
  const EGLint code = eglGetError();
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "0x%04X", static_cast<unsigned>(code));
  std::string message = std::string(call) + " failed: EGL error " + buffer + " (" + eglErrorName(code) + ")";
  if (!hint.empty()) message += "; " + hint;
  return message;
}

bool hasExtension(const char* list, const std::string& name) {
  if (list == nullptr) return false;
  const std::string all = std::string(" ") + list + " ";
  return all.find(" " + name + " ") != std::string::npos;
}

// eglGetPlatformDisplay returns one display per platform for the whole
// process, and eglTerminate would pull it from under every other context:
// terminate only when the last headless platform goes.
std::mutex display_mutex;
int display_users = 0;

class HeadlessPlatform final : public Platform {
 public:
  ~HeadlessPlatform() override {
    if (display_ == EGL_NO_DISPLAY) return;
    if (context_ != EGL_NO_CONTEXT) {
      if (eglGetCurrentContext() == context_) {
        eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      }
      eglDestroyContext(display_, context_);
    }
    if (initialized_) {
      std::lock_guard<std::mutex> lock(display_mutex);
      if (--display_users == 0) eglTerminate(display_);
    }
  }

  bool init(int /*width_px*/, int /*height_px*/, std::string& error) override {
    const char* client_extensions = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!hasExtension(client_extensions, "EGL_MESA_platform_surfaceless")) {
      error = "EGL has no EGL_MESA_platform_surfaceless (is Mesa's libegl-mesa0 installed?)";
      return false;
    }
    display_ = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (display_ == EGL_NO_DISPLAY) {
      error = eglFailure("eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA)");
      return false;
    }
    {
      std::lock_guard<std::mutex> lock(display_mutex);
      EGLint major = 0, minor = 0;
      if (!eglInitialize(display_, &major, &minor)) {
        error = eglFailure("eglInitialize", "is Mesa's EGL driver (libegl-mesa0) installed?");
        return false;
      }
      initialized_ = true;
      ++display_users;
    }
    const char* display_extensions = eglQueryString(display_, EGL_EXTENSIONS);
    if (!hasExtension(display_extensions, "EGL_KHR_surfaceless_context")) {
      error = "EGL display lacks EGL_KHR_surfaceless_context";
      return false;
    }
    if (!eglBindAPI(EGL_OPENGL_API)) {
      error = eglFailure("eglBindAPI(EGL_OPENGL_API)");
      return false;
    }

    EGLConfig config = EGL_NO_CONFIG_KHR;
    if (!hasExtension(display_extensions, "EGL_KHR_no_config_context")) {
      const EGLint config_attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      EGLint count = 0;
      if (!eglChooseConfig(display_, config_attributes, &config, 1, &count)) {
        error = eglFailure("eglChooseConfig");
        return false;
      }
      if (count < 1) {
        error = "eglChooseConfig found no config with EGL_OPENGL_BIT";
        return false;
      }
    }

    const EGLint context_attributes[] =
        {EGL_CONTEXT_MAJOR_VERSION,           4,       EGL_CONTEXT_MINOR_VERSION, 5, EGL_CONTEXT_OPENGL_PROFILE_MASK,
         EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, context_attributes);
    if (context_ == EGL_NO_CONTEXT) {
      error =
          eglFailure("eglCreateContext(OpenGL 4.5 core)", "the driver must offer OpenGL 4.5 core (Mesa llvmpipe does)");
      return false;
    }
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) {
      error = eglFailure("eglMakeCurrent(no surfaces)");
      return false;
    }
    return true;
  }

  void present(unsigned /*fbo*/, int /*width_px*/, int /*height_px*/) override {}
  bool showsFrames() const override { return false; }
  bool pollCloseRequested() override { return false; }
  const char* name() const override { return "headless EGL (surfaceless)"; }

 private:
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  bool initialized_ = false;
};

}  // namespace

std::unique_ptr<Platform> makeHeadlessPlatform() { return std::make_unique<HeadlessPlatform>(); }

}  // namespace tessera
