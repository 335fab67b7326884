// A frame of node levels through a two-level Embree BVH (Wald et al.,
// "Embree: A Kernel Framework for Efficient CPU Ray Tracing", SIGGRAPH
// 2014, sec. 5.3 instancing): one instance a selected level, translated by
// its node's origin minus the eye, over the levels' own BVHs; the tile's
// primary rays from the eye as MeshTracer's packets, shaded with the GL
// headlight. Cost: O(instances log instances) to build the top level each
// frame, O(pixels x (log instances + log triangles)) to trace.
#include "raytrace/node_tracer.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <vector>

#include "common/clock.h"
#include "raytrace/tile_trace.h"

namespace tessera {

struct NodeTracer::Impl {
  // What the shading needs of one instance.
  struct Instance {
    const TraceVertex* vertices = nullptr;
    const std::uint32_t* indices = nullptr;
    glm::vec3 eye{0.0f};  // the eye in the level's frame: -(origin - eye), as float
  };
  // Shades a hit of instance `inst` (the top level's geometry ID, the index
  // into the frame's instances).
  struct Shader {
    const Instance* instances;
    void prefetchIndices(unsigned inst, unsigned prim) const {
      __builtin_prefetch(&instances[inst].indices[3 * std::size_t{prim}]);
    }
    void prefetchVertices(unsigned inst, unsigned prim) const {
      const Instance& i = instances[inst];
      const std::uint32_t* corner = &i.indices[3 * std::size_t{prim}];
      for (int k = 0; k < 3; ++k) __builtin_prefetch(&i.vertices[corner[k]]);
    }
    void shade(unsigned inst, unsigned prim, float u, float v, std::uint8_t* out) const {
      const Instance& i = instances[inst];
      shadeHit(i.vertices, i.indices, prim, u, v, i.eye, out);
    }
  };

  std::shared_ptr<TraceDevice> device_;
  TilePass pass_;
  bool cull_back_faces_ = false;
  std::vector<Instance> instances_;

  // The frame's top level: one instance a level, geometry ID = its index.
  // Under the device's build lock (urgent: before waiting level builds).
  RTCScene buildTopLevel(const Camera& camera, std::span<const TracedLevel> levels, NodeTraceStats& stats,
                         std::string& error) {
    TraceDevice::Impl& d = device_->impl();
    BuildLock lock(d, true);
    stats.tlas_wait_ms = lock.waitedMs();
    const auto start = std::chrono::steady_clock::now();
    RTCScene scene = d.newScene();
    if (!scene) {
      error = d.takeError("rtcNewScene for the top level");
      return nullptr;
    }
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
    for (std::size_t i = 0; i < levels.size(); ++i) {
      const TracedLevel& level = levels[i];
      assert(level.scene && level.scene->impl().device == device_ && "a level scene of this tracer's device");
      const LevelScene::Impl& l = level.scene->impl();
      // Node origin minus eye in double; only the difference becomes float.
      const glm::vec3 offset(level.origin_m - camera.position);
      const float transform[12] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f, offset.x, offset.y, offset.z};
      RTCGeometry instance = rtcNewGeometry(d.device, RTC_GEOMETRY_TYPE_INSTANCE);
      rtcSetGeometryInstancedScene(instance, l.scene);
      rtcSetGeometryTransform(instance, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, transform);
      rtcCommitGeometry(instance);
      rtcAttachGeometryByID(scene, instance, static_cast<unsigned>(i));
      rtcReleaseGeometry(instance);
      instances_[i] = {l.vertices.data(), l.indices.data(), -offset};
      stats.triangles += l.stats.triangles;
    }
    rtcCommitScene(scene);
    stats.tlas_build_ms = msSince(start);
    if (rtcGetDeviceError(d.device) != RTC_ERROR_NONE || d.hasError()) {
      error = d.takeError("building the top level of " + std::to_string(levels.size()) + " instances");
      d.releaseScene(scene);
      return nullptr;
    }
    stats.tlas_bytes = static_cast<std::uint64_t>(std::max<std::int64_t>(0, lock.bytes()));
    return scene;
  }

  void releaseTopLevel(RTCScene scene) {
    BuildLock lock(device_->impl(), true);
    device_->impl().releaseScene(scene);
  }
};

NodeTracer::NodeTracer(std::shared_ptr<TraceDevice> device) : impl_(std::make_unique<Impl>()) {
  assert(device && device->ready() && "NodeTracer needs an initialized TraceDevice");
  impl_->device_ = std::move(device);
}

NodeTracer::~NodeTracer() = default;

bool NodeTracer::init(int width_px, int height_px, std::string& error) {
  Impl& s = *impl_;
  error = checkTileSize(width_px, height_px);
  if (!error.empty()) return false;
  s.pass_.init(width_px, height_px, s.device_->threads(), s.device_->packetWidth());
  return true;
}

void NodeTracer::setCullBackFaces(bool cull) { impl_->cull_back_faces_ = cull; }

bool NodeTracer::draw(const Camera& camera, const Frustum& frustum, std::span<const TracedLevel> levels,
                      NodeTraceStats& stats, std::string& error) {
  Impl& s = *impl_;
  assert(s.pass_.threads() > 0 && "NodeTracer::init() must succeed before draw()");
  assert(frustum.near_m > 0.0 && frustum.far_m > frustum.near_m && frustum.right > frustum.left &&
         frustum.top > frustum.bottom && "a frustum with a window and 0 < near < far");
  const auto start = std::chrono::steady_clock::now();
  stats = NodeTraceStats();
  RgbImage& image = s.pass_.image();
  stats.trace.rays = static_cast<std::uint64_t>(image.width) * static_cast<std::uint64_t>(image.height);
  if (levels.empty()) {
    s.pass_.fillBackground();
    stats.trace.frame_ms = msSince(start);
    return true;
  }
  if (s.instances_.size() < levels.size()) s.instances_.resize(levels.size());
  RTCScene scene = s.buildTopLevel(camera, levels, stats, error);
  if (!scene) {
    s.pass_.fillBackground();
    stats.trace.frame_ms = msSince(start);
    return false;
  }
  stats.instances = static_cast<std::uint32_t>(levels.size());
  const TraceFrame frame = traceFrameOf(camera, frustum, image.width, image.height, glm::vec3(0.0f));
  const Impl::Shader shader{s.instances_.data()};
  s.pass_.trace(scene, s.cull_back_faces_, frame, shader, stats.trace);
  s.releaseTopLevel(scene);
  stats.trace.frame_ms = msSince(start);
  return true;
}

const RgbImage& NodeTracer::image() const { return impl_->pass_.image(); }
int NodeTracer::width() const { return impl_->pass_.image().width; }
int NodeTracer::height() const { return impl_->pass_.image().height; }
int NodeTracer::threads() const { return impl_->pass_.threads(); }
int NodeTracer::packetWidth() const { return impl_->pass_.packetWidth(); }

}  // namespace tessera
