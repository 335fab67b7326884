// One MPI_Iallreduce(MIN) over nine int64 per frame: (-session, session, seq,
// -quit, capture_seq, rest, settled, exact, -work in microseconds). min(-session) = -max(session), so max == min tells
// every rank follows one client session; min(seq) is a camera every rank has received (TCP delivers each rank's stream
// in order). Polled: MPI_Test + sched_yield, and short sleeps once the wait exceeds 2 ms so idle ranks leave the cores
// to the ones still drawing.
#include "server/frame_sync.h"

#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <thread>

#include "common/clock.h"

namespace tessera {

bool waitPolledFor(MPI_Request& request, double timeout_ms, double& waited_ms) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed_ms = [&] { return msSince(t0); };
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) break;
    const double ms = elapsed_ms();
    if (timeout_ms > 0.0 && ms > timeout_ms) {
      waited_ms = ms;
      return false;
    }
    if (ms > 2.0) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    } else {
      sched_yield();
    }
  }
  waited_ms = elapsed_ms();
  return true;
}

double waitPolled(MPI_Request& request) {
  double waited_ms = 0.0;
  waitPolledFor(request, 0.0, waited_ms);
  return waited_ms;
}

SyncResult FrameSync::exchange(const SyncInput& in) {
  // Sessions and seqs come from the decoder, which refuses values >= 2^63.
  const std::int64_t session = static_cast<std::int64_t>(in.session);
  std::int64_t send[9] = {-session,
                          session,
                          in.session ? static_cast<std::int64_t>(in.latest_seq) : 0,
                          in.quit ? -1 : 0,
                          static_cast<std::int64_t>(in.capture_seq),
                          in.rest ? 1 : 0,
                          in.settled ? 1 : 0,
                          in.exact ? 1 : 0,
                          -std::llround(std::max(0.0, in.work_ms) * 1e3)};
  std::int64_t recv[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  MPI_Request request;
  MPI_Iallreduce(send, recv, 9, MPI_INT64_T, MPI_MIN, comm_, &request);
  SyncResult r;
  if (!waitPolledFor(request, timeout_ms_, r.wait_ms)) {
    r.timed_out = true;
    return r;
  }
  const std::int64_t max_session = -recv[0], min_session = recv[1];
  r.session = static_cast<std::uint64_t>(max_session);
  r.seq = static_cast<std::uint64_t>(recv[2]);
  r.ready = max_session == min_session && max_session > 0 && recv[2] > 0;
  r.quit = recv[3] < 0;
  r.capture_seq = static_cast<std::uint64_t>(recv[4]);
  r.rest = recv[5] == 1;
  r.settled = recv[6] == 1;
  r.exact = recv[7] == 1;
  r.work_ms = static_cast<double>(-recv[8]) * 1e-3;
  return r;
}

FrameSync::ShareResult FrameSync::share(bool have, void* data, int bytes) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm_, &rank);
  MPI_Comm_size(comm_, &size);
  int send[2] = {have ? 1 : 0, have ? rank : size};
  int recv[2] = {0, size};
  MPI_Request request;
  MPI_Iallreduce(send, recv, 2, MPI_INT, MPI_MIN, comm_, &request);
  ShareResult r;
  double waited_ms = 0.0;
  if (!waitPolledFor(request, timeout_ms_, waited_ms)) {
    r.timed_out = true;
    return r;
  }
  r.all_had = recv[0] == 1;
  if (r.all_had) return r;
  if (recv[1] >= size) {
    r.none_had = true;
    return r;
  }
  r.root = recv[1];
  MPI_Ibcast(data, bytes, MPI_BYTE, r.root, comm_, &request);
  if (!waitPolledFor(request, timeout_ms_, waited_ms)) r.timed_out = true;
  return r;
}

}  // namespace tessera
