// Swap-barrier cost when ranks outnumber cores: a blocking MPI_Barrier
// against the polled MPI_Iallreduce that tessera-server uses (FrameSync).
// Prints the mean and 95th percentile per frame on rank 0.
//   mpiexec.mpich -n 4 build/bin/tessera-bench-barrier [frames]
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "server/frame_sync.h"

namespace {

void report(const char* what, std::vector<double>& ms, int size) {
  std::sort(ms.begin(), ms.end());
  double sum = 0;
  for (double v : ms) sum += v;
  std::printf("%-36s %d ranks: mean %8.3f ms  median %8.3f ms  p95 %8.3f ms\n", what, size, sum / ms.size(),
              ms[ms.size() / 2], ms[ms.size() * 95 / 100]);
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int frames = argc > 1 ? std::atoi(argv[1]) : 300;
  using Clock = std::chrono::steady_clock;

  // Simulated frames: each rank "draws" for a rank-dependent 1-3 ms (busy),
  // then meets the others.
  auto draw = [&](int frame) {
    const auto until = Clock::now() + std::chrono::microseconds(1000 + 500 * ((rank + frame) % 5));
    while (Clock::now() < until) {
    }
  };
  std::vector<double> blocking, polled;
  for (int f = 0; f < frames; ++f) {
    draw(f);
    const auto t0 = Clock::now();
    MPI_Barrier(MPI_COMM_WORLD);
    blocking.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  tessera::FrameSync sync(MPI_COMM_WORLD);
  for (int f = 0; f < frames; ++f) {
    draw(f);
    polled.push_back(sync.exchange({1, 1, false}).wait_ms);
  }
  // Rank 0's view includes waiting for the slowest rank's drawing; both
  // columns carry the same drawing imbalance, so their difference is the
  // cost of the barrier itself.
  if (rank == 0) {
    report("blocking MPI_Barrier", blocking, size);
    report("polled MPI_Iallreduce (FrameSync)", polled, size);
  }
  MPI_Finalize();
  return 0;
}
