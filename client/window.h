// The client's own small window layer: one window that shows an RGB image
// (the mosaic) scaled to fit, and reports the user's input. Implemented with
// GLFW and a GL 2.1 compatibility context (window_glfw.cpp), or absent when
// the build has no GLFW (window_absent.cpp: open() fails with a message).
//
// Threads: GLFW allows window calls only from the main thread; every member
// must be called from the thread that constructed the window.
#pragma once

#include <memory>
#include <string>

#include "common/image.h"

namespace tessera::client {

// What the user did since the previous poll(). Held keys are sampled at poll
// time; motion and scroll accumulate.
struct WindowInput {
  bool close_requested = false;                  // window closed or Esc pressed
  bool toggle_orbit = false;                     // O pressed (an odd number of times)
  bool refit = false;                            // R pressed: back to the view that fits the whole scene
  bool move_forward = false, move_back = false;  // W, S
  bool move_left = false, move_right = false;    // A, D
  bool move_down = false, move_up = false;       // Q, E
  bool fast = false;                             // Shift held
  double look_dx_px = 0.0, look_dy_px = 0.0;     // cursor motion with the left button held
  double scroll = 0.0;                           // wheel steps, positive away from the user
  bool resized = false;                          // the framebuffer changed size
};

class MosaicWindow {
 public:
  MosaicWindow();
  ~MosaicWindow();
  MosaicWindow(const MosaicWindow&) = delete;
  MosaicWindow& operator=(const MosaicWindow&) = delete;

  // Opens a window of about width_px x height_px screen pixels. Returns false
  // and sets `error` (e.g. no display, or built without GLFW).
  bool open(const std::string& title, int width_px, int height_px, std::string& error);
  // Processes window events, waiting up to `timeout_s` for one, and fills
  // `input` with what happened since the previous call (reset first).
  void poll(double timeout_s, WindowInput& input);
  // Draws `image` (rows top to bottom) as large as fits, centred, with its
  // aspect ratio kept, and presents it.
  void show(const RgbImage& image);
  void setTitle(const std::string& title);
  // The drawable size in pixels (0 x 0 before open() or when minimised).
  void framebufferSize(int& width_px, int& height_px) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera::client
