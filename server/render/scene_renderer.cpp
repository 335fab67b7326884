// Draw-everything renderer: per-chunk frustum culling of oriented boxes, then
// one indexed draw per visible chunk, front to back, relative to the eye
// (Cozzi and Ring, 3D Engine Design for Virtual Globes, 2011, ch. 5 "Vertex
// Transform Precision") with reversed-Z float depth (Reed, "Depth Precision
// Visualized", NVIDIA 2015). Cost: O(chunks) culling on the CPU, O(triangles
// drawn) on the GL.
#include "server/render/scene_renderer.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include <GL/gl.h>
#include <GL/glext.h>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat3x3.hpp>

#include "server/render/chunker.h"

namespace tessera {
namespace {

// Sky behind the scene, linear RGB.
constexpr float kBackground[4] = {0.10f, 0.12f, 0.15f, 1.0f};
// Colour of meshes that carry none.
constexpr Rgba8 kDefaultColor{180, 180, 180, 255};

// 20 bytes per vertex: float offset from the chunk origin, a normal in
// GL_INT_2_10_10_10_REV (signed normalized), RGBA8 normalized.
struct PackedVertex {
  float offset[3];
  std::uint32_t normal;
  std::uint8_t color[4];
};
static_assert(sizeof(PackedVertex) == 20);

std::uint32_t packNormal(const glm::vec3& n) {
  const auto component = [](float v) {
    const float clamped = std::isfinite(v) ? std::clamp(v, -1.0f, 1.0f) : 0.0f;
    const int q = static_cast<int>(std::lround(clamped * 511.0f));
    return static_cast<std::uint32_t>(q) & 0x3FFu;
  };
  return component(n.x) | (component(n.y) << 10) | (component(n.z) << 20);
}

// Locations fixed in the shaders (GL 4.3 explicit uniform locations).
constexpr GLint kMvpLocation = 0;
constexpr GLint kModelViewLocation = 1;

// A headlight: a point light at the eye, two-sided Lambert plus ambient,
// evaluated per vertex (Gouraud): on llvmpipe it saves 10-30% of a frame's
// CPU time against per-fragment lighting, as only one colour is interpolated.
// It depends only on camera-space positions, never on the viewport, so a tile
// shades exactly like the same pixels of the whole wall.
const char* const kVertexShader = R"(#version 450 core
layout(location = 0) in vec3 a_offset;   // metres from the chunk origin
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

const char* const kFragmentShader = R"(#version 450 core
in vec3 v_color;
layout(location = 0) out vec4 o_color;
void main() { o_color = vec4(v_color, 1.0); }
)";

bool compileShader(GLenum type, const char* source, GLuint& shader, std::string& error) {
  shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok == GL_TRUE) return true;
  GLint length = 0;
  glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
  std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
  glGetShaderInfoLog(shader, length, nullptr, log.data());
  error = std::string(type == GL_VERTEX_SHADER ? "vertex" : "fragment") +
          " shader does not compile: " + log.c_str();
  glDeleteShader(shader);
  shader = 0;
  return false;
}

const char* glErrorName(GLenum code) {
  switch (code) {
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    default: return "unknown GL error";
  }
}

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

struct SceneRenderer::Impl {
  // What draw() keeps of a chunk once its vertices are on the GPU.
  struct ChunkRecord {
    glm::dvec3 center{0.0};       // box centre, world metres (also the origin)
    glm::dvec3 half_extent{0.0};
    GLsizei index_count = 0;
    std::size_t first_index = 0;  // in the shared index buffer
    GLint base_vertex = 0;        // in the shared vertex buffer
  };
  struct Visible {
    double distance2_m2;
    std::uint32_t chunk;
  };

  int width_ = 0, height_ = 0;
  GLuint framebuffer_ = 0, color_buffer_ = 0, depth_buffer_ = 0;
  GLuint program_ = 0, vertex_array_ = 0, vertex_buffer_ = 0, index_buffer_ = 0;
  std::vector<ChunkRecord> chunks_;
  std::vector<Visible> visible_;             // reused by every draw()
  std::vector<std::uint8_t> readback_rgba_;  // reused by every readback()

  ~Impl() {
    releaseMesh();
    releaseTargets();
  }

  void releaseMesh() {
    if (vertex_buffer_ != 0) glDeleteBuffers(1, &vertex_buffer_);
    if (index_buffer_ != 0) glDeleteBuffers(1, &index_buffer_);
    vertex_buffer_ = index_buffer_ = 0;
    chunks_.clear();
  }

