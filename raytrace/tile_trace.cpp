// The pieces of a ray-traced tile that MeshTracer and NodeTracer share
// (raytrace/tile_trace.h): a tile's primary rays through the pixel centres
// of its off-axis frustum, the back-face filter, one mesh as an Embree
// scene (Embree's default BVH of MEDIUM quality; O(triangles log
// triangles) to build), and the pass's buffers.
#include "raytrace/tile_trace.h"

#include <algorithm>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

namespace tessera {

void cullBackFaces(const RTCFilterFunctionNArguments* args) {
  float* nearest_back = reinterpret_cast<const CullContext*>(args->context)->nearest_back;
  const unsigned n = args->N;
  for (unsigned i = 0; i < n; ++i) {
    if (args->valid[i] != -1) continue;
    const float facing = RTCHitN_Ng_x(args->hit, n, i) * RTCRayN_dir_x(args->ray, n, i) +
                         RTCHitN_Ng_y(args->hit, n, i) * RTCRayN_dir_y(args->ray, n, i) +
                         RTCHitN_Ng_z(args->hit, n, i) * RTCRayN_dir_z(args->ray, n, i);
    if (facing <= 0.0f) continue;
    args->valid[i] = 0;
    // The potential hit's distance is the ray's tfar while the filter runs.
    float& nearest = nearest_back[RTCRayN_id(args->ray, n, i)];
    nearest = std::min(nearest, RTCRayN_tfar(args->ray, n, i));
  }
}

RTCScene buildTriangleScene(TraceDevice::Impl& device, const TraceVertex* vertices, std::size_t vertex_count,
                            const std::uint32_t* indices, std::size_t triangle_count, bool compact,
                            std::string& error) {
  RTCScene scene = device.newScene();
  if (!scene) {
    error = device.takeError("rtcNewScene");
    return nullptr;
  }
  rtcSetSceneFlags(scene, compact ? RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION | RTC_SCENE_FLAG_COMPACT
                                  : RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geometry = rtcNewGeometry(device.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices, 0, sizeof(TraceVertex),
                             vertex_count);
  rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices, 0,
                             3 * sizeof(std::uint32_t), triangle_count);
  rtcCommitGeometry(geometry);
  rtcAttachGeometryByID(scene, geometry, 0);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(scene);
  if (rtcGetDeviceError(device.device) != RTC_ERROR_NONE || device.hasError()) {
    error = device.takeError("building the BVH of " + std::to_string(triangle_count) + " triangles");
    device.releaseScene(scene);
    return nullptr;
  }
  return scene;
}

TraceFrame traceFrameOf(const Camera& camera, const Frustum& f, int width_px, int height_px, const glm::vec3& origin) {
  TraceFrame frame;
  frame.origin = origin;
  const glm::dmat3 to_world = glm::mat3_cast(glm::normalize(camera.orientation));
  // On the plane at camera depth 1: the window of the frustum, divided into
  // pixels; a ray's t is then its camera-space depth.
  const double pixel_x = (f.right - f.left) / f.near_m / width_px;
  const double pixel_y = (f.top - f.bottom) / f.near_m / height_px;
  frame.dir00 = to_world * glm::dvec3(f.left / f.near_m + 0.5 * pixel_x, f.top / f.near_m - 0.5 * pixel_y, -1.0);
  frame.step_x = to_world[0] * pixel_x;
  frame.step_y = to_world[1] * -pixel_y;
  frame.t_near = static_cast<float>(f.near_m);
  frame.t_far = static_cast<float>(f.far_m);
  return frame;
}

std::string checkTileSize(int width_px, int height_px) {
  constexpr int kMaxSidePx = 1 << 16;
  if (width_px > 0 && height_px > 0 && width_px <= kMaxSidePx && height_px <= kMaxSidePx) return "";
  return "trace size " + std::to_string(width_px) + "x" + std::to_string(height_px) + " is not in 1.." +
         std::to_string(kMaxSidePx) + " pixels a side";
}

void TilePass::init(int width_px, int height_px, int threads, int packet_width) {
  assert(checkTileSize(width_px, height_px).empty() && threads >= 1);
  assert(packet_width == 4 || packet_width == 8 || packet_width == 16);
  packet_width_ = packet_width;
  pool_ = std::make_unique<ThreadPool>(threads);
  image_ = RgbImage(width_px, height_px);
  for (int c = 0; c < 3; ++c) background_[c] = headlight::toUnorm8(headlight::kBackground[c]);
  fillBackground();
  thread_stats_.assign(static_cast<std::size_t>(threads), ThreadStats());
  // One block's packets: 20 floats a ray (RTCRayHitN), kBlockPixels rays.
  packets_.assign(static_cast<std::size_t>(threads),
                  std::vector<Line>(kBlockPixels * 20 * sizeof(float) / sizeof(Line)));
  nearest_back_.assign(static_cast<std::size_t>(threads), std::vector<float>(kBlockPixels));
}

void TilePass::fillBackground() {
  for (std::size_t i = 0; i < image_.pixels.size(); i += 3) {
    image_.pixels[i] = background_[0];
    image_.pixels[i + 1] = background_[1];
    image_.pixels[i + 2] = background_[2];
  }
}

}  // namespace tessera
