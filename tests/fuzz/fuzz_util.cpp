// In-memory files and scratch directories for the fuzz targets (fuzz_util.h).
#include "tests/fuzz/fuzz_util.h"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

namespace tessera::fuzz {
namespace {

std::string makeTempDir() {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/tessera-fuzz-XXXXXX";
  if (::mkdtemp(pattern.data()) == nullptr) {
    std::fprintf(stderr, "fuzz: cannot create a directory %s: %s\n", pattern.c_str(), std::strerror(errno));
    std::abort();
  }
  return pattern;
}

}  // namespace

MemoryFile::MemoryFile(const std::string& name) {
  fd_ = ::memfd_create("tessera-fuzz-input", MFD_CLOEXEC);
  if (fd_ < 0) {
    std::fprintf(stderr, "fuzz: memfd_create: %s\n", std::strerror(errno));
    std::abort();
  }
  dir_ = makeTempDir();
  path_ = dir_ + "/" + name;
  const std::string target = "/proc/self/fd/" + std::to_string(fd_);
  if (::symlink(target.c_str(), path_.c_str()) != 0) {
    std::fprintf(stderr, "fuzz: symlink %s: %s\n", path_.c_str(), std::strerror(errno));
    std::abort();
  }
}

MemoryFile::~MemoryFile() {
  ::unlink(path_.c_str());
  ::rmdir(dir_.c_str());
  ::close(fd_);
}

void MemoryFile::write(const std::uint8_t* data, std::size_t size) {
  if (::ftruncate(fd_, 0) != 0) {
    std::fprintf(stderr, "fuzz: ftruncate: %s\n", std::strerror(errno));
    std::abort();
  }
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      std::fprintf(stderr, "fuzz: pwrite: %s\n", std::strerror(errno));
      std::abort();
    }
    done += static_cast<std::size_t>(n);
  }
}

ScratchDir::ScratchDir() : path_(makeTempDir()) {}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

void writeFile(const std::string& path, const void* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
    std::fprintf(stderr, "fuzz: cannot write %s: %s\n", path.c_str(), std::strerror(errno));
    std::abort();
  }
}

}  // namespace tessera::fuzz
