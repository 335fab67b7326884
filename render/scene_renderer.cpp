// Draw-everything renderer: per-chunk frustum culling of oriented boxes, then
// one indexed draw per visible chunk, front to back, relative to the eye
// (Cozzi and Ring, 3D Engine Design for Virtual Globes, 2011, ch. 5 "Vertex
// Transform Precision") with reversed-Z float depth (Reed, "Depth Precision
// Visualized", NVIDIA 2015). Cost: O(chunks) culling on the CPU, O(triangles
// drawn) on the GL.
#include "render/scene_renderer.h"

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

#include "common/clock.h"
#include "common/crease_normals.h"
#include "render/chunker.h"
#include "render/gl_common.h"

namespace tessera {
namespace {

using gl::PackedVertex;

}  // namespace

struct SceneRenderer::Impl {
  // What draw() keeps of a chunk once its vertices are on the GPU.
  struct ChunkRecord {
    glm::dvec3 center{0.0};  // box centre, world metres (also the origin)
    glm::dvec3 half_extent{0.0};
    GLsizei index_count = 0;
    std::size_t first_index = 0;  // in the shared index buffer
    GLint base_vertex = 0;        // in the shared vertex buffer
  };
  struct Visible {
    double distance2_m2;
    std::uint32_t chunk;
  };

  gl::RenderTarget target_;
  GLuint program_ = 0, vertex_array_ = 0, vertex_buffer_ = 0, index_buffer_ = 0;
  std::vector<ChunkRecord> chunks_;
  std::vector<Visible> visible_;  // reused by every draw()

  // The visible chunks (a back pass: those it covers), with the state
  // already set.
  void drawVisible(const Camera& camera, const Frustum& frustum, RenderStats* stats,
                   const gl::BackFacePolicy* back_pass = nullptr) {
    glUseProgram(program_);
    glBindVertexArray(vertex_array_);
    const glm::dmat4 projection = projectionReversedZ(frustum);
    const glm::dmat4 view_rotation = viewRotation(camera);
    for (const Visible& v : visible_) {
      if (back_pass && !back_pass->passCovers(v.chunk)) continue;
      const ChunkRecord& chunk = chunks_[v.chunk];
      // Relative to the eye: the large world coordinates cancel in double, and
      // only the small (origin - eye) translation reaches float.
      gl::setLitTransform(program_, projection, view_rotation, chunk.center, camera.position);
      glDrawElementsBaseVertex(GL_TRIANGLES, chunk.index_count, GL_UNSIGNED_INT,
                               reinterpret_cast<const void*>(chunk.first_index * sizeof(std::uint32_t)),
                               chunk.base_vertex);
      if (stats) {
        stats->triangles += static_cast<std::uint64_t>(chunk.index_count / 3);
        ++stats->chunks_drawn;
      }
    }
    glBindVertexArray(0);
    glUseProgram(0);
  }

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
    target_.release();
    if (vertex_array_ != 0) glDeleteVertexArrays(1, &vertex_array_);
    if (program_ != 0) glDeleteProgram(program_);
    vertex_array_ = program_ = 0;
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
  if (!s.target_.create(width_px, height_px, error)) return false;
  if (!gl::createLitProgram(s.program_, error)) return false;
  s.vertex_array_ = gl::createPackedVertexArray();
  if (s.vertex_buffer_ != 0) s.bindVertexFormat();

