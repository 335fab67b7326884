// What the renderers in render/ share, so that the in-memory path
// (SceneRenderer) and the out-of-core path (NodeRenderer) shade alike by
// construction: the 20-byte vertex, the headlight program, the framebuffer
// object (RGBA8 + DEPTH_COMPONENT32F, reversed-Z) and its readback.
// Internal to tessera_render and the .cpp files that draw with it (the
// builder's coverage pass compiles its program here); public headers do not
// include it.
//
// All calls must come from the thread whose GL context is current.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <GL/gl.h>
#include <GL/glext.h>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/image.h"
#include "common/mesh.h"
#include "render/back_faces.h"

namespace tessera::gl {

// Sky behind the scene, linear RGB.
constexpr float kBackground[4] = {0.10f, 0.12f, 0.15f, 1.0f};
// Colour of vertices that carry none.
constexpr Rgba8 kDefaultColor{180, 180, 180, 255};

// 20 bytes per vertex: float offset from the node or chunk origin (metres), a
// normal in GL_INT_2_10_10_10_REV (signed normalized; 0 means "no normal",
// drawn unlit at full colour), RGBA8 normalized.
struct PackedVertex {
  float offset[3];
  std::uint32_t normal;
  std::uint8_t color[4];
};
static_assert(sizeof(PackedVertex) == 20);

std::uint32_t packNormal(const glm::vec3& n);

const char* errorName(GLenum code);

// Compiles and links a vertex + fragment program. On failure returns false,
// leaves `program` 0 and says which stage failed with the driver's log.
bool compileProgram(const char* vertex_source, const char* fragment_source, GLuint& program, std::string& error);
// The same for a compute program.
bool compileComputeProgram(const char* compute_source, GLuint& program, std::string& error);

// The headlight program: two-sided Lambert plus ambient, per vertex. Uniform
// locations are fixed: kMvpLocation (projection * view rotation *
// translate(origin - eye)) and kModelViewLocation (view rotation *
// translate(origin - eye)), both float matrices computed in double.
constexpr GLint kMvpLocation = 0;
constexpr GLint kModelViewLocation = 1;
bool createLitProgram(GLuint& program, std::string& error);
// Loads the two matrices of one node or chunk whose origin is `origin_m`
// (world, double) for `camera_position_m`; the large coordinates cancel in
// double before anything reaches float (invariant 7).
void setLitTransform(GLuint program, const glm::dmat4& projection, const glm::dmat4& view_rotation,
                     const glm::dvec3& origin_m, const glm::dvec3& camera_position_m);

// A vertex array with PackedVertex's three attributes on binding 0 (no
// buffer bound yet). The caller owns it (glDeleteVertexArrays).
GLuint createPackedVertexArray();

// How a renderer's passes treat back faces (back_faces.h): whether the main
// pass culls them, and for kAuto the schedule of probe frames and what they
// found.
class BackFacePolicy {
 public:
  // `tile_pixels` sets what counts as back faces found (kBackFaceVisibleShare
  // of them). Starts the probe schedule again.
  void set(BackFaces mode, std::uint64_t tile_pixels);
  bool cullsMainPass() const { return mode_ != BackFaces::kDraw; }
  // kAuto: every frame ends with a back pass.
  bool wantsBackPass() const { return mode_ == BackFaces::kAuto; }
  // Whether this frame's back pass covers the chunk or node numbered `id`:
  // all of them on the first frame and while back faces are drawn, else one
  // slice (id modulo kBackFaceProbeSlices is the frame's).
  bool passCovers(std::uint32_t id) const {
    return whole() || id % kBackFaceProbeSlices == frame_ % kBackFaceProbeSlices;
  }
  // Around the back pass's draws, after RenderTarget::bindForDrawing():
  // culls front faces instead (the depth test stays GL_GREATER, so only back
  // faces nearer than everything drawn before pass) and writes alpha 0 where
  // they do (every other pass writes 1). Their colour and depth are written
  // only while a recent probe found back faces; before that the pass just
  // counts, and the frame shows the culled image.
  void beginBackPass();
  void endBackPass();
  bool backPassDrawn() const { return pass_drawn_; }
  // This frame's figures, given the pixels the back pass marked; the next
  // call to wantsBackPass() is about the next frame.
  BackFaceFrame endFrame(std::uint64_t back_pixels);

 private:
  BackFaces mode_ = BackFaces::kDraw;
  std::uint64_t found_pixels_ = 0;  // more than this is "back faces found"
  std::uint64_t frame_ = 0;
  int calm_left_ = 0;  // frames the back pass is still drawn after the last probe that found back faces
  bool pass_drawn_ = false, pass_shows_ = false;
  std::array<std::uint64_t, kBackFaceProbeSlices> round_{};  // the last count of each slice since a whole pass

  bool whole() const { return frame_ == 0 || calm_left_ > 0; }
};

// Whether the current context is OpenGL 4.5 and a framebuffer of width_px x
// height_px is within the driver's limits; false with `error` saying which.
bool checkTargetSize(int width_px, int height_px, std::string& error);

// The offscreen framebuffer every renderer draws into.
class RenderTarget {
 public:
  RenderTarget() = default;
  ~RenderTarget() { release(); }
  RenderTarget(const RenderTarget&) = delete;
  RenderTarget& operator=(const RenderTarget&) = delete;

  // Checks for an OpenGL 4.5 context and the driver's size limits, then
  // creates the FBO. Returns false with `error` on failure.
  bool create(int width_px, int height_px, std::string& error);
  void release();
  // Binds the FBO for drawing with the renderers' fixed state (no blending,
  // back faces culled as backFaces() says, counter-clockwise front faces,
  // reversed-Z GL_GREATER with ZERO_TO_ONE clip depth) and clears colour to
  // kBackground and depth to 0 (the far plane).
  void beginFrame();
  // Binds the FBO and sets that state without clearing.
  void bindForDrawing();
  BackFacePolicy& backFaces() { return back_faces_; }
  const BackFacePolicy& backFaces() const { return back_faces_; }
  // A frame is open from beginFrame() to endFrame().
  bool frameOpen() const { return frame_open_; }
  // Ends an open frame (else does nothing): glFinish, then its back faces
  // (with a back pass, the pixels it marked are counted in a readback of the
  // colour buffer), kept for lastBackFaces().
  void endFrame();
  const BackFaceFrame& lastBackFaces() const { return last_back_faces_; }
  // glFinish, then the colour buffer, rows top to bottom.
  RgbImage readback();

  GLuint framebuffer() const { return framebuffer_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_ = 0, height_ = 0;
  GLuint framebuffer_ = 0, color_buffer_ = 0, depth_buffer_ = 0;
  std::vector<std::uint8_t> readback_rgba_;
  BackFacePolicy back_faces_;
  bool frame_open_ = false;
  BackFaceFrame last_back_faces_;
};

}  // namespace tessera::gl
