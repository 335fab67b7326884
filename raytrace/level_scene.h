// One decoded level of detail of one node (dataset::NodeGeometry) as an
// Embree scene of its own, the bottom level that NodeTracer instances: its
// BVH (compact: its leaves index the level's vertices, about half the bytes
// of the default BVH, traced as fast) and the copy of the level's
// attributes that the shading reads. The out-of-core counterpart of a
// level's upload into NodeRenderer's arena.
//
// Frames and units: positions stay in metres relative to the node's origin
// (NodeRecord::origin), float, as decoded; NodeTracer places the scene
// relative to the eye (invariant 7). Normals are read as the GL vertex
// reads GL_INT_2_10_10_10_REV (raytrace/headlight.h); a level without
// normals is lit at full colour and one without colours drawn grey, as
// NodeRenderer draws them.
//
// Bytes (what a cache charges for the level, bytes()): the BVH, as the
// device's memory monitor counted it while it was built (exact, see
// raytrace/trace_device.h), plus the attributes the scene keeps (24 bytes a
// vertex: float position, quantized normal, colour; 12 a triangle), plus
// kLevelSceneOverheadBytes for the objects around them. The decoded
// NodeGeometry is not kept: once built, a cache may drop it.
//
// Threads: build() runs on the calling thread (a fetch thread), Embree's
// build threads helping it under the device's build lock. A built scene is
// immutable: any number of threads may trace it, and the last owner may
// release it on any thread (the release takes the device's lock too).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "dataset/payload_codec.h"
#include "raytrace/trace_device.h"

namespace tessera {

// The objects of a scene beside its arrays and BVH: this class, its
// device's scene and geometry records (the heap's growth per scene, with
// mallinfo2, in tests/raytrace: 2.7 KiB).
constexpr std::uint64_t kLevelSceneOverheadBytes = 4096;

// What building one level cost.
struct LevelSceneStats {
  std::uint32_t vertices = 0;
  std::uint32_t triangles = 0;
  double build_ms = 0.0;               // the copy into the scene's arrays and rtcCommitScene
  double lock_wait_ms = 0.0;           // before it, waiting for the device's build lock (another build in progress)
  std::uint64_t bvh_bytes = 0;         // Embree's memory after the build
  std::uint64_t build_peak_bytes = 0;  // the most Embree held during it (the builder's temporaries included)
  std::uint64_t attribute_bytes = 0;   // 24 a vertex + 12 a triangle
};

class LevelScene {
 public:
  // Builds the scene of `geometry` on `device` (which it holds until it is
  // released). Returns null with `error` when the geometry is not a
  // triangle list of at least one triangle over its vertices (the index and
  // attribute that are wrong), or when Embree refuses (out of memory).
  static std::shared_ptr<const LevelScene> build(std::shared_ptr<TraceDevice> device,
                                                 const dataset::NodeGeometry& geometry, std::string& error);

  // The largest bytes() a level of these counts gives on this machine
  // (Embree 3.13's compact BVH of the level, measured in tests/raytrace
  // over the plant's levels, with a margin): what a cache reserves before
  // it reads a level whose scene it will build.
  static std::uint64_t chargeBoundBytes(std::uint64_t vertices, std::uint64_t triangles);

  ~LevelScene();
  LevelScene(const LevelScene&) = delete;
  LevelScene& operator=(const LevelScene&) = delete;

  const LevelSceneStats& stats() const;
  // bvh_bytes + attribute_bytes + kLevelSceneOverheadBytes.
  std::uint64_t bytes() const;
  std::uint32_t triangleCount() const { return stats().triangles; }

  // The Embree side, for NodeTracer (raytrace/tile_trace.h).
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  LevelScene();
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