  void releaseTargets() {
    if (framebuffer_ != 0) glDeleteFramebuffers(1, &framebuffer_);
    if (color_buffer_ != 0) glDeleteRenderbuffers(1, &color_buffer_);
    if (depth_buffer_ != 0) glDeleteRenderbuffers(1, &depth_buffer_);
    if (vertex_array_ != 0) glDeleteVertexArrays(1, &vertex_array_);
    if (program_ != 0) glDeleteProgram(program_);
    framebuffer_ = color_buffer_ = depth_buffer_ = vertex_array_ = program_ = 0;
  }

  bool createProgram(std::string& error) {
    GLuint vs = 0, fs = 0;
    if (!compileShader(GL_VERTEX_SHADER, kVertexShader, vs, error)) return false;
    if (!compileShader(GL_FRAGMENT_SHADER, kFragmentShader, fs, error)) {
      glDeleteShader(vs);
      return false;
    }
    program_ = glCreateProgram();
    glAttachShader(program_, vs);
    glAttachShader(program_, fs);
    glLinkProgram(program_);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = GL_FALSE;
    glGetProgramiv(program_, GL_LINK_STATUS, &ok);
    if (ok == GL_TRUE) return true;
    GLint length = 0;
    glGetProgramiv(program_, GL_INFO_LOG_LENGTH, &length);
    std::string log(static_cast<std::size_t>(std::max(length, 1)), '\0');
    glGetProgramInfoLog(program_, length, nullptr, log.data());
    error = std::string("shader program does not link: ") + log.c_str();
    return false;
  }

  void bindVertexFormat() {
    glVertexArrayVertexBuffer(vertex_array_, 0, vertex_buffer_, 0, sizeof(PackedVertex));
    glVertexArrayElementBuffer(vertex_array_, index_buffer_);
  }
};

SceneRenderer::SceneRenderer() : impl_(std::make_unique<Impl>()) {}
SceneRenderer::~SceneRenderer() = default;

