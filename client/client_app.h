// The whole tessera-client run behind main(): options, wall and path loading,
// the tile hub, waiting for the tiles, headless playback or the interactive
// window, quitting the servers, and the outputs (stats.csv, mosaics, summary).
//
// Exit status: 0 done; 1 bad command line, configuration or environment (no
// window, port in use); 2 tiles did not connect within --connect-timeout;
// 3 the run failed (tiles stopped answering, an output could not be
// written); 130 interrupted (SIGINT/SIGTERM) after writing the outputs.
#pragma once

namespace tessera::client {

// Call from the main thread only (the window needs it).
int runClient(int argc, const char* const* argv);

}  // namespace tessera::client
