// Ctrl-C and SIGTERM as a request to end the run cleanly (quit the servers,
// write the outputs) instead of killing the client mid-write. Any thread may
// ask stopRequested(); install once from main().
#pragma once

namespace tessera::client {

void installStopSignal();
bool stopRequested();

}  // namespace tessera::client
