// The once-per-frame collective of the tile servers: the swap barrier of the
// frame just drawn and the agreement on the camera of the next, in one
// MPI_Iallreduce polled with MPI_Test + sched_yield (a blocking collective
// spins for 8-32 ms on an oversubscribed machine; this costs tens of µs).
//
// Every rank must call exchange() the same number of times, from one thread.
#pragma once

#include <cstdint>

#include <mpi.h>

#include "server/no_capture.h"

namespace tessera {

struct SyncInput {
  std::uint64_t session = 0;  // client session this rank follows; 0: none
  std::uint64_t latest_seq = 0;
  bool quit = false;
  // The smallest camera seq after the last drawn one that carries the capture
  // flag, among the cameras this rank holds; kNoCapture when none.
  std::uint64_t capture_seq = kNoCapture;
  // The camera rests on this rank: no newer camera than the one drawn last,
  // for at least one frame's time (tile_server.cpp decides).
  bool rest = false;
  // This rank's last drawn frame: drawing it again at rest would change
  // nothing (TileScene::settled()), and it was exact.
  bool settled = true;
  bool exact = false;
  // This rank's work on its last drawn frame (from the camera to the
  // finished image), ms.
  double work_ms = 0.0;
};

struct SyncResult {
  // True when every rank follows the same session and has a camera of it.
  bool ready = false;
  std::uint64_t session = 0;
  std::uint64_t seq = 0;  // the minimum of the ranks' latest cameras
  bool quit = false;      // some rank was asked to quit
  // The smallest flagged seq any rank holds: the frame drawn with `seq` is
  // captured by every rank when capture_seq <= seq.
  std::uint64_t capture_seq = kNoCapture;
  bool rest = false;     // every rank's camera rests
  bool settled = false;  // every rank's last frame was settled
  bool exact = false;    // every rank's last frame was exact
  double work_ms = 0.0;  // the slowest rank's work on its last frame, ms (to the microsecond)
  double wait_ms = 0.0;  // time spent in the collective
  // The collective did not complete within the timeout (setTimeoutMs()):
  // some rank died or hangs. The other fields are meaningless then, and the
  // request is left pending: the caller can only exit.
  bool timed_out = false;
};

// Completes a non-blocking MPI request by polling: MPI_Test + sched_yield, and
// short sleeps once the wait exceeds 2 ms. Returns the milliseconds waited.
double waitPolled(MPI_Request& request);
// The same, giving up after `timeout_ms` (> 0; <= 0: never): returns false
// with the request still pending. `waited_ms` is the time spent.
bool waitPolledFor(MPI_Request& request, double timeout_ms, double& waited_ms);

class FrameSync {
 public:
  explicit FrameSync(MPI_Comm comm) : comm_(comm) {}
  // An exchange that takes longer than `timeout_ms` returns timed_out
  // (<= 0, the default: wait for ever). Under mpiexec a rank that dies takes
  // the others down with it; this is for launchers that leave them running.
  void setTimeoutMs(double timeout_ms) { timeout_ms_ = timeout_ms; }
  SyncResult exchange(const SyncInput& in);

  // After an exchange() that agreed on a new camera: makes `bytes` bytes at
  // `data` (the agreed camera) the same on every rank. `have` tells whether
  // this rank holds it; every rank must call share() in the same frame. When
  // all hold it, one polled Iallreduce; when some do not (the client dropped
  // cameras for a busy link, so ranks hold different seqs), the lowest rank
  // that holds it broadcasts it to the others (a polled Ibcast), so every
  // tile still draws the agreed camera.
  struct ShareResult {
    bool all_had = true;
    int root = -1;  // the rank whose copy was broadcast; -1: none was
    bool none_had = false;
    bool timed_out = false;  // as SyncResult::timed_out
  };
  ShareResult share(bool have, void* data, int bytes);

 private:
  MPI_Comm comm_;
  double timeout_ms_ = 0.0;
};

}  // namespace tessera
