// FrameSync under real MPI ranks (own main; registered with 4 ranks): the
// agreed camera is the minimum of the ranks' newest, a session mismatch or a
// rank without a camera holds the wall, one rank's quit stops all, and the
// wall rests (and its frame is complete) only when every rank's does.
#include <mpi.h>

#include <cstdio>
#include <cstdlib>

#include "server/frame_sync.h"

namespace {

int failures = 0;

void expect(bool ok, const char* what, int rank) {
  if (!ok) {
    std::fprintf(stderr, "rank %d: FAILED: %s\n", rank, what);
    ++failures;
  }
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  tessera::FrameSync sync(MPI_COMM_WORLD);

  // Every rank follows session 7; rank r has received cameras up to 10 + r.
  tessera::SyncResult r = sync.exchange({7, static_cast<std::uint64_t>(10 + rank), false});
  expect(r.ready, "ready when all ranks follow one session", rank);
  expect(r.session == 7, "agreed session", rank);
  expect(r.seq == 10, "agreed camera is the minimum of the newest", rank);
  expect(!r.quit, "no quit", rank);

  // The last rank still follows an older client session: hold the wall.
  r = sync.exchange({rank == size - 1 ? 5u : 9u, 3, false});
  expect(!r.ready, "not ready while sessions differ", rank);

  // One rank has no camera yet.
  r = sync.exchange({9, rank == 0 ? 0u : 4u, false});
  expect(!r.ready, "not ready while a rank has no camera", rank);

  // One rank was asked to quit: all see it.
  r = sync.exchange({9, 4, rank == 1 % size});
  expect(r.quit, "one rank's quit reaches every rank", rank);

  // Capture: one rank holds a flagged camera the others already trimmed; the
  // reduced value tells every rank alike.
  r = sync.exchange({9, 4, false, rank == size - 1 ? 3u : tessera::kNoCapture});
  expect(r.capture_seq == 3, "the smallest flagged camera reaches every rank", rank);
  r = sync.exchange({9, 4, false, tessera::kNoCapture});
  expect(r.capture_seq == tessera::kNoCapture, "no capture when no rank holds a flagged camera", rank);

  // Rest, settled and exact: every rank must say so; one that does not
  // holds the wall (a newer camera on one rank interrupts refinement
  // everywhere, one tile still refining keeps every tile refining).
  r = sync.exchange({9, 4, false, tessera::kNoCapture, true, true, true});
  expect(r.rest && r.settled && r.exact, "rest, settled and exact when every rank says so", rank);
  r = sync.exchange({9, 4, false, tessera::kNoCapture, rank != size - 1, true, true});
  expect(!r.rest && r.settled && r.exact, "one rank that does not rest keeps the wall moving", rank);
  r = sync.exchange({9, 4, false, tessera::kNoCapture, true, rank != 0, true});
  expect(r.rest && !r.settled && r.exact, "one tile not settled keeps the wall refining", rank);
  r = sync.exchange({9, 4, false, tessera::kNoCapture, true, true, rank != 1 % size});
  expect(r.rest && r.settled && !r.exact, "one tile not exact: the wall is not", rank);

  // The slowest rank's work reaches every rank, to the microsecond.
  tessera::SyncInput work{9, 4, false};
  work.work_ms = 10.0 + 2.5 * rank;
  r = sync.exchange(work);
  expect(r.work_ms == 10.0 + 2.5 * (size - 1), "the slowest rank's work time", rank);

  // Polled wait stays cheap: 200 exchanges, report the mean.
  double total_ms = 0.0;
  for (int i = 0; i < 200; ++i) total_ms += sync.exchange({9, 4, false}).wait_ms;
  if (rank == 0) std::printf("mean polled collective wait over 200 frames: %.3f ms (%d ranks)\n", total_ms / 200, size);

  int all_failures = 0;
  MPI_Allreduce(&failures, &all_failures, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0) std::printf(all_failures ? "FAILED\n" : "PASSED\n");
  MPI_Finalize();
  return all_failures ? EXIT_FAILURE : EXIT_SUCCESS;
}
