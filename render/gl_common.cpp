// The renderers' shared GL pieces: vertex packing, the headlight shader
// (per-vertex Lambert, Gouraud), the reversed-Z framebuffer (Reed, "Depth
// Precision Visualized", NVIDIA 2015) and its readback. Cost: none per frame
// beyond the clear and the readback's glFinish + glReadPixels.
#include "render/gl_common.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <optional>
#include <string_view>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

namespace tessera::gl {
namespace {

// A headlight: a point light at the eye, two-sided Lambert plus ambient,
// evaluated per vertex (Gouraud): on llvmpipe it saves 10-30% of a frame's
// CPU time against per-fragment lighting, as only one colour is interpolated.
// It depends only on camera-space positions, never on the viewport, so a tile
// shades exactly like the same pixels of the whole wall.
const char* const kLitVertexShader = R"(#version 450 core
layout(location = 0) in vec3 a_offset;   // metres from the node or chunk origin
layout(location = 1) in vec3 a_normal;   // world frame
layout(location = 2) in vec4 a_color;
layout(location = 0) uniform mat4 u_mvp;         // proj * view rotation * (origin - eye)
layout(location = 1) uniform mat4 u_model_view;  // view rotation * (origin - eye)
out vec3 v_color;
const float kAmbient = 0.25;
void main() {
  gl_Position = u_mvp * vec4(a_offset, 1.0);
  vec3 position_cam = (u_model_view * vec4(a_offset, 1.0)).xyz;
  vec3 normal_cam = mat3(u_model_view) * a_normal;
  float normal_len2 = dot(normal_cam, normal_cam);
  float eye_len2 = dot(position_cam, position_cam);
  float lambert = 1.0;
  if (normal_len2 > 0.0 && eye_len2 > 0.0) {
    lambert = abs(dot(normal_cam, -position_cam)) * inversesqrt(normal_len2 * eye_len2);
  }
  v_color = a_color.rgb * (kAmbient + (1.0 - kAmbient) * lambert);
}
)";

const char* const kLitFragmentShader = R"(#version 450 core
in vec3 v_color;
layout(location = 0) out vec4 o_color;
void main() { o_color = vec4(v_color, 1.0); }
)";

// The info log of a shader (glGetShaderiv, glGetShaderInfoLog) or a program
// (glGetProgramiv, glGetProgramInfoLog).
std::string infoLog(GLuint object, void (*get_parameter)(GLuint, GLenum, GLint*),
                    void (*get_log)(GLuint, GLsizei, GLsizei*, GLchar*)) {
  GLint length = 0;
  get_parameter(object, GL_INFO_LOG_LENGTH, &length);
  std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
  get_log(object, length, nullptr, log.data());
  return log.c_str();
}

bool compileShader(GLenum type, const char* source, GLuint& shader, std::string& error) {
  shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok == GL_TRUE) return true;
  error = std::string(type == GL_VERTEX_SHADER    ? "vertex"
                      : type == GL_COMPUTE_SHADER ? "compute"
                                                  : "fragment") +
          " shader does not compile: " + infoLog(shader, glGetShaderiv, glGetShaderInfoLog);
  glDeleteShader(shader);
  shader = 0;
  return false;
}

// Whether `program` linked; if not, deletes it, leaves it 0 and says why.
bool linked(GLuint& program, std::string& error) {
  GLint ok = GL_FALSE;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (ok == GL_TRUE) return true;
  error = "shader program does not link: " + infoLog(program, glGetProgramiv, glGetProgramInfoLog);
  glDeleteProgram(program);
  program = 0;
  return false;
}

}  // namespace

std::uint32_t packNormal(const glm::vec3& n) {
  const auto component = [](float v) {
    const float clamped = std::isfinite(v) ? std::clamp(v, -1.0f, 1.0f) : 0.0f;
    const int q = static_cast<int>(std::lround(clamped * 511.0f));
    return static_cast<std::uint32_t>(q) & 0x3FFu;
  };
  return component(n.x) | (component(n.y) << 10) | (component(n.z) << 20);
}

const char* errorName(GLenum code) {
  switch (code) {
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      return "GL_INVALID_FRAMEBUFFER_OPERATION";
    default:
      return "unknown GL error";
  }
}

bool compileProgram(const char* vertex_source, const char* fragment_source, GLuint& program, std::string& error) {
  program = 0;
  GLuint vs = 0, fs = 0;
  if (!compileShader(GL_VERTEX_SHADER, vertex_source, vs, error)) return false;
  if (!compileShader(GL_FRAGMENT_SHADER, fragment_source, fs, error)) {
    glDeleteShader(vs);
    return false;
  }
  program = glCreateProgram();
  glAttachShader(program, vs);
  glAttachShader(program, fs);
  glLinkProgram(program);
  glDeleteShader(vs);
  glDeleteShader(fs);
  return linked(program, error);
}

