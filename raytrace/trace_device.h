// One Embree 3 device and what its scenes cost: the BVHs of the ray-traced
// tile renderers are made on it (MeshTracer's own, the per-level scenes of
// LevelScene and NodeTracer's top-level scenes), and its memory monitor
// counts every byte Embree holds for them, from whichever thread allocates.
//
// Bytes per scene: Embree's monitor says how much, not for which scene. So
// every device call that allocates or frees through it (a scene's build, its
// release, a top-level scene's instances) runs under the device's build
// lock, one at a time, and what the monitor counted meanwhile is that
// scene's: exact whatever the other threads do. Ray queries take no lock
// and allocate nothing. A build uses the device's threads inside the lock
// (Embree's TBB arena), so builds queued on several threads cost about what
// they would cost one after the other anyway; a top-level build asks for the
// lock before any waiting level build (it waits for at most the one in
// progress).
//
// Threads: init() once, from one thread, before anything else; after it,
// every member function may be called from any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace tessera {

struct TraceDeviceOptions {
  // Threads that build BVHs (Embree's TBB threads, the caller's included)
  // and trace the frames of the tracers that share the device (NodeTracer's
  // pool); 0: std::thread::hardware_concurrency(). With TBB the cap is the
  // whole process's: the devices of one process should ask for the same.
  int threads = 0;
  // Rays a packet (rtcIntersect4, 8 or 16 over a 2x2, 4x2 or 4x4 block of
  // pixels); 0: the widest the device reports as native on this CPU.
  int packet_width = 0;
};

class TraceDevice {
 public:
  explicit TraceDevice(const TraceDeviceOptions& options = {});
  // Asserts that no scene of the device is alive (the scenes hold it: share
  // it through a shared_ptr).
  ~TraceDevice();
  TraceDevice(const TraceDevice&) = delete;
  TraceDevice& operator=(const TraceDevice&) = delete;

  // Creates the Embree device. Returns false with `error` (the option
  // refused and the valid choices, or Embree's message); the device is then
  // unusable.
  bool init(std::string& error);
  bool ready() const;

  int threads() const;      // after init()
  int packetWidth() const;  // after init(): 4, 8 or 16
  // What the monitor counts now, and the most since init().
  std::uint64_t liveBytes() const;
  std::uint64_t peakBytes() const;

  // The Embree side, for the tracers' own files (raytrace/tile_trace.h).
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
