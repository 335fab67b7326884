// What the ray-traced tile renderers (MeshTracer, NodeTracer) share, inside
// tessera_raytrace only (it includes Embree): the device's Embree side with
// its build lock, the vertex the rays and the shading read, the shading of a
// hit with the GL headlight, the primary rays of a tile's off-axis frustum,
// and the pass that traces them as packets over a pool and writes the image.
//
// Frames: a tracer's rays start at Frame::origin in a frame whose axes are
// the world's; MeshTracer's is its mesh's origin (the ray origin is the eye
// minus it), NodeTracer's is the eye itself (the ray origin is 0 and every
// instance is moved by its node's origin minus the eye). Either way the
// shading sees vertex positions minus the eye in world axes, which the
// headlight's lengths and dot products do not tell from camera space.
#pragma once

#include <sys/types.h>

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <embree3/rtcore.h>
#include <glm/vec3.hpp>

#include "common/camera.h"
#include "common/image.h"
#include "common/mesh.h"
#include "raytrace/headlight.h"
#include "raytrace/level_scene.h"
#include "raytrace/mesh_tracer.h"
#include "raytrace/thread_pool.h"
#include "raytrace/trace_device.h"

namespace tessera {

// ---- the device -------------------------------------------------------------

const char* embreeErrorName(RTCError code);

struct TraceDevice::Impl {
  TraceDeviceOptions options;
  RTCDevice device = nullptr;
  int threads = 0, packet_width = 0;
  // Embree's memory, counted by the monitor from whichever thread allocates.
  std::atomic<std::int64_t> bytes{0}, peak{0}, window_peak{0};
  std::atomic<int> live_scenes{0};  // scenes made by newScene() and not yet released by releaseScene()

  std::mutex error_mutex;
  std::string error;  // the device's last error message

  // The build lock (trace_device.h): held by one measured operation at a
  // time; urgent requests (top-level builds) go before waiting ones.
  std::mutex lock_mutex;
  std::condition_variable lock_free;
  bool held = false;
  int urgent_waiting = 0;

  ~Impl();
  void lock(bool urgent);
  void unlock();

  // Under the lock: a new scene, or the release of one (counted in
  // live_scenes for ~TraceDevice's check).
  RTCScene newScene();
  void releaseScene(RTCScene scene);

  bool hasError();
  // "what: <Embree's message>", and clears it.
  std::string takeError(const std::string& what);
};

// Holds the device's build lock for one measured operation and says what
// Embree's memory did meanwhile.
class BuildLock {
 public:
  BuildLock(TraceDevice::Impl& device, bool urgent);
  ~BuildLock();
  BuildLock(const BuildLock&) = delete;
  BuildLock& operator=(const BuildLock&) = delete;

  // Bytes the monitor counted since the lock was taken (negative: freed),
  // and the most it held above the count at that time.
  std::int64_t bytes() const;
  std::int64_t peakBytes() const;
  double waitedMs() const { return waited_ms_; }