bool SceneRenderer::init(int width_px, int height_px, std::string& error) {
  Impl& s = *impl_;
  s.releaseTargets();
  if (width_px <= 0 || height_px <= 0) {
    error = "render size " + std::to_string(width_px) + "x" + std::to_string(height_px) +
            " is not positive";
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
  s.width_ = width_px;
  s.height_ = height_px;

  glCreateRenderbuffers(1, &s.color_buffer_);
  glNamedRenderbufferStorage(s.color_buffer_, GL_RGBA8, width_px, height_px);
  glCreateRenderbuffers(1, &s.depth_buffer_);
  glNamedRenderbufferStorage(s.depth_buffer_, GL_DEPTH_COMPONENT32F, width_px, height_px);
  glCreateFramebuffers(1, &s.framebuffer_);
  glNamedFramebufferRenderbuffer(s.framebuffer_, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                                 s.color_buffer_);
  glNamedFramebufferRenderbuffer(s.framebuffer_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER,
                                 s.depth_buffer_);
  glNamedFramebufferDrawBuffer(s.framebuffer_, GL_COLOR_ATTACHMENT0);
  glNamedFramebufferReadBuffer(s.framebuffer_, GL_COLOR_ATTACHMENT0);
  const GLenum status = glCheckNamedFramebufferStatus(s.framebuffer_, GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04X", status);
    error = std::string("framebuffer (RGBA8 + DEPTH_COMPONENT32F) is incomplete: status ") + code;
    return false;
  }
  if (!s.createProgram(error)) return false;

  glCreateVertexArrays(1, &s.vertex_array_);
  glEnableVertexArrayAttrib(s.vertex_array_, 0);
  glVertexArrayAttribFormat(s.vertex_array_, 0, 3, GL_FLOAT, GL_FALSE,
                            offsetof(PackedVertex, offset));
  glVertexArrayAttribBinding(s.vertex_array_, 0, 0);
  glEnableVertexArrayAttrib(s.vertex_array_, 1);
  glVertexArrayAttribFormat(s.vertex_array_, 1, 4, GL_INT_2_10_10_10_REV, GL_TRUE,
                            offsetof(PackedVertex, normal));
  glVertexArrayAttribBinding(s.vertex_array_, 1, 0);
  glEnableVertexArrayAttrib(s.vertex_array_, 2);
  glVertexArrayAttribFormat(s.vertex_array_, 2, 4, GL_UNSIGNED_BYTE, GL_TRUE,
                            offsetof(PackedVertex, color));
  glVertexArrayAttribBinding(s.vertex_array_, 2, 0);
  if (s.vertex_buffer_ != 0) s.bindVertexFormat();

  const GLenum gl_error = glGetError();
  if (gl_error != GL_NO_ERROR) {
    error = std::string("OpenGL error while creating the framebuffer and shaders: ") +
            glErrorName(gl_error);
    return false;
  }
  return true;
}

void SceneRenderer::setMesh(const Mesh& mesh, std::uint32_t max_chunk_triangles) {
  Impl& s = *impl_;
  s.releaseMesh();

  // Normals are needed per mesh vertex, across chunk borders; compute them on a
  // copy of positions and indices only when the mesh has none.
  std::vector<glm::vec3> computed_normals;
  if (!mesh.hasNormals()) {
    Mesh shape;
    shape.positions = mesh.positions;
    shape.indices = mesh.indices;
    computeVertexNormals(shape);
    computed_normals = std::move(shape.normals);
  }
  const std::vector<glm::vec3>& normals = mesh.hasNormals() ? mesh.normals : computed_normals;

  std::vector<MeshChunk> pieces = splitIntoChunks(mesh, max_chunk_triangles);
  std::size_t vertex_total = 0, index_total = 0;
  for (const MeshChunk& piece : pieces) {
    vertex_total += piece.offsets.size();
    index_total += piece.indices.size();
  }
  if (pieces.empty()) return;
  assert(vertex_total <= static_cast<std::size_t>(std::numeric_limits<GLint>::max()));

  glCreateBuffers(1, &s.vertex_buffer_);
  glNamedBufferStorage(s.vertex_buffer_, static_cast<GLsizeiptr>(vertex_total * sizeof(PackedVertex)),
                       nullptr, GL_DYNAMIC_STORAGE_BIT);
  glCreateBuffers(1, &s.index_buffer_);
  glNamedBufferStorage(s.index_buffer_,
                       static_cast<GLsizeiptr>(index_total * sizeof(std::uint32_t)), nullptr,
                       GL_DYNAMIC_STORAGE_BIT);
  const GLenum storage_error = glGetError();
  if (storage_error != GL_NO_ERROR) {
    s.releaseMesh();
    throw std::runtime_error("SceneRenderer::setMesh: glNamedBufferStorage of " +
                             std::to_string(vertex_total * sizeof(PackedVertex) +
                                            index_total * sizeof(std::uint32_t)) +
                             " bytes failed: " + glErrorName(storage_error));
  }

  // Upload chunk by chunk and free each as it goes, so the peak stays near
  // one copy of the mesh in chunk form.
  std::vector<PackedVertex> packed;
  std::size_t vertex_cursor = 0, index_cursor = 0;
  s.chunks_.reserve(pieces.size());
  for (MeshChunk& piece : pieces) {
    packed.resize(piece.offsets.size());
    for (std::size_t i = 0; i < piece.offsets.size(); ++i) {
      const std::uint32_t source = piece.source_vertices[i];
      PackedVertex& v = packed[i];
      std::memcpy(v.offset, &piece.offsets[i], sizeof v.offset);
      v.normal = packNormal(normals[source]);
      const Rgba8 c = mesh.hasColors() ? mesh.colors[source] : kDefaultColor;
      v.color[0] = c.r;
      v.color[1] = c.g;
      v.color[2] = c.b;
      v.color[3] = c.a;
    }
    glNamedBufferSubData(s.vertex_buffer_,
                         static_cast<GLintptr>(vertex_cursor * sizeof(PackedVertex)),
                         static_cast<GLsizeiptr>(packed.size() * sizeof(PackedVertex)),
                         packed.data());
    glNamedBufferSubData(s.index_buffer_,
                         static_cast<GLintptr>(index_cursor * sizeof(std::uint32_t)),
                         static_cast<GLsizeiptr>(piece.indices.size() * sizeof(std::uint32_t)),
                         piece.indices.data());
    Impl::ChunkRecord record;
    record.center = piece.origin;
    record.half_extent = piece.bounds.size() * 0.5;
    record.index_count = static_cast<GLsizei>(piece.indices.size());
    record.first_index = index_cursor;
    record.base_vertex = static_cast<GLint>(vertex_cursor);
    s.chunks_.push_back(record);
    vertex_cursor += piece.offsets.size();
    index_cursor += piece.indices.size();
    piece = MeshChunk();
  }
  if (s.vertex_array_ != 0) s.bindVertexFormat();
}

RenderStats SceneRenderer::draw(const Camera& camera, const Frustum& frustum) {
  Impl& s = *impl_;
  assert(s.framebuffer_ != 0 && "SceneRenderer::init() must succeed before draw()");
  RenderStats stats;
  stats.chunks_total = static_cast<std::uint32_t>(s.chunks_.size());

  // Culling in double precision, in camera space: each world box becomes an
  // oriented box whose axes are the rotated world axes.
  const auto cull_start = std::chrono::steady_clock::now();
  const glm::dmat4 view_rotation = viewRotation(camera);
  const glm::dmat3 rotation(view_rotation);
  const glm::dvec3 axes_cam[3] = {rotation[0], rotation[1], rotation[2]};
  const FrustumPlanes planes = frustumPlanes(frustum);
  s.visible_.clear();
  for (std::uint32_t i = 0; i < s.chunks_.size(); ++i) {
    const Impl::ChunkRecord& chunk = s.chunks_[i];
    const glm::dvec3 center_cam = rotation * (chunk.center - camera.position);
    if (boxMayBeVisible(planes, center_cam, axes_cam, chunk.half_extent)) {
      s.visible_.push_back({glm::dot(center_cam, center_cam), i});
    }
  }
  // Front to back so that hidden fragments fail the early depth test. The
  // order depends on the camera only, so equal-depth ties resolve the same way
  // in a tile and in the whole wall.
  std::sort(s.visible_.begin(), s.visible_.end(), [](const Impl::Visible& a, const Impl::Visible& b) {
    return a.distance2_m2 < b.distance2_m2 || (a.distance2_m2 == b.distance2_m2 && a.chunk < b.chunk);
  });
  stats.cull_ms = millisecondsSince(cull_start);

  const auto draw_start = std::chrono::steady_clock::now();
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, s.framebuffer_);
  glViewport(0, 0, s.width_, s.height_);
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);  // meshes may have inconsistent winding
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDepthMask(GL_TRUE);
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glClearNamedFramebufferfv(s.framebuffer_, GL_COLOR, 0, kBackground);
  const GLfloat far_depth = 0.0f;  // reversed-Z: 0 is the far plane
  glClearNamedFramebufferfv(s.framebuffer_, GL_DEPTH, 0, &far_depth);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_GREATER);
  glUseProgram(s.program_);
  glBindVertexArray(s.vertex_array_);
  const glm::dmat4 projection = projectionReversedZ(frustum);
  for (const Impl::Visible& v : s.visible_) {
    const Impl::ChunkRecord& chunk = s.chunks_[v.chunk];
    // Relative to the eye: the large world coordinates cancel here, in double,
    // and only the small (origin - eye) translation reaches float.
    const glm::dmat4 model_view =
        view_rotation * glm::translate(glm::dmat4(1.0), chunk.center - camera.position);
    const glm::mat4 mvp(projection * model_view);
    const glm::mat4 mv(model_view);
    glProgramUniformMatrix4fv(s.program_, kMvpLocation, 1, GL_FALSE, glm::value_ptr(mvp));
    glProgramUniformMatrix4fv(s.program_, kModelViewLocation, 1, GL_FALSE, glm::value_ptr(mv));
    glDrawElementsBaseVertex(GL_TRIANGLES, chunk.index_count, GL_UNSIGNED_INT,
                             reinterpret_cast<const void*>(chunk.first_index * sizeof(std::uint32_t)),
                             chunk.base_vertex);
    stats.triangles += static_cast<std::uint64_t>(chunk.index_count / 3);
    ++stats.chunks_drawn;
  }
  glBindVertexArray(0);
  glUseProgram(0);
  stats.draw_ms = millisecondsSince(draw_start);
  return stats;
}

