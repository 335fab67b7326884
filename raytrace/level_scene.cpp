// A node level as an Embree scene: its vertices interleaved into the
// tracers' 24-byte vertex in one pass (normals kept as the 10-bit steps GL
// reads of GL_INT_2_10_10_10_REV), then Embree's BVH over them, built and
// measured under the device's build lock. Cost: O(vertices) for the copy,
// O(triangles log triangles) for the BVH.
#include "raytrace/level_scene.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <limits>
#include <utility>

#include "common/clock.h"
#include "raytrace/headlight.h"
#include "raytrace/tile_trace.h"

namespace tessera {
namespace {

// Component `field` (0: x, 1: y, 2: z) of a GL_INT_2_10_10_10_REV word as
// the 10-bit step GL reads: sign-extended, and -512 read as -511 (OpenGL
// 4.2+: a signed normalized value is at least -1).
std::int16_t normalStepOf(std::uint32_t packed, int field) {
  const int bits = static_cast<int>((packed >> (10 * field)) & 0x3ffu);
  return static_cast<std::int16_t>(std::max(bits >= 512 ? bits - 1024 : bits, -511));
}

// Embree 3.13's compact BVH of a level (RTC_SCENE_FLAG_COMPACT: leaves
// index the level's vertices instead of copying them; 2 build threads,
// AVX-512 here) held 36-37 bytes a triangle on levels 0-3 of the 20M plant,
// up to 50 on its smallest levels (tessera-bench-raytrace), where the
// default BVH held 70-73 and up to 95; it built in 21-24 ms per 100k
// triangles instead of 25-31 and traced as fast (71-119 ms a tile against
// 88-121, the same views). tests/raytrace's LevelScenesChargeWhatTheyHold
// checks every level of a 60k plant against the bound.
constexpr std::uint64_t kBvhBytesPerTriangle = 56;
constexpr std::uint64_t kBvhFixedBytes = 16u << 10;

}  // namespace

LevelScene::LevelScene() : impl_(std::make_unique<Impl>()) {}

LevelScene::~LevelScene() {
  Impl& s = *impl_;
  if (!s.scene) return;
  BuildLock lock(s.device->impl(), true);
  s.device->impl().releaseScene(s.scene);
}

std::shared_ptr<const LevelScene> LevelScene::build(std::shared_ptr<TraceDevice> device,
                                                    const dataset::NodeGeometry& geometry, std::string& error) {
  assert(device && device->ready() && "LevelScene::build() needs an initialized TraceDevice");
  const std::size_t vertex_count = geometry.positions.size(), index_count = geometry.indices.size();
  if (index_count == 0 || index_count % 3 != 0) {
    error = "level has " + std::to_string(index_count) + " indices: not a triangle list of at least one triangle";
    return nullptr;
  }
  if (vertex_count > std::numeric_limits<std::uint32_t>::max() || index_count / 3 > (1u << 30)) {
    error = "level of " + std::to_string(vertex_count) + " vertices and " + std::to_string(index_count / 3) +
            " triangles is larger than a scene holds";
    return nullptr;
  }
  if (!geometry.normals.empty() && geometry.normals.size() != vertex_count) {
    error = "level has " + std::to_string(geometry.normals.size()) + " normals for " + std::to_string(vertex_count) +
            " vertices";
    return nullptr;
  }
  if (!geometry.colors.empty() && geometry.colors.size() != vertex_count) {
    error = "level has " + std::to_string(geometry.colors.size()) + " colours for " + std::to_string(vertex_count) +
            " vertices";
    return nullptr;
  }
  for (std::size_t i = 0; i < index_count; ++i) {
    if (geometry.indices[i] >= vertex_count) {
      error = "index " + std::to_string(i) + " is " + std::to_string(geometry.indices[i]) + ", not below the " +
              std::to_string(vertex_count) + " vertices";
      return nullptr;
    }
  }

  std::shared_ptr<LevelScene> scene(new LevelScene());
  Impl& s = *scene->impl_;
  s.device = std::move(device);
  LevelSceneStats& stats = s.stats;
  stats.vertices = static_cast<std::uint32_t>(vertex_count);
  stats.triangles = static_cast<std::uint32_t>(index_count / 3);

  const auto start = std::chrono::steady_clock::now();
  s.vertices.resize(vertex_count);
  const bool has_normals = !geometry.normals.empty(), has_colors = !geometry.colors.empty();
  for (std::size_t i = 0; i < vertex_count; ++i) {
    TraceVertex& v = s.vertices[i];
    std::memcpy(v.position, &geometry.positions[i], sizeof v.position);
    for (int c = 0; c < 3; ++c) v.normal[c] = has_normals ? normalStepOf(geometry.normals[i], c) : 0;
    v.color = has_colors ? geometry.colors[i] : headlight::kDefaultColor;
  }
  s.indices = geometry.indices;
  stats.attribute_bytes = vertex_count * sizeof(TraceVertex) + index_count * sizeof(std::uint32_t);
  const double copy_ms = msSince(start);

  BuildLock lock(s.device->impl(), false);
  stats.lock_wait_ms = lock.waitedMs();
  const auto build_start = std::chrono::steady_clock::now();
  s.scene = buildTriangleScene(s.device->impl(), s.vertices.data(), vertex_count, s.indices.data(), stats.triangles,
                               /*compact=*/true, error);
  stats.build_ms = copy_ms + msSince(build_start);
  if (!s.scene) return nullptr;
  stats.bvh_bytes = static_cast<std::uint64_t>(std::max<std::int64_t>(0, lock.bytes()));
  stats.build_peak_bytes = static_cast<std::uint64_t>(std::max<std::int64_t>(0, lock.peakBytes()));
  return scene;
}

std::uint64_t LevelScene::chargeBoundBytes(std::uint64_t vertices, std::uint64_t triangles) {
  return kBvhFixedBytes + kBvhBytesPerTriangle * triangles + vertices * sizeof(TraceVertex) +
         3 * triangles * sizeof(std::uint32_t) + kLevelSceneOverheadBytes;
}

const LevelSceneStats& LevelScene::stats() const { return impl_->stats; }

std::uint64_t LevelScene::bytes() const {
  return impl_->stats.bvh_bytes + impl_->stats.attribute_bytes + kLevelSceneOverheadBytes;
}

}  // namespace tessera