 private:
  TraceDevice::Impl& device_;
  std::int64_t start_bytes_ = 0;
  double waited_ms_ = 0.0;
};

// ---- geometry and shading ---------------------------------------------------

// One vertex as the rays and the shading read it, in one place, so that
// shading a hit touches three vertices, not nine arrays. Its position is
// Embree's vertex buffer (24-byte stride; Embree reads the last one with a
// 16-byte load, which the normal and colour pad).
struct TraceVertex {
  float position[3];       // metres from the geometry's origin
  std::int16_t normal[3];  // headlight::normalStep of each component (0, 0, 0: none, lit at full colour)
  Rgba8 color;
};
static_assert(sizeof(TraceVertex) == 24);

// The colour of the hit on triangle `primitive` at barycentrics (u, v):
// each corner lit as the vertex shader lights it, interpolated (what GL's
// perspective-correct interpolation computes at the pixel centre), stored
// as the RGBA8 framebuffer stores it. `eye` in the vertices' frame.
inline void shadeHit(const TraceVertex* vertices, const std::uint32_t* indices, std::uint32_t primitive, float u,
                     float v, const glm::vec3& eye, std::uint8_t* out) {
  const std::uint32_t* corner = &indices[3 * static_cast<std::size_t>(primitive)];
  const float weight[3] = {1.0f - u - v, u, v};
  glm::vec3 color(0.0f);
  for (int k = 0; k < 3; ++k) {
    const TraceVertex& vertex = vertices[corner[k]];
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

// A triangle mesh of TraceVertex on `device` as a scene of its own (one
// geometry, ID 0), committed. The arrays are shared, not copied: they must
// outlive the scene. With `compact`, Embree's compact BVH (leaves that
// index the shared vertices rather than copy them: less memory, slower
// rays). Call under the device's build lock; returns null with `error` when
// Embree refuses (out of memory).
RTCScene buildTriangleScene(TraceDevice::Impl& device, const TraceVertex* vertices, std::size_t vertex_count,
                            const std::uint32_t* indices, std::size_t triangle_count, bool compact, std::string& error);

// A LevelScene's Embree scene and the arrays it shares with the shading.
struct LevelScene::Impl {
  std::shared_ptr<TraceDevice> device;
  RTCScene scene = nullptr;
  std::vector<TraceVertex> vertices;  // metres from the node's origin
  std::vector<std::uint32_t> indices;
  LevelSceneStats stats;
};

// A filter that drops hits on back faces (render/back_faces.h's kCull): a
// hit is on a back face when the ray runs along the geometric normal, which
// Embree points to the side from which the triangle is wound counter-
// clockwise (GL's front). A culled face lets the ray go on, as
// GL_CULL_FACE does. It records the nearest back face each ray passed, in
// the CullContext the ray was traced with: a pixel whose nearest back face
// lies nearer than its hit (or that hit nothing else) has a back face as
// its nearest surface, the pixels a trace with both sides drawn counts.
// (Every triangle a ray meets nearer than its final hit is tested, so the
// record is exact.)
void cullBackFaces(const RTCFilterFunctionNArguments* args);

// The intersect context of a packet under cullBackFaces: Embree's context
// first, then where the filter writes the nearest culled back face's t of
// each lane (ray.id), +infinity where there is none.
struct CullContext {
  RTCIntersectContext context;
  float* nearest_back = nullptr;
};

// ---- a tile's rays ------------------------------------------------------------

// What a frame's rays share, computed in double once a draw().
struct TraceFrame {
  glm::vec3 origin{0.0f};               // where every ray starts, in the tracer's frame
  glm::dvec3 dir00{0.0};                // the ray through pixel (0, 0)'s centre, world axes, camera depth 1
  glm::dvec3 step_x{0.0}, step_y{0.0};  // to the next pixel right, and down
  float t_near = 0.0f, t_far = 0.0f;
};

// The rays of a width x height tile of `frustum` (camera space of
// `camera`): one through each pixel centre of the frustum's window; a ray's
// t is its camera-space depth, so [near, far] clips as GL's planes do.
TraceFrame traceFrameOf(const Camera& camera, const Frustum& frustum, int width_px, int height_px,
                        const glm::vec3& origin);

// "" when a tile of width x height pixels can be traced, else why not.
std::string checkTileSize(int width_px, int height_px);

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

// The image of a tile and the pool that traces it: blocks of kBlockPx x
// kBlockPx pixels shared out over the pool, each traced as coherent packets
// (all of a block's rays first, then all of its shading), the background
// where a ray hits nothing. What a hit looks like is the Shader's:
//
//   void prefetchIndices(unsigned inst, unsigned prim) const;  // first pass over a block's hits
//   void prefetchVertices(unsigned inst, unsigned prim) const; // second pass
//   void shade(unsigned inst, unsigned prim, float u, float v, std::uint8_t* rgb) const;
//
// with `inst` the hit's instance (hit.instID[0]; RTC_INVALID_GEOMETRY_ID in
// a scene without instances). The Shader is called from every thread of the
// pool at once.
class TilePass {
 public:
  static constexpr int kBlockPx = 16;
  static constexpr int kBlockPixels = kBlockPx * kBlockPx;

  // Allocates the image (background) and the pool's scratch; the size must
  // pass checkTileSize(). draw() allocates nothing after this.
  void init(int width_px, int height_px, int threads, int packet_width);

  RgbImage& image() { return image_; }
  const RgbImage& image() const { return image_; }
  int threads() const { return pool_ ? pool_->threads() : 0; }
  int packetWidth() const { return packet_width_; }

  void fillBackground();

  // Traces `scene` for `frame` into image(): every pixel, rays and hits and
  // the thread-summed trace and shade ms counted into `stats`.
  template <typename Shader>
  void trace(RTCScene scene, bool cull_back_faces, const TraceFrame& frame, const Shader& shader, TraceStats& stats) {
    for (ThreadStats& t : thread_stats_) t = ThreadStats();
    CullContext context;
    rtcInitIntersectContext(&context.context);
    context.context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    context.context.filter = cull_back_faces ? &cullBackFaces : nullptr;
    const int blocks = ((image_.width + kBlockPx - 1) / kBlockPx) * ((image_.height + kBlockPx - 1) / kBlockPx);
    switch (packet_width_) {
      case 4:
        pool_->run(blocks, [&](int b, int t) { traceBlock<4>(b, t, scene, &context, frame, shader); });
        break;
      case 8:
        pool_->run(blocks, [&](int b, int t) { traceBlock<8>(b, t, scene, &context, frame, shader); });
        break;
      default:
        pool_->run(blocks, [&](int b, int t) { traceBlock<16>(b, t, scene, &context, frame, shader); });
        break;
    }
    for (const ThreadStats& t : thread_stats_) {
      stats.hits += t.hits;
      stats.back_face_pixels += t.back_face_pixels;
      stats.trace_ms += t.trace_ms;
      stats.shade_ms += t.shade_ms;
    }
  }

 private:
  // One thread's figures, on a cache line of its own.
  struct alignas(64) ThreadStats {
    std::uint64_t hits = 0, back_face_pixels = 0;
    double trace_ms = 0.0, shade_ms = 0.0;
  };
  struct alignas(64) Line {
    std::byte bytes[64];
  };

  // `shared` is copied: traversal writes the instance stack into its
  // context, so each block has its own.
  template <int N, typename Shader>
  void traceBlock(int block, int thread, RTCScene scene, const CullContext* shared, const TraceFrame& frame,
                  const Shader& shader) {
    CullContext context = *shared;
    const bool culling = context.context.filter != nullptr;
    float* nearest_back = nearest_back_[thread].data();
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
          nearest_back[(count - 1) * N + lane] = std::numeric_limits<float>::infinity();
        }
        context.nearest_back = nearest_back + (count - 1) * N;
        P::intersect(valid, scene, &context.context, &rh);
      }
    }
    const auto shade_start = std::chrono::steady_clock::now();
    // The corners of the block's hits lie anywhere in the geometry: ask for
    // all their indices, then for all their vertices, before shading any,
    // so that the cache misses overlap instead of following one another.
    for (int p = 0; p < count; ++p) {
      for (int lane = 0; lane < N; ++lane) {
        if (packets[p].hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID) {
          shader.prefetchIndices(packets[p].hit.instID[0][lane], packets[p].hit.primID[lane]);
        }
      }
    }
    for (int p = 0; p < count; ++p) {
      for (int lane = 0; lane < N; ++lane) {
        if (packets[p].hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID) {
          shader.prefetchVertices(packets[p].hit.instID[0][lane], packets[p].hit.primID[lane]);
        }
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
          const bool hit = rh.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID;
          if (culling) {
            stats.back_face_pixels += nearest_back[(count - 1) * N + lane] < (hit ? rh.ray.tfar[lane] : frame.t_far);
          }
          if (!hit) {
            out[0] = background_[0];
            out[1] = background_[1];
            out[2] = background_[2];
            continue;
          }
          ++stats.hits;
          if (!culling) {
            const float facing = rh.hit.Ng_x[lane] * rh.ray.dir_x[lane] + rh.hit.Ng_y[lane] * rh.ray.dir_y[lane] +
                                 rh.hit.Ng_z[lane] * rh.ray.dir_z[lane];
            stats.back_face_pixels += facing > 0.0f;
          }
          shader.shade(rh.hit.instID[0][lane], rh.hit.primID[lane], rh.hit.u[lane], rh.hit.v[lane], out);
        }
      }
    }
    const auto shade_end = std::chrono::steady_clock::now();
    stats.trace_ms += std::chrono::duration<double, std::milli>(shade_start - trace_start).count();
    stats.shade_ms += std::chrono::duration<double, std::milli>(shade_end - shade_start).count();
  }

  int packet_width_ = 0;
  std::unique_ptr<ThreadPool> pool_;
  RgbImage image_;
  std::uint8_t background_[3] = {0, 0, 0};
  std::vector<ThreadStats> thread_stats_;
  std::vector<std::vector<Line>> packets_;        // per thread: one block's packets
  std::vector<std::vector<float>> nearest_back_;  // per thread: cullBackFaces' record of one block's rays
};

}  // namespace tessera
