// Primary rays of a tile through Embree 3's BVH (Wald et al., "Embree: A
// Kernel Framework for Efficient CPU Ray Tracing", SIGGRAPH 2014): blocks of
// 16x16 pixels shared out over a pool, each traced as coherent packets of 4,
// 8 or 16 rays (rtcIntersect4/8/16 over 2x2, 4x2 or 4x4 pixels), then
// shaded with the GL headlight, Gouraud-interpolated at the hit's
// barycentrics (what GL's perspective-correct interpolation computes at the
// pixel centre). Cost: O(pixels x log triangles) a frame; the BVH build
// O(triangles log triangles) once a mesh.
#include "raytrace/mesh_tracer.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cstddef>
#include <vector>

#include "common/clock.h"
#include "common/crease_normals.h"
#include "raytrace/headlight.h"
#include "raytrace/tile_trace.h"
#include "raytrace/trace_device.h"

namespace tessera {

struct MeshTracer::Impl {
  // Shades a hit of the mesh (no instances).
  struct Shader {
    const TraceVertex* vertices;
    const std::uint32_t* indices;
    glm::vec3 eye;  // eye - mesh origin
    void prefetchIndices(unsigned, unsigned prim) const { __builtin_prefetch(&indices[3 * std::size_t{prim}]); }
    void prefetchVertices(unsigned, unsigned prim) const {
      const std::uint32_t* corner = &indices[3 * std::size_t{prim}];
      for (int k = 0; k < 3; ++k) __builtin_prefetch(&vertices[corner[k]]);
    }
    void shade(unsigned, unsigned prim, float u, float v, std::uint8_t* out) const {
      shadeHit(vertices, indices, prim, u, v, eye, out);
    }
  };

  MeshTracerOptions options_;
  std::unique_ptr<TraceDevice> device_;
  RTCScene scene_ = nullptr;
  TilePass pass_;
  bool cull_back_faces_ = false;

  glm::dvec3 origin_{0.0};  // world metres; the vertices are offsets from it
  std::vector<TraceVertex> vertices_;
  std::vector<std::uint32_t> indices_;
  TraceBuildStats build_;

  ~Impl() { releaseDevice(); }

  void releaseScene() {
    if (!scene_) return;
    BuildLock lock(device_->impl(), false);
    device_->impl().releaseScene(scene_);
    scene_ = nullptr;
  }

  void releaseDevice() {
    releaseScene();
    device_.reset();
  }
};

MeshTracer::MeshTracer(const MeshTracerOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->options_ = options;
}

MeshTracer::~MeshTracer() = default;
MeshTracer::MeshTracer(MeshTracer&&) noexcept = default;
MeshTracer& MeshTracer::operator=(MeshTracer&&) noexcept = default;

bool MeshTracer::init(int width_px, int height_px, std::string& error) {
  Impl& s = *impl_;
  s.releaseDevice();
  s.pass_ = TilePass();
  s.build_ = TraceBuildStats();
  error = checkTileSize(width_px, height_px);
  if (!error.empty()) return false;
  TraceDeviceOptions device_options;
  device_options.threads = s.options_.threads;
  device_options.packet_width = s.options_.packet_width;
  auto device = std::make_unique<TraceDevice>(device_options);
  if (!device->init(error)) return false;
  s.device_ = std::move(device);
  s.pass_.init(width_px, height_px, s.device_->threads(), s.device_->packetWidth());
  return true;
}

bool MeshTracer::setMesh(const Mesh& mesh, std::string& error) {
  Impl& s = *impl_;
  assert(s.device_ && "MeshTracer::init() must succeed before setMesh()");
  s.releaseScene();
  s.build_ = TraceBuildStats();

  // As SceneRenderer: a mesh without normals gets the crease rule's, on a copy.
  Mesh lit;
  if (!mesh.hasNormals()) {
    lit = mesh;
    applyCreaseNormals(lit);
  }
  const Mesh& m = mesh.hasNormals() ? mesh : lit;
  const std::size_t vertices = m.vertexCount(), triangles = m.triangleCount();
  const Box3 box = bounds(m);
  s.origin_ = box.empty() ? glm::dvec3(0.0) : box.center();
  s.vertices_.resize(vertices);
  for (std::size_t i = 0; i < vertices; ++i) {
    TraceVertex& v = s.vertices_[i];
    const glm::vec3 offset(m.positions[i] - s.origin_);
    v.position[0] = offset.x;
    v.position[1] = offset.y;
    v.position[2] = offset.z;
    for (int c = 0; c < 3; ++c) v.normal[c] = headlight::normalStep(m.normals[i][c]);
    v.color = m.hasColors() ? m.colors[i] : headlight::kDefaultColor;
  }
  s.indices_.assign(m.indices.begin(), m.indices.begin() + static_cast<std::ptrdiff_t>(3 * triangles));
  s.build_.vertices = vertices;
  s.build_.triangles = triangles;
  s.build_.mesh_bytes = s.vertices_.size() * sizeof(TraceVertex) + s.indices_.size() * sizeof(std::uint32_t);
  if (triangles == 0) return true;

  BuildLock lock(s.device_->impl(), false);
  const auto build_start = std::chrono::steady_clock::now();
  s.scene_ =
      buildTriangleScene(s.device_->impl(), s.vertices_.data(), vertices, s.indices_.data(), triangles, false, error);
  s.build_.build_ms = msSince(build_start);
  if (!s.scene_) return false;
  s.build_.bvh_bytes = static_cast<std::uint64_t>(std::max<std::int64_t>(0, lock.bytes()));
  s.build_.build_peak_bytes = static_cast<std::uint64_t>(std::max<std::int64_t>(0, lock.peakBytes()));
  return true;
}

void MeshTracer::setCullBackFaces(bool cull) { impl_->cull_back_faces_ = cull; }

TraceStats MeshTracer::draw(const Camera& camera, const Frustum& frustum) {
  Impl& s = *impl_;
  assert(s.device_ && "MeshTracer::init() must succeed before draw()");
  assert(frustum.near_m > 0.0 && frustum.far_m > frustum.near_m && frustum.right > frustum.left &&
         frustum.top > frustum.bottom && "a frustum with a window and 0 < near < far");
  const auto start = std::chrono::steady_clock::now();
  TraceStats stats;
  RgbImage& image = s.pass_.image();
  stats.rays = static_cast<std::uint64_t>(image.width) * static_cast<std::uint64_t>(image.height);
  if (!s.scene_) {
    s.pass_.fillBackground();
    stats.frame_ms = msSince(start);
    return stats;
  }
  const glm::vec3 eye(camera.position - s.origin_);
  const TraceFrame frame = traceFrameOf(camera, frustum, image.width, image.height, eye);
  const Impl::Shader shader{s.vertices_.data(), s.indices_.data(), eye};
  s.pass_.trace(s.scene_, s.cull_back_faces_, frame, shader, stats);
  stats.frame_ms = msSince(start);
  return stats;
}

const RgbImage& MeshTracer::image() const { return impl_->pass_.image(); }
const TraceBuildStats& MeshTracer::buildStats() const { return impl_->build_; }
int MeshTracer::width() const { return impl_->pass_.image().width; }
int MeshTracer::height() const { return impl_->pass_.image().height; }
int MeshTracer::threads() const { return impl_->pass_.threads(); }
int MeshTracer::packetWidth() const { return impl_->pass_.packetWidth(); }

}  // namespace tessera
