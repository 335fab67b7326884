// Serialised log lines on stderr for the client's two threads (networking and
// playback/UI). One mutex-guarded write per line; cost is one formatted line.
#include "client/client_log.h"

#include <iostream>
#include <mutex>

namespace tessera::client {
namespace {

std::mutex& logMutex() {
  static std::mutex mutex;
  return mutex;
}

void writeLine(const char* level, const std::string& message) {
  const std::lock_guard<std::mutex> lock(logMutex());
  std::cerr << "tessera-client: " << level << message << '\n' << std::flush;
}

}  // namespace

void logInfo(const std::string& message) { writeLine("", message); }
void logWarning(const std::string& message) { writeLine("warning: ", message); }
void logError(const std::string& message) { writeLine("error: ", message); }

}  // namespace tessera::client
