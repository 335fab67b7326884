// Primary rays of a tile through Embree 3's BVH (Wald et al., "Embree: A
// Kernel Framework for Efficient CPU Ray Tracing", SIGGRAPH 2014): blocks of
// 16x16 pixels shared out over a pool, each traced as coherent packets of 4,
// 8 or 16 rays (rtcIntersect4/8/16 over 2x2, 4x2 or 4x4 pixels), then
// shaded with the GL headlight, Gouraud-interpolated at the hit's
// barycentrics (what GL's perspective-correct interpolation computes at the
// pixel centre). Cost: O(pixels x log triangles) a frame; the BVH build
// O(triangles log triangles) once a mesh.
#include "raytrace/mesh_tracer.h"

#include <sys/types.h>

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <thread>
#include <vector>

#include <embree3/rtcore.h>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "common/clock.h"
#include "common/crease_normals.h"
#include "raytrace/headlight.h"
#include "raytrace/thread_pool.h"

namespace tessera {
namespace {

constexpr int kBlockPx = 16;  // a task: kBlockPx x kBlockPx pixels
constexpr int kBlockPixels = kBlockPx * kBlockPx;

// Embree's packet types by width, and the footprint of a packet in pixels.
template <typename RayHitN, int kWidth, void (*kIntersect)(const int*, RTCScene, RTCIntersectContext*, RayHitN*)>
struct PacketOf {
  using RayHit = RayHitN;
  static constexpr int kWidthPx = kWidth;
  static void intersect(const int* valid, RTCScene scene, RTCIntersectContext* context, RayHit* rays) {
    kIntersect(valid, scene, context, rays);
  }
};
template <int N>
struct Packet;
template <>
struct Packet<4> : PacketOf<RTCRayHit4, 2, rtcIntersect4> {};
template <>
struct Packet<8> : PacketOf<RTCRayHit8, 4, rtcIntersect8> {};
template <>
struct Packet<16> : PacketOf<RTCRayHit16, 4, rtcIntersect16> {};

// A hit is on a back face when the ray runs along the geometric normal,
// which Embree points to the side from which the triangle is wound
// counter-clockwise (GL's front).
void cullBackFaces(const RTCFilterFunctionNArguments* args) {
  const unsigned n = args->N;
  for (unsigned i = 0; i < n; ++i) {
    if (args->valid[i] != -1) continue;
    const float facing = RTCHitN_Ng_x(args->hit, n, i) * RTCRayN_dir_x(args->ray, n, i) +
                         RTCHitN_Ng_y(args->hit, n, i) * RTCRayN_dir_y(args->ray, n, i) +
                         RTCHitN_Ng_z(args->hit, n, i) * RTCRayN_dir_z(args->ray, n, i);
    if (facing > 0.0f) args->valid[i] = 0;
  }
}

const char* embreeErrorName(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_UNKNOWN:
      return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION:
      return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED:
      return "RTC_ERROR_CANCELLED";
  }
  return "unknown Embree error";
}

}  // namespace

struct MeshTracer::Impl {
  // What a frame's rays share, computed in double once a draw().
  struct Frame {
    glm::vec3 origin{0.0f};               // eye - mesh origin, taken in double
    glm::dvec3 dir00{0.0};                // the ray through pixel (0, 0)'s centre, world frame, camera depth 1
    glm::dvec3 step_x{0.0}, step_y{0.0};  // to the next pixel right, and down
    float t_near = 0.0f, t_far = 0.0f;
  };
  // One thread's figures, on a cache line of its own.
  struct alignas(64) ThreadStats {
    std::uint64_t hits = 0, back_face_pixels = 0;
    double trace_ms = 0.0, shade_ms = 0.0;
  };
  struct alignas(64) Line {
    std::byte bytes[64];
  };

  MeshTracerOptions options_;
  int packet_width_ = 0;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::unique_ptr<ThreadPool> pool_;
  RgbImage image_;
  bool cull_back_faces_ = false;

