// Dataset reader (dataset_reader.h): loads the hierarchy file whole and
// validates it, checks every pack file against the hierarchy's pack table,
// and serves payload byte ranges with pread. Cost: O(hierarchy bytes) to
// open, O(payload bytes) per level.
#include "dataset/dataset_reader.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dataset/byte_io.h"

namespace tessera::dataset {
namespace {

// The largest hierarchy file the limits allow.
const std::uint64_t kMaxHierarchyBytes = nodeRecordOffset(kMaxPacks, kMaxNodes) + kTrailerBytes;

std::string sysError(const std::string& path, const std::string& what) {
  return path + ": " + what + ": " + std::strerror(errno);
}

bool preadAll(int fd, std::uint8_t* p, std::size_t size, std::uint64_t offset) {
  while (size > 0) {
    const ssize_t n = ::pread(fd, p, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n, size -= static_cast<std::size_t>(n), offset += static_cast<std::uint64_t>(n);
  }
  return true;
}

std::string datasetDirOf(const Hierarchy& h) {
  const std::filesystem::path p(h.source);
  return p.has_parent_path() ? p.parent_path().string() : std::string(".");
}

}  // namespace

DatasetReader::~DatasetReader() { close(); }

void DatasetReader::close() {
  for (int fd : pack_fds_) ::close(fd);
  pack_fds_.clear();
  hierarchy_ = Hierarchy{};
  dir_.clear();
}

bool DatasetReader::open(const std::string& dir, std::string& error) {
  close();
  std::string clean = dir;
  while (clean.size() > 1 && clean.back() == '/') clean.pop_back();
  const std::string name = clean + "/hierarchy.tsh";
  const int fd = ::open(name.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    error = sysError(name, "cannot open") + " (not a dataset directory, or an unfinished build?)";
    return false;
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    error = name + ": not a regular file";
    ::close(fd);
    return false;
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > kMaxHierarchyBytes) {
    error = name + ": byte 0: file of " + std::to_string(size) + " bytes exceeds the largest valid hierarchy (" +
            std::to_string(kMaxHierarchyBytes) + " bytes)";
    ::close(fd);
    return false;
  }
  std::vector<std::uint8_t> bytes(size);
  const bool read_ok = preadAll(fd, bytes.data(), bytes.size(), 0);
  ::close(fd);
  if (!read_ok) {
    error = sysError(name, "read");
    return false;
  }
  Hierarchy h;
  if (!decodeHierarchy(bytes.data(), bytes.size(), name, h, error)) return false;

  std::vector<int> fds;
  const auto fail = [&](std::string why) {
    for (int f : fds) ::close(f);
    error = std::move(why);
    return false;
  };
  for (std::uint32_t k = 0; k < h.pack_bytes.size(); ++k) {
    const std::string path = clean + "/" + packFileName(k);
    const int pfd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (pfd < 0)
      return fail(sysError(path, "cannot open") + " (hierarchy.tsh lists " + std::to_string(h.pack_bytes.size()) +
                  " packs)");
    fds.push_back(pfd);
    struct stat ps {};
    if (::fstat(pfd, &ps) != 0 || !S_ISREG(ps.st_mode)) return fail(path + ": not a regular file");
    if (static_cast<std::uint64_t>(ps.st_size) != h.pack_bytes[k]) {
      return fail(path + ": byte " + std::to_string(std::min<std::uint64_t>(ps.st_size, h.pack_bytes[k])) +
                  ": file is " + std::to_string(ps.st_size) + " bytes, hierarchy.tsh says " +
                  std::to_string(h.pack_bytes[k]) + " (truncated or replaced?)");
    }
    std::uint8_t header[kPackHeaderBytes];
    if (!preadAll(pfd, header, sizeof header, 0)) return fail(sysError(path, "read"));
    const auto magic = detail::load<std::uint32_t>(header, 0);
    const auto version = detail::load<std::uint16_t>(header, 4);
    const auto index = detail::load<std::uint32_t>(header, 8);
    if (magic != kPackMagic) return fail(path + ": byte 0: bad magic, expected \"TSDP\"");
    if (version != kFormatVersion) {
      return fail(path + ": byte 4: format version " + std::to_string(version) + ", expected " +
                  std::to_string(kFormatVersion));
    }
    if (index != k) {
      return fail(path + ": byte 8: pack header says pack " + std::to_string(index) + " (file renamed or copied?)");
    }
  }
  dir_ = clean;
  hierarchy_ = std::move(h);
  pack_fds_ = std::move(fds);
  return true;
}

bool DatasetReader::readLevel(std::uint32_t node, std::uint32_t level, std::vector<std::uint8_t>& raw,
                              std::string& error) const {
  const Hierarchy& h = hierarchy_;
  if (node >= h.nodes.size() || level >= h.nodes[node].level_count) {
    error = h.source + ": node " + std::to_string(node) + " level " + std::to_string(level) + " does not exist";
    return false;
  }
  const LevelRecord& l = h.nodes[node].levels[level];
  raw.resize(l.length);
  if (!preadAll(pack_fds_[l.pack], raw.data(), raw.size(), l.offset)) {
    error = sysError(dir_ + "/" + packFileName(l.pack), "byte " + std::to_string(l.offset) + ": node " +
                                                            std::to_string(node) + " level " + std::to_string(level) +
                                                            ": read of " + std::to_string(l.length) + " bytes");
    return false;
  }
  return true;
}

bool readDatasetFlags(const std::string& dir, std::uint16_t& flags) {
  std::FILE* f = std::fopen((dir + "/hierarchy.tsh").c_str(), "rb");
  if (f == nullptr) return false;
  std::uint8_t header[8];
  const bool read = std::fread(header, 1, sizeof header, f) == sizeof header;
  std::fclose(f);
  if (!read || detail::load<std::uint32_t>(header, 0) != kHierarchyMagic) return false;
  flags = detail::load<std::uint16_t>(header, 6);
  return true;
}

bool DatasetReader::loadLevel(std::uint32_t node, std::uint32_t level, NodeGeometry& out, std::string& error) const {
  std::vector<std::uint8_t> raw;
  return readLevel(node, level, raw, error) && decodeLevel(hierarchy_, node, level, raw.data(), raw.size(), out, error);
}

namespace {

// Where a level's payload is and whether its bytes are the stored ones: the
// message prefix of what follows, "<pack>: byte <offset>: node N level L: ".
bool checkStored(const Hierarchy& h, std::uint32_t node, std::uint32_t level, const std::uint8_t* data,
                 std::size_t size, std::string& prefix, std::string& error) {
  if (node >= h.nodes.size() || level >= h.nodes[node].level_count) {
    error = h.source + ": node " + std::to_string(node) + " level " + std::to_string(level) + " does not exist";
    return false;
  }
  const LevelRecord& l = h.nodes[node].levels[level];
  prefix = datasetDirOf(h) + "/" + packFileName(l.pack) + ": byte " + std::to_string(l.offset) + ": node " +
           std::to_string(node) + " level " + std::to_string(level) + ": ";
  if (size != l.length) {
    error = prefix + "got " + std::to_string(size) + " bytes, the hierarchy says " + std::to_string(l.length);
    return false;
  }
  const std::uint64_t sum = checksum64(data, size);
  if (sum != l.checksum) {
    char buf[80];
    std::snprintf(buf, sizeof buf, "checksum mismatch: XXH64 %016llx, the hierarchy says %016llx",
                  static_cast<unsigned long long>(sum), static_cast<unsigned long long>(l.checksum));
    error = prefix + buf + " (corrupt payload)";
    return false;
  }
  return true;
}

}  // namespace

bool DatasetReader::decodeLevel(const Hierarchy& h, std::uint32_t node, std::uint32_t level, const std::uint8_t* data,
                                std::size_t size, NodeGeometry& out, std::string& error) {
  std::string prefix;
  if (!checkStored(h, node, level, data, size, prefix, error)) return false;
  if (h.isPoints()) {
    error = prefix + "a point dataset's level holds points, not triangles";
    return false;
  }
  const NodeRecord& n = h.nodes[node];
  const LevelRecord& l = n.levels[level];
  PayloadExpectation expect;
  expect.box = n.box;
  expect.origin = n.origin;
  expect.vertex_count = l.vertex_count;
  expect.triangle_count = l.triangle_count;
  expect.has_normals = h.hasNormals();
  expect.has_colors = h.hasColors();
  std::string why;
  if (!decodePayload(data, size, expect, out, why)) {
    error = prefix + why;
    return false;
  }
  return true;
}

bool DatasetReader::loadPointLevel(std::uint32_t node, std::uint32_t level, NodePoints& out, std::string& error) const {
  std::vector<std::uint8_t> raw;
  return readLevel(node, level, raw, error) &&
         decodePointLevel(hierarchy_, node, level, raw.data(), raw.size(), out, error);
}

bool DatasetReader::decodePointLevel(const Hierarchy& h, std::uint32_t node, std::uint32_t level,
                                     const std::uint8_t* data, std::size_t size, NodePoints& out, std::string& error) {
  std::string prefix;
  if (!checkStored(h, node, level, data, size, prefix, error)) return false;
  if (!h.isPoints()) {
    error = prefix + "a triangle dataset's level holds triangles, not points";
    return false;
  }
  const NodeRecord& n = h.nodes[node];
  PointExpectation expect;
  expect.box = n.box;
  expect.origin = n.origin;
  expect.point_count = n.levels[level].vertex_count;
  expect.has_normals = h.hasNormals();
  expect.has_colors = h.hasColors();
  expect.has_scalars = h.hasScalars();
  std::string why;
  if (!decodePointPayload(data, size, expect, out, why)) {
    error = prefix + why;
    return false;
  }
  return true;
}

}  // namespace tessera::dataset
