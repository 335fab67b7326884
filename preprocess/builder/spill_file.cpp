// Spill files (spill_file.h): fixed-size triangle records, buffered POSIX
// writes and batched reads. Cost: O(bytes), one copy.
#include "preprocess/builder/spill_file.h"

#include <algorithm>
#include <cassert>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace tessera::builder {
namespace {

std::string sysError(const std::string& path, const char* what) {
  return path + ": " + what + ": " + std::strerror(errno);
}

template <typename T>
void put(std::vector<std::uint8_t>& out, const T& v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}

}  // namespace

void encodeRecords(const TriangleBatch& batch, const SpillLayout& layout, std::vector<std::uint8_t>& out) {
  const std::size_t n = batch.triangleCount();
  assert(!layout.normals || batch.normals.size() == 3 * n);
  assert(!layout.colors || batch.colors.size() == 3 * n);
  out.reserve(out.size() + n * layout.recordBytes());
  for (std::size_t t = 0; t < n; ++t) {
    for (int c = 0; c < 3; ++c) put(out, batch.corners[3 * t + c]);
    if (layout.normals) {
      for (int c = 0; c < 3; ++c) put(out, batch.normals[3 * t + c]);
    }
    if (layout.colors) {
      for (int c = 0; c < 3; ++c) put(out, batch.colors[3 * t + c]);
    }
  }
}

void decodeRecords(const std::uint8_t* data, std::size_t count, const SpillLayout& layout, Mesh& soup) {
  const std::size_t rb = layout.recordBytes();
  for (std::size_t t = 0; t < count; ++t) {
    const std::uint8_t* r = data + t * rb;
    for (int c = 0; c < 3; ++c) {
      glm::dvec3 p;
      std::memcpy(&p, r + 24 * c, 24);
      soup.indices.push_back(static_cast<std::uint32_t>(soup.positions.size()));
      soup.positions.push_back(p);
    }
    std::size_t at = 72;
    if (layout.normals) {
      for (int c = 0; c < 3; ++c) {
        glm::vec3 nrm;
        std::memcpy(&nrm, r + at + 12 * c, 12);
        soup.normals.push_back(nrm);
      }
      at += 36;
    }
    if (layout.colors) {
      for (int c = 0; c < 3; ++c) {
        Rgba8 col;
        std::memcpy(&col, r + at + 4 * c, 4);
        soup.colors.push_back(col);
      }
    }
  }
}

void recordGeometry(const std::uint8_t* record, glm::dvec3& centroid, Box3& box) {
  glm::dvec3 p[3];
  std::memcpy(p, record, 72);
  box = Box3{};
  for (const glm::dvec3& q : p) box.extend(q);
  centroid = (p[0] + p[1] + p[2]) / 3.0;
}

SpillWriter::~SpillWriter() {
  if (fd_ >= 0) ::close(fd_);
}

bool SpillWriter::open(const std::string& path, std::size_t buffer_bytes, std::string& error) {
  assert(fd_ < 0);
  path_ = path;
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd_ < 0) {
    error = sysError(path, "create spill file");
    return false;
  }
  buffer_.resize(std::max<std::size_t>(buffer_bytes, 4096));
  used_ = 0;
  return true;
}

bool SpillWriter::flush(std::string& error) {
  const std::uint8_t* p = buffer_.data();
  std::size_t left = used_;
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error = sysError(path_, "write spill file");
      return false;
    }
    p += n, left -= static_cast<std::size_t>(n);
  }
  used_ = 0;
  return true;
}

bool SpillWriter::append(const std::uint8_t* data, std::size_t bytes, std::string& error) {
  assert(fd_ >= 0);
  while (bytes > 0) {
    if (used_ == buffer_.size() && !flush(error)) return false;
    const std::size_t n = std::min(bytes, buffer_.size() - used_);
    std::memcpy(buffer_.data() + used_, data, n);
    used_ += n, data += n, bytes -= n;
  }
  return true;
}

bool SpillWriter::close(std::string& error) {
  if (fd_ < 0) return true;
  bool ok = flush(error);
  if (::close(fd_) != 0 && ok) ok = false, error = sysError(path_, "close spill file");
  fd_ = -1;
  buffer_ = {};
  return ok;
}

SpillReader::~SpillReader() {
  if (fd_ >= 0) ::close(fd_);
}

bool SpillReader::open(const std::string& path, std::size_t record_bytes, std::string& error) {
  assert(fd_ < 0 && record_bytes > 0);
  path_ = path;
  record_bytes_ = record_bytes;
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) {
    error = sysError(path, "open spill file");
    return false;
  }
  struct stat st {};
  if (::fstat(fd_, &st) != 0) {
    error = sysError(path, "stat spill file");
    return false;
  }
  left_bytes_ = static_cast<std::uint64_t>(st.st_size);
  ::posix_fadvise(fd_, 0, 0, POSIX_FADV_SEQUENTIAL);
  return true;
}

long long SpillReader::read(std::vector<std::uint8_t>& out, std::size_t max_records, std::string& error) {
  assert(fd_ >= 0);
  // Sized by what is left, so a small file does not zero a whole batch.
  out.resize(static_cast<std::size_t>(std::min<std::uint64_t>(max_records * record_bytes_, left_bytes_)));
  std::size_t got = 0;
  while (got < out.size()) {
    const ssize_t n = ::read(fd_, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      error = sysError(path_, "read spill file");
      return -1;
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got % record_bytes_ != 0) {
    error = path_ + ": spill file ends inside a record (byte " + std::to_string(got) + " of a batch)";
    return -1;
  }
  out.resize(got);
  left_bytes_ -= std::min<std::uint64_t>(left_bytes_, got);
  return static_cast<long long>(got / record_bytes_);
}

TempDirectory::~TempDirectory() {
  if (!path_.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
}

bool TempDirectory::create(const std::string& path, std::string& error) {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
  if (!std::filesystem::create_directories(path, ec)) {
    error = path + ": cannot create the spill directory: " + ec.message();
    return false;
  }
  path_ = path;
  return true;
}

}  // namespace tessera::builder
