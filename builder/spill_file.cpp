// Spill files (spill_file.h): fixed-size triangle records, buffered POSIX
// writes and batched reads. Cost: O(bytes), one copy.
#include "builder/spill_file.h"

#include <algorithm>
#include <cassert>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include <glm/common.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dataset/payload_codec.h"

namespace tessera::builder {
namespace {

std::string sysError(const std::string& path, const char* what) {
  return path + ": " + what + ": " + std::strerror(errno);
}

}  // namespace

void encodeRecords(const TriangleBatch& batch, const SpillLayout& layout, std::vector<std::uint8_t>& out) {
  const std::size_t n = batch.triangleCount();
  assert(!layout.normals || batch.normals.size() == 3 * n);
  assert(!layout.colors || batch.colors.size() == 3 * n);
  const std::size_t rb = layout.recordBytes();
  const std::size_t at = out.size();
  out.resize(at + n * rb);
  std::uint8_t* r = out.data() + at;
  for (std::size_t t = 0; t < n; ++t, r += rb) {
    float xyz[9];
    for (int c = 0; c < 3; ++c) {
      const glm::dvec3 p = batch.corners[3 * t + c] - layout.origin;
      xyz[3 * c] = static_cast<float>(p.x), xyz[3 * c + 1] = static_cast<float>(p.y),
              xyz[3 * c + 2] = static_cast<float>(p.z);
    }
    std::memcpy(r, xyz, 36);
    std::size_t o = 36;
    if (layout.normals) {
      std::int16_t oct[6];
      for (int c = 0; c < 3; ++c) {
        std::int32_t x = 0, y = 0;
        dataset::octEncode(batch.normals[3 * t + c], 16, x, y);
        oct[2 * c] = static_cast<std::int16_t>(x), oct[2 * c + 1] = static_cast<std::int16_t>(y);
      }
      std::memcpy(r + o, oct, 12);
      o += 12;
    }
    if (layout.colors) std::memcpy(r + o, &batch.colors[3 * t], 12);
  }
}

void decodeRecords(const std::uint8_t* data, std::size_t count, const SpillLayout& layout, Mesh& soup) {
  const std::size_t rb = layout.recordBytes();
  const std::size_t v0 = soup.positions.size();
  soup.positions.resize(v0 + 3 * count);
  soup.indices.resize(v0 + 3 * count);
  if (layout.normals) soup.normals.resize(v0 + 3 * count);
  if (layout.colors) soup.colors.resize(v0 + 3 * count);
  for (std::size_t t = 0; t < count; ++t) {
    const std::uint8_t* r = data + t * rb;
    float xyz[9];
    std::memcpy(xyz, r, 36);
    for (int c = 0; c < 3; ++c) {
      const std::size_t v = v0 + 3 * t + c;
      soup.indices[v] = static_cast<std::uint32_t>(v);
      soup.positions[v] = layout.origin + glm::dvec3(xyz[3 * c], xyz[3 * c + 1], xyz[3 * c + 2]);
    }
    std::size_t o = 36;
    if (layout.normals) {
      std::int16_t oct[6];
      std::memcpy(oct, r + o, 12);
      for (int c = 0; c < 3; ++c) soup.normals[v0 + 3 * t + c] = dataset::octDecode(oct[2 * c], oct[2 * c + 1], 16);
      o += 12;
    }
    if (layout.colors) std::memcpy(&soup.colors[v0 + 3 * t], r + o, 12);
  }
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

SpillSegments::SpillSegments(std::size_t record_bytes, std::uint64_t records_per_file,
                             std::function<std::string()> new_path)
    : record_bytes_(record_bytes), records_per_file_(records_per_file), new_path_(std::move(new_path)) {
  assert(record_bytes > 0 && records_per_file > 0);
}

SpillSegments::~SpillSegments() {
  for (File& f : files_) {
    if (f.fd >= 0) ::close(f.fd);
  }
}

bool SpillSegments::closeFile(File& f, std::string& error) {
  const int fd = f.fd;
  f.fd = -1;
  if (fd >= 0 && ::close(fd) != 0) {
    error = sysError(f.path, "close spill file");
    return false;
  }
  return true;
}

bool SpillSegments::write(std::uint64_t first, const std::uint8_t* data, std::size_t count, std::string& error) {
  while (count > 0) {
    const std::uint64_t index = first / records_per_file_, at = first % records_per_file_;
    const std::size_t take = static_cast<std::size_t>(std::min<std::uint64_t>(count, records_per_file_ - at));
    int fd = -1;
    std::string path;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (files_.size() <= index) files_.resize(index + 1);
      File& f = files_[index];
      if (f.path.empty()) {
        f.path = new_path_();
        f.fd = ::open(f.path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
        if (f.fd < 0) {
          error = sysError(f.path, "create spill file");
          return false;
        }
      }
      fd = f.fd, path = f.path;
    }
    const std::uint8_t* p = data;
    std::size_t left = take * record_bytes_;
    auto offset = static_cast<off_t>(at * record_bytes_);
    while (left > 0) {
      const ssize_t n = ::pwrite(fd, p, left, offset);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        error = sysError(path, "write spill file");
        return false;
      }
      p += n, left -= static_cast<std::size_t>(n), offset += n;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      File& f = files_[index];
      f.written += take;
      if (f.written == records_per_file_ && !closeFile(f, error)) return false;
    }
    first += take, data += take * record_bytes_, count -= take;
  }
  return true;
}

bool SpillSegments::close(std::vector<std::string>& paths, std::string& error) {
  std::lock_guard<std::mutex> lock(mutex_);
  paths.clear();
  bool ok = true;
  for (std::size_t i = 0; i < files_.size(); ++i) {
    File& f = files_[i];
    if (!closeFile(f, error)) ok = false;
    if (ok && (f.path.empty() || (i + 1 < files_.size() && f.written != records_per_file_))) {
      error = (f.path.empty() ? "spill file " + std::to_string(i) : f.path) +
              ": records of the stream were never written (" + std::to_string(f.written) + " of " +
              std::to_string(records_per_file_) + ")";
      ok = false;
    }
    paths.push_back(f.path);
  }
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
  // Sized by what is left, so a small file does not zero a whole batch.
  out.resize(static_cast<std::size_t>(std::min<std::uint64_t>(max_records * record_bytes_, left_bytes_)));
  const long long n = read(out.data(), max_records, error);  // reads out.size() bytes, a torn record included
  out.resize(n > 0 ? static_cast<std::size_t>(n) * record_bytes_ : 0);
  return n;
}

long long SpillReader::read(std::uint8_t* out, std::size_t max_records, std::string& error) {
  assert(fd_ >= 0);
  const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(max_records * record_bytes_, left_bytes_));
  std::size_t got = 0;
  while (got < want) {
    const ssize_t n = ::read(fd_, out + got, want - got);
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
  left_bytes_ -= std::min<std::uint64_t>(left_bytes_, got);
  return static_cast<long long>(got / record_bytes_);
}

TempDirectory::~TempDirectory() {
  if (!path_.empty()) {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
}

bool TempDirectory::create(const std::string& path, bool replace_stale, std::string& error) {
  std::error_code ec;
  if (replace_stale) {
    std::filesystem::remove_all(path, ec);
  } else if (std::filesystem::exists(path, ec)) {
    error = path +
            ": already exists; the spill directory must be a new path (it is created, then removed with "
            "everything in it)";
    return false;
  }
  if (!std::filesystem::create_directories(path, ec)) {
    error = path + ": cannot create the spill directory: " + ec.message();
    return false;
  }
  path_ = path;
  return true;
}

}  // namespace tessera::builder
