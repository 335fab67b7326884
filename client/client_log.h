// Log lines of tessera-client on stderr, one whole line per call, prefixed
// "tessera-client: ". Safe to call from any thread (the io thread and the main
// thread both log); lines never interleave.
#pragma once

#include <string>

namespace tessera::client {

void logInfo(const std::string& message);
void logWarning(const std::string& message);
void logError(const std::string& message);

}  // namespace tessera::client