bool compileComputeProgram(const char* compute_source, GLuint& program, std::string& error) {
  program = 0;
  GLuint cs = 0;
  if (!compileShader(GL_COMPUTE_SHADER, compute_source, cs, error)) return false;
  program = glCreateProgram();
  glAttachShader(program, cs);
  glLinkProgram(program);
  glDeleteShader(cs);
  return linked(program, error);
}

bool createLitProgram(GLuint& program, std::string& error) {
  return compileProgram(kLitVertexShader, kLitFragmentShader, program, error);
}

void setLitTransform(GLuint program, const glm::dmat4& projection, const glm::dmat4& view_rotation,
                     const glm::dvec3& origin_m, const glm::dvec3& camera_position_m) {
  const glm::dmat4 model_view = view_rotation * glm::translate(glm::dmat4(1.0), origin_m - camera_position_m);
  const glm::mat4 mvp(projection * model_view);
  const glm::mat4 mv(model_view);
  glProgramUniformMatrix4fv(program, kMvpLocation, 1, GL_FALSE, glm::value_ptr(mvp));
  glProgramUniformMatrix4fv(program, kModelViewLocation, 1, GL_FALSE, glm::value_ptr(mv));
}

GLuint createPackedVertexArray() {
  GLuint vao = 0;
  glCreateVertexArrays(1, &vao);
  glEnableVertexArrayAttrib(vao, 0);
  glVertexArrayAttribFormat(vao, 0, 3, GL_FLOAT, GL_FALSE, offsetof(PackedVertex, offset));
  glVertexArrayAttribBinding(vao, 0, 0);
  glEnableVertexArrayAttrib(vao, 1);
  glVertexArrayAttribFormat(vao, 1, 4, GL_INT_2_10_10_10_REV, GL_TRUE, offsetof(PackedVertex, normal));
  glVertexArrayAttribBinding(vao, 1, 0);
  glEnableVertexArrayAttrib(vao, 2);
  glVertexArrayAttribFormat(vao, 2, 4, GL_UNSIGNED_BYTE, GL_TRUE, offsetof(PackedVertex, color));
  glVertexArrayAttribBinding(vao, 2, 0);
  return vao;
}

bool checkTargetSize(int width_px, int height_px, std::string& error) {
  if (width_px <= 0 || height_px <= 0) {
    error = "render size " + std::to_string(width_px) + "x" + std::to_string(height_px) + " is not positive";
    return false;
  }
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  if (major < 4 || (major == 4 && minor < 5)) {
    const GLubyte* version = glGetString(GL_VERSION);
    error = "needs a current OpenGL 4.5 core context; have " +
            std::string(version ? reinterpret_cast<const char*>(version) : "none");
    return false;
  }
  GLint max_renderbuffer = 0;
  GLint max_viewport[2] = {0, 0};
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_renderbuffer);
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport);
  const int limit = std::min({max_renderbuffer, max_viewport[0], max_viewport[1]});
  if (width_px > limit || height_px > limit) {
    error = "render size " + std::to_string(width_px) + "x" + std::to_string(height_px) +
            " exceeds the driver's limit of " + std::to_string(limit) + " pixels a side";
    return false;
  }
  return true;
}

bool RenderTarget::create(int width_px, int height_px, std::string& error) {
  release();
  if (!checkTargetSize(width_px, height_px, error)) return false;
  width_ = width_px;
  height_ = height_px;
  glCreateRenderbuffers(1, &color_buffer_);
  glNamedRenderbufferStorage(color_buffer_, GL_RGBA8, width_px, height_px);
  glCreateRenderbuffers(1, &depth_buffer_);
  glNamedRenderbufferStorage(depth_buffer_, GL_DEPTH_COMPONENT32F, width_px, height_px);
  glCreateFramebuffers(1, &framebuffer_);
  glNamedFramebufferRenderbuffer(framebuffer_, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, color_buffer_);
  glNamedFramebufferRenderbuffer(framebuffer_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_buffer_);
  glNamedFramebufferDrawBuffer(framebuffer_, GL_COLOR_ATTACHMENT0);
  glNamedFramebufferReadBuffer(framebuffer_, GL_COLOR_ATTACHMENT0);
  const GLenum status = glCheckNamedFramebufferStatus(framebuffer_, GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04X", status);
    error = std::string("framebuffer (RGBA8 + DEPTH_COMPONENT32F) is incomplete: status ") + code;
    return false;
  }
  return true;
}

