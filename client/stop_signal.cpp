// SIGINT/SIGTERM set a lock-free flag that the playback and window loops poll.
// A second signal while stopping falls back to the default action (exit).
#include "client/stop_signal.h"

#include <atomic>
#include <csignal>

namespace tessera::client {

namespace {

std::atomic<bool> g_stop{false};

extern "C" void onStopSignal(int signal_number) {
  g_stop.store(true);
  std::signal(signal_number, SIG_DFL);
}

}  // namespace

void installStopSignal() {
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
}

bool stopRequested() { return g_stop.load(); }

}  // namespace tessera::client