void SceneRenderer::finish() { glFinish(); }

RgbImage SceneRenderer::readback() {
  Impl& s = *impl_;
  assert(s.framebuffer_ != 0 && "SceneRenderer::init() must succeed before readback()");
  glFinish();
  const std::size_t w = static_cast<std::size_t>(s.width_), h = static_cast<std::size_t>(s.height_);
  s.readback_rgba_.resize(w * h * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, s.framebuffer_);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  glReadPixels(0, 0, s.width_, s.height_, GL_RGBA, GL_UNSIGNED_BYTE, s.readback_rgba_.data());
  // GL rows run bottom to top; RgbImage rows top to bottom.
  RgbImage image(s.width_, s.height_);
  for (std::size_t y = 0; y < h; ++y) {
    const std::uint8_t* src = s.readback_rgba_.data() + (h - 1 - y) * w * 4;
    std::uint8_t* dst = image.row(static_cast<int>(y));
    for (std::size_t x = 0; x < w; ++x) {
      dst[3 * x + 0] = src[4 * x + 0];
      dst[3 * x + 1] = src[4 * x + 1];
      dst[3 * x + 2] = src[4 * x + 2];
    }
  }
  return image;
}

unsigned SceneRenderer::framebuffer() const { return impl_->framebuffer_; }
int SceneRenderer::width() const { return impl_->width_; }
int SceneRenderer::height() const { return impl_->height_; }

}  // namespace tessera