void BackFacePolicy::set(BackFaces mode, std::uint64_t tile_pixels) {
  mode_ = mode;
  found_pixels_ = static_cast<std::uint64_t>(kBackFaceVisibleShare * static_cast<double>(tile_pixels));
  frame_ = 0;
  calm_left_ = 0;
  pass_drawn_ = false;
  round_.fill(0);
}

void BackFacePolicy::beginBackPass() {
  glEnable(GL_CULL_FACE);
  glCullFace(GL_FRONT);
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_ONE, GL_ZERO, GL_ZERO, GL_ZERO);  // the fragment's colour, alpha 0
  pass_shows_ = calm_left_ > 0;
  if (!pass_shows_) {  // a probe that only counts: the image stays the culled one
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_TRUE);
    glDepthMask(GL_FALSE);
  }
  pass_drawn_ = true;
}

void BackFacePolicy::endBackPass() {
  glDisable(GL_BLEND);
  glCullFace(GL_BACK);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDepthMask(GL_TRUE);
}

BackFaceFrame BackFacePolicy::endFrame(std::uint64_t back_pixels) {
  BackFaceFrame f;
  if (pass_drawn_) {
    f.back_pass = true;
    f.whole = whole();
    f.shown = pass_shows_;
    f.pixels = back_pixels;
    // A slice counts against the last round of slices: every part of the
    // geometry once, as a whole pass would have counted it.
    std::uint64_t round = back_pixels;
    if (f.whole) {
      round_.fill(0);
    } else {
      round_[frame_ % kBackFaceProbeSlices] = back_pixels;
      round = 0;
      for (std::uint64_t n : round_) round += n;
    }
    f.found = round > found_pixels_;
    if (f.found) {
      calm_left_ = kBackFaceCalmFrames;
    } else if (calm_left_ > 0) {
      --calm_left_;
    }
  }
  pass_drawn_ = false;
  ++frame_;
  return f;
}

void RenderTarget::endFrame() {
  if (!frame_open_) return;
  frame_open_ = false;
  glFinish();
  std::uint64_t marked = 0;
  if (back_faces_.backPassDrawn()) {
    readback_rgba_.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 4);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, readback_rgba_.data());
    for (std::size_t i = 3; i < readback_rgba_.size(); i += 4) marked += readback_rgba_[i] == 0;
  }
  last_back_faces_ = back_faces_.endFrame(marked);
}

void RenderTarget::release() {
  frame_open_ = false;
  if (framebuffer_ != 0) glDeleteFramebuffers(1, &framebuffer_);
  if (color_buffer_ != 0) glDeleteRenderbuffers(1, &color_buffer_);
  if (depth_buffer_ != 0) glDeleteRenderbuffers(1, &depth_buffer_);
  framebuffer_ = color_buffer_ = depth_buffer_ = 0;
}

void RenderTarget::bindForDrawing() {
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, framebuffer_);
  glViewport(0, 0, width_, height_);
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_BLEND);
  if (back_faces_.cullsMainPass()) {
    glEnable(GL_CULL_FACE);
  } else {
    glDisable(GL_CULL_FACE);
  }
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDepthMask(GL_TRUE);
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);
}

void RenderTarget::beginFrame() {
  bindForDrawing();
  frame_open_ = true;
  glClearNamedFramebufferfv(framebuffer_, GL_COLOR, 0, kBackground);
  const GLfloat far_depth = 0.0f;  // reversed-Z: 0 is the far plane
  glClearNamedFramebufferfv(framebuffer_, GL_DEPTH, 0, &far_depth);
}

RgbImage RenderTarget::readback() {
  glFinish();
  const std::size_t w = static_cast<std::size_t>(width_), h = static_cast<std::size_t>(height_);
  readback_rgba_.resize(w * h * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, framebuffer_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, readback_rgba_.data());
  // GL rows run bottom to top; RgbImage rows top to bottom.
  RgbImage image(width_, height_);
  for (std::size_t y = 0; y < h; ++y) {
    const std::uint8_t* src = readback_rgba_.data() + (h - 1 - y) * w * 4;
    std::uint8_t* dst = image.row(static_cast<int>(y));
    for (std::size_t x = 0; x < w; ++x) {
      dst[3 * x + 0] = src[4 * x + 0];
      dst[3 * x + 1] = src[4 * x + 1];
      dst[3 * x + 2] = src[4 * x + 2];
    }
  }
  return image;
}

}  // namespace tessera::gl
