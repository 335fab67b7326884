// Buffered front-to-back file reading for the mesh readers: 1 MiB chunks with
// fread, lines split in place (copied only when one straddles two chunks).
// O(file size) time, O(buffer + longest line) memory.
#include "input/file_reader.h"

#include <sys/stat.h>
#include <algorithm>
#include <cerrno>
#include <cstring>

#include "input/mesh_reader.h"

namespace tessera {

namespace {
constexpr std::size_t kBufferBytes = std::size_t{1} << 20;
}

FileReader::FileReader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) {
    const int err = errno;
    throw InputError(path + ": cannot open: " + std::strerror(err));
  }
  struct stat st {};
  if (fstat(fileno(file_), &st) == 0) {
    if (S_ISDIR(st.st_mode)) {
      std::fclose(file_);
      file_ = nullptr;
      throw InputError(path + ": cannot read: " + std::strerror(EISDIR));
    }
    size_ = S_ISREG(st.st_mode) ? static_cast<std::uint64_t>(st.st_size) : ~std::uint64_t{0};
  } else {
    size_ = ~std::uint64_t{0};
  }
  capacity_ = size_ < kBufferBytes ? static_cast<std::size_t>(size_) + 1 : kBufferBytes;
  buffer_.reset(new char[capacity_]);
}

FileReader::~FileReader() {
  if (file_ != nullptr) std::fclose(file_);
}

bool FileReader::refill() {
  if (pos_ < end_) return true;
  buffer_offset_ += end_;
  pos_ = 0;
  end_ = std::fread(buffer_.get(), 1, capacity_, file_);
  if (end_ == 0 && std::ferror(file_)) {
    const int err = errno;
    throw InputError(path_ + ": byte " + std::to_string(buffer_offset_) + ": read error: " + std::strerror(err));
  }
  return end_ > 0;
}

bool FileReader::atEnd() { return !refill(); }

bool FileReader::readLine(std::string_view& out, std::size_t max_bytes) {
  long_line_.clear();
  bool any = false;
  while (refill()) {
    any = true;
    const char* start = buffer_.get() + pos_;
    const void* nl = std::memchr(start, '\n', end_ - pos_);
    if (nl != nullptr) {
      const std::size_t len = static_cast<const char*>(nl) - start;
      if (long_line_.size() + len > max_bytes) {
        throw InputError(path_ + ": line " + std::to_string(line_ + 1) + ": longer than " + std::to_string(max_bytes) +
                         " bytes (not a text line?)");
      }
      pos_ += len + 1;
      ++line_;
      if (long_line_.empty()) {
        out = std::string_view(start, len);
      } else {
        long_line_.append(start, len);
        out = long_line_;
      }
      if (!out.empty() && out.back() == '\r') out.remove_suffix(1);
      return true;
    }
    long_line_.append(start, end_ - pos_);
    pos_ = end_;
    if (long_line_.size() > max_bytes) {
      throw InputError(path_ + ": line " + std::to_string(line_ + 1) + ": longer than " + std::to_string(max_bytes) +
                       " bytes (not a text line?)");
    }
  }
  if (!any) return false;
  ++line_;
  out = long_line_;
  if (!out.empty() && out.back() == '\r') out.remove_suffix(1);
  return true;
}

std::size_t FileReader::read(void* out, std::size_t n) {
  char* dst = static_cast<char*>(out);
  std::size_t done = 0;
  while (done < n && refill()) {
    const std::size_t take = std::min(n - done, end_ - pos_);
    std::memcpy(dst + done, buffer_.get() + pos_, take);
    pos_ += take;
    done += take;
  }
  return done;
}

std::uint64_t FileReader::skip(std::uint64_t n) {
  std::uint64_t done = 0;
  while (done < n && refill()) {
    const std::uint64_t take = std::min<std::uint64_t>(n - done, end_ - pos_);
    pos_ += static_cast<std::size_t>(take);
    done += take;
  }
  return done;
}

}  // namespace tessera
