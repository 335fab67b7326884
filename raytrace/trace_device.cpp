// An Embree 3 device with a memory monitor and a build lock that makes the
// monitor's count per scene exact: every allocating call runs under the
// lock, one at a time, top-level builds first among those waiting. Cost: a
// mutex and a condition variable per build or release; the monitor is two
// relaxed atomic updates per allocation Embree reports.
#include "raytrace/trace_device.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <thread>

#include "common/clock.h"
#include "raytrace/tile_trace.h"

namespace tessera {
namespace {

void raise(std::atomic<std::int64_t>& peak, std::int64_t now) {
  std::int64_t seen = peak.load(std::memory_order_relaxed);
  while (now > seen && !peak.compare_exchange_weak(seen, now, std::memory_order_relaxed)) {
  }
}

bool onMemory(void* user, ssize_t bytes, bool /*post*/) {
  TraceDevice::Impl& d = *static_cast<TraceDevice::Impl*>(user);
  const std::int64_t now = d.bytes.fetch_add(bytes, std::memory_order_relaxed) + bytes;
  raise(d.peak, now);
  raise(d.window_peak, now);
  return true;
}

void onError(void* user, RTCError code, const char* message) {
  TraceDevice::Impl& d = *static_cast<TraceDevice::Impl*>(user);
  std::lock_guard<std::mutex> lock(d.error_mutex);
  d.error = std::string(embreeErrorName(code)) + ": " + (message ? message : "");
}

}  // namespace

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

TraceDevice::Impl::~Impl() {
  assert(live_scenes.load() == 0 && "every scene of a TraceDevice must be released before it");
  if (device) rtcReleaseDevice(device);
}

void TraceDevice::Impl::lock(bool urgent) {
  std::unique_lock<std::mutex> guard(lock_mutex);
  if (urgent) {
    ++urgent_waiting;
    lock_free.wait(guard, [this] { return !held; });
    --urgent_waiting;
  } else {
    lock_free.wait(guard, [this] { return !held && urgent_waiting == 0; });
  }
  held = true;
}

void TraceDevice::Impl::unlock() {
  {
    std::lock_guard<std::mutex> guard(lock_mutex);
    held = false;
  }
  lock_free.notify_all();
}

RTCScene TraceDevice::Impl::newScene() {
  RTCScene scene = rtcNewScene(device);
  if (scene) live_scenes.fetch_add(1);
  return scene;
}

void TraceDevice::Impl::releaseScene(RTCScene scene) {
  if (!scene) return;
  rtcReleaseScene(scene);
  live_scenes.fetch_sub(1);
}

bool TraceDevice::Impl::hasError() {
  std::lock_guard<std::mutex> guard(error_mutex);
  return !error.empty();
}

std::string TraceDevice::Impl::takeError(const std::string& what) {
  std::lock_guard<std::mutex> guard(error_mutex);
  std::string message = what + ": " + (error.empty() ? "Embree failed without a message" : error);
  error.clear();
  return message;
}

BuildLock::BuildLock(TraceDevice::Impl& device, bool urgent) : device_(device) {
  const auto start = std::chrono::steady_clock::now();
  device_.lock(urgent);
  waited_ms_ = msSince(start);
  start_bytes_ = device_.bytes.load(std::memory_order_relaxed);
  device_.window_peak.store(start_bytes_, std::memory_order_relaxed);
}

BuildLock::~BuildLock() { device_.unlock(); }

std::int64_t BuildLock::bytes() const { return device_.bytes.load(std::memory_order_relaxed) - start_bytes_; }

std::int64_t BuildLock::peakBytes() const { return device_.window_peak.load(std::memory_order_relaxed) - start_bytes_; }

TraceDevice::TraceDevice(const TraceDeviceOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
}

TraceDevice::~TraceDevice() = default;

bool TraceDevice::init(std::string& error) {
  Impl& d = *impl_;
  assert(!d.device && "TraceDevice::init() is called once");
  if (d.options.threads < 0 || d.options.threads > 1024) {
    error = "tracer threads " + std::to_string(d.options.threads) +
            " is not valid; valid 0 (one a hardware thread) to 1024";
    return false;
  }
  const int packet = d.options.packet_width;
  if (packet != 0 && packet != 4 && packet != 8 && packet != 16) {
    error = "tracer packet width " + std::to_string(packet) + " is not valid; valid 0 (the widest native), 4, 8, 16";
    return false;
  }
  const int threads =
      d.options.threads > 0 ? d.options.threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const std::string config = "threads=" + std::to_string(threads);
  RTCDevice device = rtcNewDevice(config.c_str());
  if (!device) {
    error = std::string("rtcNewDevice(\"") + config + "\") failed: " + embreeErrorName(rtcGetDeviceError(nullptr));
    return false;
  }
  rtcSetDeviceErrorFunction(device, &onError, &d);
  rtcSetDeviceMemoryMonitorFunction(device, &onMemory, &d);
  if (packet != 0) {
    d.packet_width = packet;
  } else if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED)) {
    d.packet_width = 16;
  } else if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED)) {
    d.packet_width = 8;
  } else {
    d.packet_width = 4;
  }
  d.threads = threads;
  d.device = device;
  return true;
}

bool TraceDevice::ready() const { return impl_->device != nullptr; }
int TraceDevice::threads() const { return impl_->threads; }
int TraceDevice::packetWidth() const { return impl_->packet_width; }
std::uint64_t TraceDevice::liveBytes() const {
  return static_cast<std::uint64_t>(std::max<std::int64_t>(0, impl_->bytes.load()));
}
std::uint64_t TraceDevice::peakBytes() const {
  return static_cast<std::uint64_t>(std::max<std::int64_t>(0, impl_->peak.load()));
}

}  // namespace tessera