  // Embree's memory (bytes now and the peak since the last reset), counted
  // by the device's memory monitor from whichever thread allocates.
  std::atomic<std::int64_t> embree_bytes_{0}, embree_peak_{0};
  std::mutex error_mutex_;
  std::string embree_error_;  // the device's last error message

  // The mesh as the rays and the shading read it: one vertex in one place,
  // so that shading a hit touches three vertices, not nine arrays.
  struct Vertex {
    float position[3];       // metres from origin_ (Embree's vertex buffer, 24-byte stride)
    std::int16_t normal[3];  // headlight::normalStep of each component
    Rgba8 color;
  };
  static_assert(sizeof(Vertex) == 24);
  glm::dvec3 origin_{0.0};  // world metres
  std::vector<Vertex> vertices_;
  std::vector<std::uint32_t> indices_;
  TraceBuildStats build_;

  std::vector<ThreadStats> thread_stats_;
  std::vector<std::vector<Line>> packets_;  // per thread: one block's packets
  std::uint8_t background_[3] = {0, 0, 0};

  ~Impl() { releaseDevice(); }

  void releaseScene() {
    if (scene_) rtcReleaseScene(scene_);
    scene_ = nullptr;
  }

  void releaseDevice() {
    releaseScene();
    if (device_) rtcReleaseDevice(device_);
    device_ = nullptr;
  }

  static bool onMemory(void* user, ssize_t bytes, bool /*post*/) {
    Impl& s = *static_cast<Impl*>(user);
    const std::int64_t now = s.embree_bytes_.fetch_add(bytes, std::memory_order_relaxed) + bytes;
    std::int64_t peak = s.embree_peak_.load(std::memory_order_relaxed);
    while (now > peak && !s.embree_peak_.compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
    }
    return true;
  }

  static void onError(void* user, RTCError code, const char* message) {
    Impl& s = *static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(s.error_mutex_);
    s.embree_error_ = std::string(embreeErrorName(code)) + ": " + (message ? message : "");
  }

  bool hasError() {
    std::lock_guard<std::mutex> lock(error_mutex_);
    return !embree_error_.empty();
  }

