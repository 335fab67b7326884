// Elapsed wall time for the figures the programs report (frame, fetch, cull
// and upload milliseconds): steady_clock, so a clock adjustment never makes
// a figure negative.
#pragma once

#include <chrono>

namespace tessera {

// Milliseconds of std::chrono::steady_clock from `start` to now.
inline double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace tessera
