// Buffered, streaming access to an input file for the mesh readers: lines for
// text formats, raw bytes for binary ones, with the position (line number or
// byte offset) that error messages name. Private to input/.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

namespace tessera {

// Reads one file front to back through a fixed buffer (1 MiB): the whole file
// is never in memory. Opening failures throw InputError naming the path and
// strerror. One instance belongs to one thread.
class FileReader {
 public:
  explicit FileReader(const std::string& path);
  ~FileReader();
  FileReader(const FileReader&) = delete;
  FileReader& operator=(const FileReader&) = delete;

  const std::string& path() const { return path_; }
  // Size of the file in bytes, as it was when opened; the largest uint64 for
  // a file that is not a regular file (a pipe), whose size is not known.
  std::uint64_t size() const { return size_; }
  // Offset of the next byte that read()/readLine() will return.
  std::uint64_t offset() const { return buffer_offset_ + pos_; }
  // Number of lines readLine() has returned so far (the current line number).
  std::uint64_t line() const { return line_; }

  // Next line without its "\n" or "\r\n"; false at end of file. The view stays
  // valid until the next call on this reader. A last line without a newline
  // is still returned. A line longer than `max_bytes` throws InputError
  // naming the line (so garbage without newlines is not buffered whole).
  bool readLine(std::string_view& out, std::size_t max_bytes = kDefaultMaxLineBytes);

  static constexpr std::size_t kDefaultMaxLineBytes = std::size_t{64} << 20;

  // Copies `n` bytes to `out`; returns the number copied, less than `n` only
  // at end of file.
  std::size_t read(void* out, std::size_t n);
  // Skips up to `n` bytes; returns the number skipped.
  std::uint64_t skip(std::uint64_t n);
  // Whether any byte is left to read.
  bool atEnd();

 private:
  bool refill();  // false when no byte is left

  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t size_ = 0;
  std::unique_ptr<char[]> buffer_;  // not zero-filled: small files stay cheap
  std::size_t capacity_ = 0;
  std::size_t pos_ = 0;              // next unread byte in buffer_
  std::size_t end_ = 0;              // bytes valid in buffer_
  std::uint64_t buffer_offset_ = 0;  // file offset of buffer_[0]
  std::uint64_t line_ = 0;
  std::string long_line_;  // a line that spans buffer refills
};

}  // namespace tessera
