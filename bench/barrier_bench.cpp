// Swap-barrier cost when ranks outnumber cores: a blocking MPI_Barrier
// against the polled MPI_Iallreduce that tessera-server uses (FrameSync).
// Prints the mean, median and 95th percentile wait per frame on rank 0.
//   mpiexec.mpich -n 4 build/bin/tessera-bench-barrier [frames]
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

#include "common/clock.h"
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
  const bool help = argc == 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0);
  if (help || argc > 2 || (argc == 2 && std::atoi(argv[1]) < 1)) {
    std::fprintf(help ? stdout : stderr,
                 "tessera-bench-barrier: a blocking MPI_Barrier against tessera-server's polled MPI_Iallreduce,\n"
                 "with ranks arriving together and at rank-dependent times.\n"
                 "Usage: mpiexec.mpich -n RANKS tessera-bench-barrier [FRAMES]   (FRAMES >= 1, default 300)\n");
    return help ? 0 : 1;
  }
  MPI_Init(&argc, &argv);
  int rank = 0, size = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int frames = argc > 1 ? std::atoi(argv[1]) : 300;
  using Clock = std::chrono::steady_clock;

  // Two scenarios, each measured with both barriers: ranks that arrive
  // together (the barrier's own cost), and ranks whose frames take a
  // rank-dependent 1-3 ms (slept, leaving the cores free, as a rank waiting
  // on its GPU would), where rank 0 also waits for the slowest.
  tessera::FrameSync sync(MPI_COMM_WORLD);
  for (const bool imbalanced : {false, true}) {
    auto work = [&](int frame) {
      if (imbalanced) std::this_thread::sleep_for(std::chrono::microseconds(1000 + 500 * ((rank + frame) % 5)));
    };
    std::vector<double> blocking, polled;
    for (int f = 0; f < frames; ++f) {
      work(f);
      const auto t0 = Clock::now();
      MPI_Barrier(MPI_COMM_WORLD);
      blocking.push_back(tessera::msSince(t0));
    }
    for (int f = 0; f < frames; ++f) {
      work(f);
      polled.push_back(sync.exchange({1, 1, false}).wait_ms);
    }
    if (rank == 0) {
      std::printf("%s\n", imbalanced ? "frames of 1-3 ms, imbalanced:" : "ranks arrive together:");
      report("  blocking MPI_Barrier", blocking, size);
      report("  polled MPI_Iallreduce (FrameSync)", polled, size);
    }
  }
  MPI_Finalize();
  return 0;
}
