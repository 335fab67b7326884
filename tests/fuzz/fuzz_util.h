// What the fuzz targets share: a contract check that aborts (libFuzzer and
// the replay runner both report an abort as a failure), and an in-memory file
// for the readers that only take a path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

// Aborts with the failed condition when a decoder breaks its own contract
// (accepted input whose result violates what the header promises).
#define FUZZ_CHECK(cond)                                                                  \
  do {                                                                                    \
    if (!(cond)) {                                                                        \
      std::fprintf(stderr, "fuzz check failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      std::abort();                                                                       \
    }                                                                                     \
  } while (0)

namespace tessera::fuzz {

// A file whose bytes live in memory (memfd_create), reachable by a path with
// a chosen file name: a symbolic link `<dir>/<name>` to /proc/self/fd/<fd>
// in a private directory under TMPDIR (else /tmp). Readers open the path as
// a regular file of exactly the bytes last written. The directory and link
// are removed by the destructor (a crashing run leaves them behind).
class MemoryFile {
 public:
  explicit MemoryFile(const std::string& name);
  ~MemoryFile();
  MemoryFile(const MemoryFile&) = delete;
  MemoryFile& operator=(const MemoryFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& dir() const { return dir_; }
  // Replaces the file's content.
  void write(const std::uint8_t* data, std::size_t size);

 private:
  int fd_ = -1;
  std::string dir_;
  std::string path_;
};

// A private scratch directory under TMPDIR (else /tmp), removed with its
// content by the destructor.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Writes `size` bytes to `path` (replacing it); aborts on an I/O error.
void writeFile(const std::string& path, const void* data, std::size_t size);

}  // namespace tessera::fuzz
