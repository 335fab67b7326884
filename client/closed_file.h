// Closing a file the client wrote with stdio (stats.csv, a recorded path):
// the one place that turns a failed write or close into the message the
// user sees.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

namespace tessera::client {

// Closes `file` (set to null) and says whether everything written reached it:
// false, with error "cannot write PATH: reason", when an earlier write failed
// (`write_failed`) or the close itself fails.
inline bool closeWrittenFile(std::FILE*& file, bool write_failed, const std::string& path, std::string& error) {
  const bool closed = std::fclose(file) == 0;
  file = nullptr;
  if (write_failed || !closed) {
    error = "cannot write " + path + ": " + std::strerror(errno);
    return false;
  }
  return true;
}

}  // namespace tessera::client
