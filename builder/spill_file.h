// Spill files of the out-of-core partition: one or more per octree cell, in
// a temporary directory beside the output, holding the cell's triangles as
// fixed-size binary records (native little-endian, never kept):
//
//   f32[3] x 3   corners, metres, relative to the build's spill origin (a
//                double-precision point near the data: the first corner read)
//   s16[2] x 3   corner normals, octahedral snorm16 (only when the input has normals)
//   u8[4]  x 3   corner colours RGBA8  (only when the input has colours)
//
// So the plant costs 60 bytes a triangle (f64 corners and f32 normals took
// 120). Precision: a corner is rounded once, to float relative to the
// origin, i.e. within 6e-8 of its distance from the origin; every box and
// every later step works on the decoded values (origin + float, in double),
// so boxes contain their geometry exactly. The payload's 16-bit quantization
// to the node box is coarser than that rounding for every node larger than
// 1/256 of the model's extent; the normals' 16 bits are finer than the
// payload's 8. Writers buffer `buffer_bytes`; memory is bounded by the open
// writers' buffers and the read batch.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "common/mesh.h"
#include "input/triangle_source.h"

namespace tessera::builder {

struct SpillLayout {
  bool normals = false;
  bool colors = false;
  glm::dvec3 origin{0.0};  // what corners are stored relative to
  static constexpr std::size_t kMaxRecordBytes = 36 + 12 + 12;
  std::size_t recordBytes() const { return 36 + (normals ? 12 : 0) + (colors ? 12 : 0); }
};

// Appends the records of `batch` (which must have normals/colours iff the
// layout does) to `out`.
void encodeRecords(const TriangleBatch& batch, const SpillLayout& layout, std::vector<std::uint8_t>& out);
// Appends `count` records as an unindexed soup (3 vertices per triangle,
// indices continuing from the soup's vertex count) to `soup`.
void decodeRecords(const std::uint8_t* data, std::size_t count, const SpillLayout& layout, Mesh& soup);
// Centroid and box of one record's decoded corners. Inline: the partition
// calls it once per triangle and pass. The box's min and max are taken on
// the floats, then decoded: origin + x rounds monotonically in x, so that is
// the box of the decoded corners, bit for bit.
inline void recordGeometry(const std::uint8_t* record, const SpillLayout& layout, glm::dvec3& centroid, Box3& box) {
  float xyz[9];
  std::memcpy(xyz, record, 36);
  // Minima and maxima by value (std::min's rule, b < a ? b : a), which
  // compile to minss/maxss instead of a branch on the data.
  const auto lower = [](float a, float b) { return b < a ? b : a; };
  const auto upper = [](float a, float b) { return a < b ? b : a; };
  for (int a = 0; a < 3; ++a) {
    const float f0 = xyz[a], f1 = xyz[3 + a], f2 = xyz[6 + a];
    const double o = layout.origin[a];
    box.min[a] = o + static_cast<double>(lower(lower(f0, f1), f2));
    box.max[a] = o + static_cast<double>(upper(upper(f0, f1), f2));
    centroid[a] = ((o + static_cast<double>(f0)) + (o + static_cast<double>(f1)) + (o + static_cast<double>(f2))) / 3.0;
  }
}

class SpillWriter {
 public:
  SpillWriter() = default;
  ~SpillWriter();  // closes without reporting errors; call close() to see them
  SpillWriter(const SpillWriter&) = delete;
  SpillWriter& operator=(const SpillWriter&) = delete;

  bool open(const std::string& path, std::size_t buffer_bytes, std::string& error);
  bool append(const std::uint8_t* data, std::size_t bytes, std::string& error);
  bool close(std::string& error);
  bool isOpen() const { return fd_ >= 0; }

 private:
  bool flush(std::string& error);
  int fd_ = -1;
  std::string path_;
  std::vector<std::uint8_t> buffer_;
  std::size_t used_ = 0;
};

// One stream of records cut into files of `records_per_file` records,
// written by several threads at once: write() puts records at their place
// in the stream (record i goes to file i / records_per_file), so the files
// hold the stream in order whichever thread writes which part. Each write
// is one pwrite per file it touches; a file is closed once it is full.
class SpillSegments {
 public:
  SpillSegments(std::size_t record_bytes, std::uint64_t records_per_file, std::function<std::string()> new_path);
  ~SpillSegments();  // closes without reporting errors
  SpillSegments(const SpillSegments&) = delete;
  SpillSegments& operator=(const SpillSegments&) = delete;

  // Records [first, first + count) of the stream, from `data`. Thread-safe;
  // no two calls may write the same records.
  bool write(std::uint64_t first, const std::uint8_t* data, std::size_t count, std::string& error);
  // Closes the files still open. The paths, in stream order, of the files
  // written so far: a stream with a gap (records never written) is an error.
  bool close(std::vector<std::string>& paths, std::string& error);

 private:
  struct File {
    std::string path;
    int fd = -1;
    std::uint64_t written = 0;  // records
  };
  bool closeFile(File& f, std::string& error);
  const std::size_t record_bytes_;
  const std::uint64_t records_per_file_;
  std::function<std::string()> new_path_;
  std::mutex mutex_;
  std::vector<File> files_;
};

class SpillReader {
 public:
  SpillReader() = default;
  ~SpillReader();
  SpillReader(const SpillReader&) = delete;
  SpillReader& operator=(const SpillReader&) = delete;

  bool open(const std::string& path, std::size_t record_bytes, std::string& error);
  // Replaces `out` with up to `max_records` whole records; returns their
  // count (0 at the end), or -1 with `error` set.
  long long read(std::vector<std::uint8_t>& out, std::size_t max_records, std::string& error);
  // The same into `out`, which has room for min(`max_records` records,
  // bytesLeft()) bytes; a file that ends inside a record is an error.
  long long read(std::uint8_t* out, std::size_t max_records, std::string& error);
  // Bytes not yet returned by read() (the file's size at open() less them).
  std::uint64_t bytesLeft() const { return left_bytes_; }

 private:
  int fd_ = -1;
  std::string path_;
  std::size_t record_bytes_ = 0;
  std::uint64_t left_bytes_ = 0;  // file size at open() minus what read() returned
};

// A directory that removes itself, and everything in it, when destroyed.
class TempDirectory {
 public:
  TempDirectory() = default;
  ~TempDirectory();
  TempDirectory(const TempDirectory&) = delete;
  TempDirectory& operator=(const TempDirectory&) = delete;
  // Creates `path`, which must not exist (so a user's directory is never
  // emptied), unless `replace_stale`: the builder's own default name, left
  // by a killed build of a process with the same pid.
  bool create(const std::string& path, bool replace_stale, std::string& error);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace tessera::builder