  std::string takeError(const char* what) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    std::string message =
        std::string(what) + ": " + (embree_error_.empty() ? "Embree failed without a message" : embree_error_);
    embree_error_.clear();
    return message;
  }

  Frame frameOf(const Camera& camera, const Frustum& f) const {
    Frame frame;
    frame.origin = glm::vec3(camera.position - origin_);
    const glm::dmat3 to_world = glm::mat3_cast(glm::normalize(camera.orientation));
    // On the plane at camera depth 1: the window of the frustum, divided
    // into pixels; a ray's t is then its camera-space depth.
    const double pixel_x = (f.right - f.left) / f.near_m / image_.width;
    const double pixel_y = (f.top - f.bottom) / f.near_m / image_.height;
    frame.dir00 = to_world * glm::dvec3(f.left / f.near_m + 0.5 * pixel_x, f.top / f.near_m - 0.5 * pixel_y, -1.0);
    frame.step_x = to_world[0] * pixel_x;
    frame.step_y = to_world[1] * -pixel_y;
    frame.t_near = static_cast<float>(f.near_m);
    frame.t_far = static_cast<float>(f.far_m);
    return frame;
  }

  // The colour of the hit on triangle `primitive` at barycentrics (u, v):
  // each corner lit as the vertex shader lights it, interpolated, stored as
  // the RGBA8 framebuffer stores it.
  void shade(std::uint32_t primitive, float u, float v, const glm::vec3& eye, std::uint8_t* out) const {
    const std::uint32_t* corner = &indices_[3 * static_cast<std::size_t>(primitive)];
    const float weight[3] = {1.0f - u - v, u, v};
    glm::vec3 color(0.0f);
    for (int k = 0; k < 3; ++k) {
      const Vertex& vertex = vertices_[corner[k]];
      const glm::vec3 position = glm::vec3(vertex.position[0], vertex.position[1], vertex.position[2]) - eye;
      const glm::vec3 normal(headlight::normalOfStep(vertex.normal[0]), headlight::normalOfStep(vertex.normal[1]),
                             headlight::normalOfStep(vertex.normal[2]));
      const Rgba8 c = vertex.color;
      const glm::vec3 lit = glm::vec3(c.r, c.g, c.b) * (1.0f / 255.0f) * headlight::litFactor(normal, position);
      color += weight[k] * lit;
    }
    out[0] = headlight::toUnorm8(color.x);
    out[1] = headlight::toUnorm8(color.y);
    out[2] = headlight::toUnorm8(color.z);
  }

  template <int N>
  void traceBlock(int block, int thread, const Frame& frame, RTCIntersectContext* context) {
    using P = Packet<N>;
    constexpr int kW = P::kWidthPx, kH = N / P::kWidthPx;
    static_assert(kBlockPx % kW == 0 && kBlockPx % kH == 0);
    static_assert(sizeof(typename P::RayHit) * (kBlockPixels / N) <= kBlockPixels * 80);
    const int blocks_x = (image_.width + kBlockPx - 1) / kBlockPx;
    const int x0 = (block % blocks_x) * kBlockPx, y0 = (block / blocks_x) * kBlockPx;
    const int x1 = std::min(x0 + kBlockPx, image_.width), y1 = std::min(y0 + kBlockPx, image_.height);
    auto* packets = reinterpret_cast<typename P::RayHit*>(packets_[thread].data());
    ThreadStats& stats = thread_stats_[thread];

    const auto trace_start = std::chrono::steady_clock::now();
    int count = 0;
    for (int py = y0; py < y1; py += kH) {
      for (int px = x0; px < x1; px += kW) {
        typename P::RayHit& rh = packets[count++];
        alignas(64) int valid[N];
        for (int lane = 0; lane < N; ++lane) {
          const int x = px + lane % kW, y = py + lane / kW;
          valid[lane] = x < x1 && y < y1 ? -1 : 0;
          const glm::vec3 dir(frame.dir00 + double(x) * frame.step_x + double(y) * frame.step_y);
          rh.ray.org_x[lane] = frame.origin.x;
          rh.ray.org_y[lane] = frame.origin.y;
          rh.ray.org_z[lane] = frame.origin.z;
          rh.ray.tnear[lane] = frame.t_near;
          rh.ray.dir_x[lane] = dir.x;
          rh.ray.dir_y[lane] = dir.y;
          rh.ray.dir_z[lane] = dir.z;
          rh.ray.time[lane] = 0.0f;
          rh.ray.tfar[lane] = frame.t_far;
          rh.ray.mask[lane] = ~0u;
          rh.ray.id[lane] = static_cast<unsigned>(lane);
          rh.ray.flags[lane] = 0;
          rh.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0][lane] = RTC_INVALID_GEOMETRY_ID;
        }
        P::intersect(valid, scene_, context, &rh);
      }
    }
    const auto shade_start = std::chrono::steady_clock::now();
    // The corners of the block's hits lie anywhere in the mesh: ask for all
    // their indices, then for all their vertices, before shading any, so
    // that the cache misses overlap instead of following one another.
    for (int p = 0; p < count; ++p) {
      for (int lane = 0; lane < N; ++lane) {
        if (packets[p].hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID) {
          __builtin_prefetch(&indices_[3 * static_cast<std::size_t>(packets[p].hit.primID[lane])]);
        }
      }
    }
    for (int p = 0; p < count; ++p) {
      for (int lane = 0; lane < N; ++lane) {
        if (packets[p].hit.geomID[lane] == RTC_INVALID_GEOMETRY_ID) continue;
        const std::uint32_t* corner = &indices_[3 * static_cast<std::size_t>(packets[p].hit.primID[lane])];
        for (int k = 0; k < 3; ++k) __builtin_prefetch(&vertices_[corner[k]]);
      }
    }
    count = 0;
    for (int py = y0; py < y1; py += kH) {
      for (int px = x0; px < x1; px += kW) {
        const typename P::RayHit& rh = packets[count++];
        for (int lane = 0; lane < N; ++lane) {
          const int x = px + lane % kW, y = py + lane / kW;
          if (x >= x1 || y >= y1) continue;
          std::uint8_t* out = image_.row(y) + 3 * x;
          if (rh.hit.geomID[lane] == RTC_INVALID_GEOMETRY_ID) {
            out[0] = background_[0];
            out[1] = background_[1];
            out[2] = background_[2];
            continue;
          }
          ++stats.hits;
          const float facing = rh.hit.Ng_x[lane] * rh.ray.dir_x[lane] + rh.hit.Ng_y[lane] * rh.ray.dir_y[lane] +
                               rh.hit.Ng_z[lane] * rh.ray.dir_z[lane];
          stats.back_face_pixels += facing > 0.0f;
          shade(rh.hit.primID[lane], rh.hit.u[lane], rh.hit.v[lane], frame.origin, out);
        }
      }
    }
    const auto shade_end = std::chrono::steady_clock::now();
    stats.trace_ms += std::chrono::duration<double, std::milli>(shade_start - trace_start).count();
    stats.shade_ms += std::chrono::duration<double, std::milli>(shade_end - shade_start).count();
  }

  template <int N>
  void traceFrame(const Frame& frame, RTCIntersectContext* context) {
    const int blocks = ((image_.width + kBlockPx - 1) / kBlockPx) * ((image_.height + kBlockPx - 1) / kBlockPx);
    pool_->run(blocks, [&](int block, int thread) { traceBlock<N>(block, thread, frame, context); });
  }

  void fillBackground() {
    for (std::size_t i = 0; i < image_.pixels.size(); i += 3) {
      image_.pixels[i] = background_[0];
      image_.pixels[i + 1] = background_[1];
      image_.pixels[i + 2] = background_[2];
    }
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
  s.pool_.reset();
  s.build_ = TraceBuildStats();
  constexpr int kMaxSidePx = 1 << 16;
  if (width_px <= 0 || height_px <= 0 || width_px > kMaxSidePx || height_px > kMaxSidePx) {
    error = "trace size " + std::to_string(width_px) + "x" + std::to_string(height_px) + " is not in 1.." +
            std::to_string(kMaxSidePx) + " pixels a side";
    return false;
  }
  if (s.options_.threads < 0 || s.options_.threads > 1024) {
    error = "tracer threads " + std::to_string(s.options_.threads) +
            " is not valid; valid 0 (one a hardware thread) to 1024";
    return false;
  }
  const int packet = s.options_.packet_width;
  if (packet != 0 && packet != 4 && packet != 8 && packet != 16) {
    error = "tracer packet width " + std::to_string(packet) + " is not valid; valid 0 (the widest native), 4, 8, 16";
    return false;
  }
  const int threads =
      s.options_.threads > 0 ? s.options_.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));

  const std::string config = "threads=" + std::to_string(threads);
  s.device_ = rtcNewDevice(config.c_str());
  if (!s.device_) {
    error = std::string("rtcNewDevice(\"") + config + "\") failed: " + embreeErrorName(rtcGetDeviceError(nullptr));
    return false;
  }
  rtcSetDeviceErrorFunction(s.device_, &Impl::onError, &s);
  rtcSetDeviceMemoryMonitorFunction(s.device_, &Impl::onMemory, &s);
  if (packet != 0) {
    s.packet_width_ = packet;
  } else if (rtcGetDeviceProperty(s.device_, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED)) {
    s.packet_width_ = 16;
  } else if (rtcGetDeviceProperty(s.device_, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED)) {
    s.packet_width_ = 8;
  } else {
    s.packet_width_ = 4;
  }

  s.pool_ = std::make_unique<ThreadPool>(threads);
  s.image_ = RgbImage(width_px, height_px);
  for (int c = 0; c < 3; ++c) s.background_[c] = headlight::toUnorm8(headlight::kBackground[c]);
  s.fillBackground();
  s.thread_stats_.assign(static_cast<std::size_t>(threads), Impl::ThreadStats());
  // One block's packets: 20 floats a ray (RTCRayHitN), kBlockPixels rays.
  s.packets_.assign(static_cast<std::size_t>(threads),
                    std::vector<Impl::Line>(kBlockPixels * 20 * sizeof(float) / sizeof(Impl::Line)));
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
  // Embree reads a vertex with a 16-byte load: the last one's normal and
  // colour are its padding.
  s.vertices_.resize(vertices);
  for (std::size_t i = 0; i < vertices; ++i) {
    Impl::Vertex& v = s.vertices_[i];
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
  s.build_.mesh_bytes = s.vertices_.size() * sizeof(Impl::Vertex) + s.indices_.size() * sizeof(std::uint32_t);
  if (triangles == 0) return true;

  const std::int64_t before = s.embree_bytes_.load();
  s.embree_peak_.store(before);
  s.scene_ = rtcNewScene(s.device_);
  rtcSetSceneFlags(s.scene_, RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
  rtcSetSceneBuildQuality(s.scene_, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geometry = rtcNewGeometry(s.device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, s.vertices_.data(), 0,
                             sizeof(Impl::Vertex), vertices);
  rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, s.indices_.data(), 0,
                             3 * sizeof(std::uint32_t), triangles);
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(s.scene_, geometry);
  rtcReleaseGeometry(geometry);
  const auto build_start = std::chrono::steady_clock::now();
  rtcCommitScene(s.scene_);
  s.build_.build_ms = msSince(build_start);
  if (rtcGetDeviceError(s.device_) != RTC_ERROR_NONE || s.hasError()) {
    error = s.takeError(("building the BVH of " + std::to_string(triangles) + " triangles").c_str());
    s.releaseScene();
    return false;
  }
  s.build_.bvh_bytes = static_cast<std::uint64_t>(std::max<std::int64_t>(0, s.embree_bytes_.load() - before));
  s.build_.build_peak_bytes = static_cast<std::uint64_t>(std::max<std::int64_t>(0, s.embree_peak_.load() - before));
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
  stats.rays = static_cast<std::uint64_t>(s.image_.width) * static_cast<std::uint64_t>(s.image_.height);
  if (!s.scene_) {
    s.fillBackground();
    stats.frame_ms = msSince(start);
    return stats;
  }
  for (Impl::ThreadStats& t : s.thread_stats_) t = Impl::ThreadStats();
  const Impl::Frame frame = s.frameOf(camera, frustum);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  context.filter = s.cull_back_faces_ ? &cullBackFaces : nullptr;
  switch (s.packet_width_) {
    case 4:
      s.traceFrame<4>(frame, &context);
      break;
    case 8:
      s.traceFrame<8>(frame, &context);
      break;
    default:
      s.traceFrame<16>(frame, &context);
      break;
  }
  for (const Impl::ThreadStats& t : s.thread_stats_) {
    stats.hits += t.hits;
    stats.back_face_pixels += t.back_face_pixels;
    stats.trace_ms += t.trace_ms;
    stats.shade_ms += t.shade_ms;
  }
  stats.frame_ms = msSince(start);
  return stats;
}

const RgbImage& MeshTracer::image() const { return impl_->image_; }
const TraceBuildStats& MeshTracer::buildStats() const { return impl_->build_; }
int MeshTracer::width() const { return impl_->image_.width; }
int MeshTracer::height() const { return impl_->image_.height; }
int MeshTracer::threads() const { return impl_->pool_ ? impl_->pool_->threads() : 0; }
int MeshTracer::packetWidth() const { return impl_->packet_width_; }

}  // namespace tessera