  const GLenum gl_error = glGetError();
  if (gl_error != GL_NO_ERROR) {
    error = std::string("OpenGL error while creating the framebuffer and shaders: ") + gl::errorName(gl_error);
    return false;
  }
  return true;
}

void SceneRenderer::setMesh(const Mesh& mesh, std::uint32_t max_chunk_triangles) {
  Impl& s = *impl_;
  s.releaseMesh();

  // A mesh without normals gets the crease rule's, as loadScene gives them,
  // on a copy (the rule splits vertices along creases).
  Mesh lit;
  if (!mesh.hasNormals()) {
    lit = mesh;
    applyCreaseNormals(lit);
  }
  const Mesh& drawn = mesh.hasNormals() ? mesh : lit;

  std::vector<MeshChunk> pieces = splitIntoChunks(drawn, max_chunk_triangles);
  std::size_t vertex_total = 0, index_total = 0;
  for (const MeshChunk& piece : pieces) {
    vertex_total += piece.offsets.size();
    index_total += piece.indices.size();
  }
  if (pieces.empty()) return;
  assert(vertex_total <= static_cast<std::size_t>(std::numeric_limits<GLint>::max()));

  glCreateBuffers(1, &s.vertex_buffer_);
  glNamedBufferStorage(s.vertex_buffer_, static_cast<GLsizeiptr>(vertex_total * sizeof(PackedVertex)), nullptr,
                       GL_DYNAMIC_STORAGE_BIT);
  glCreateBuffers(1, &s.index_buffer_);
  glNamedBufferStorage(s.index_buffer_, static_cast<GLsizeiptr>(index_total * sizeof(std::uint32_t)), nullptr,
                       GL_DYNAMIC_STORAGE_BIT);
  const GLenum storage_error = glGetError();
  if (storage_error != GL_NO_ERROR) {
    s.releaseMesh();
    throw std::runtime_error("SceneRenderer::setMesh: glNamedBufferStorage of " +
                             std::to_string(vertex_total * sizeof(PackedVertex) + index_total * sizeof(std::uint32_t)) +
                             " bytes failed: " + gl::errorName(storage_error));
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
      v.normal = gl::packNormal(drawn.normals[source]);
      const Rgba8 c = drawn.hasColors() ? drawn.colors[source] : gl::kDefaultColor;
      v.color[0] = c.r;
      v.color[1] = c.g;
      v.color[2] = c.b;
      v.color[3] = c.a;
    }
    glNamedBufferSubData(s.vertex_buffer_, static_cast<GLintptr>(vertex_cursor * sizeof(PackedVertex)),
                         static_cast<GLsizeiptr>(packed.size() * sizeof(PackedVertex)), packed.data());
    glNamedBufferSubData(s.index_buffer_, static_cast<GLintptr>(index_cursor * sizeof(std::uint32_t)),
                         static_cast<GLsizeiptr>(piece.indices.size() * sizeof(std::uint32_t)), piece.indices.data());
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
  assert(s.target_.framebuffer() != 0 && "SceneRenderer::init() must succeed before draw()");
  RenderStats stats;
  stats.chunks_total = static_cast<std::uint32_t>(s.chunks_.size());

  // Culling in double precision, in camera space: each world box becomes an
  // oriented box whose axes are the rotated world axes.
  const auto cull_start = std::chrono::steady_clock::now();
  const BoxPlaneCuller culler(camera, frustum);
  s.visible_.clear();
  for (std::uint32_t i = 0; i < s.chunks_.size(); ++i) {
    const Impl::ChunkRecord& chunk = s.chunks_[i];
    const glm::dvec3 center_cam = culler.toCamera(chunk.center);
    if (culler.mayBeVisible(center_cam, chunk.half_extent)) {
      s.visible_.push_back({glm::dot(center_cam, center_cam), i});
    }
  }
  // Front to back so that hidden fragments fail the early depth test. The
  // order depends on the camera only, so equal-depth ties resolve the same way
  // in a tile and in the whole wall.
  std::sort(s.visible_.begin(), s.visible_.end(), [](const Impl::Visible& a, const Impl::Visible& b) {
    return a.distance2_m2 < b.distance2_m2 || (a.distance2_m2 == b.distance2_m2 && a.chunk < b.chunk);
  });
  stats.cull_ms = msSince(cull_start);

  const auto draw_start = std::chrono::steady_clock::now();
  s.target_.endFrame();  // a frame nobody finished
  s.target_.beginFrame();
  s.drawVisible(camera, frustum, &stats);
  if (s.target_.backFaces().wantsBackPass()) {
    s.target_.backFaces().beginBackPass();
    s.drawVisible(camera, frustum, nullptr, &s.target_.backFaces());
    s.target_.backFaces().endBackPass();
  }
  stats.draw_ms = msSince(draw_start);
  return stats;
}

void SceneRenderer::setBackFaces(BackFaces mode) {
  Impl& s = *impl_;
  s.target_.backFaces().set(mode, static_cast<std::uint64_t>(s.target_.width()) * s.target_.height());
}

void SceneRenderer::finish() { impl_->target_.endFrame(); }

BackFaceFrame SceneRenderer::backFaces() const { return impl_->target_.lastBackFaces(); }

RgbImage SceneRenderer::readback() {
  Impl& s = *impl_;
  assert(s.target_.framebuffer() != 0 && "SceneRenderer::init() must succeed before readback()");
  s.target_.endFrame();
  return s.target_.readback();
}

unsigned SceneRenderer::framebuffer() const { return impl_->target_.framebuffer(); }
int SceneRenderer::width() const { return impl_->target_.width(); }
int SceneRenderer::height() const { return impl_->target_.height(); }

}  // namespace tessera
