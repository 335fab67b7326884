// Dataset writer (dataset_writer.h): encodes levels into pack files as they
// arrive, keeps the node records in memory, and at finish() orders the nodes
// breadth-first, writes the hierarchy and the manifest, fsyncs and renames the
// temporary directory into place (renameat2 RENAME_NOREPLACE or
// RENAME_EXCHANGE, so publishing is one atomic step). Cost: O(payload bytes).
#include "dataset/dataset_writer.h"

#include <algorithm>
#include <cassert>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dataset/byte_io.h"

namespace tessera::dataset {
namespace fs = std::filesystem;
namespace {

std::string sysError(const std::string& path, const char* what) {
  return path + ": " + what + ": " + std::strerror(errno);
}

bool writeAll(int fd, const void* data, std::size_t size) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n, size -= static_cast<std::size_t>(n);
  }
  return true;
}

bool fsyncPath(const std::string& path, std::string& error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    error = sysError(path, "open for fsync");
    return false;
  }
  const bool ok = ::fsync(fd) == 0;
  if (!ok) error = sysError(path, "fsync");
  ::close(fd);
  return ok;
}

nlohmann::json boxJson(const Box3& b) {
  return {{"min", {b.min.x, b.min.y, b.min.z}}, {"max", {b.max.x, b.max.y, b.max.z}}};
}

}  // namespace

DatasetWriter::~DatasetWriter() {
  if (open_) abort();
}

bool DatasetWriter::open(const std::string& dir, const WriterOptions& options, std::string& error) {
  if (open_) abort();
  if (options.normal_bits != 8 && options.normal_bits != 16) {
    error = "normal_bits must be 8 or 16, not " + std::to_string(options.normal_bits);
    return false;
  }
  if (options.payload_alignment == 0 || (options.payload_alignment & (options.payload_alignment - 1)) != 0) {
    error = "payload_alignment must be a power of two, not " + std::to_string(options.payload_alignment);
    return false;
  }
  std::error_code ec;
  std::string clean = dir;
  while (clean.size() > 1 && clean.back() == '/') clean.pop_back();
  if (fs::exists(clean, ec) && !options.overwrite) {
    error = clean + ": already exists (choose another name, or overwrite)";
    return false;
  }
  dir_ = clean;
  temp_dir_ = clean + ".partial-" + std::to_string(::getpid());
  fs::remove_all(temp_dir_, ec);
  if (!fs::create_directories(temp_dir_ + "/packs", ec)) {
    error = temp_dir_ + ": cannot create: " + ec.message();
    return false;
  }
  options_ = options;
  nodes_.clear();
  have_scalars_ = false;
  scalar_min_ = scalar_max_ = 0.0f;
  pack_bytes_.clear();
  file_index_.clear();
  pack_fd_ = -1;
  failed_ = false;
  write_cells_ = false;
  open_ = true;
  return true;
}

NodeId DatasetWriter::addNode(NodeId parent, const Box3& box) {
  assert(open_);
  assert((parent == kNoNode) == nodes_.empty() && "the root comes first, and only once");
  assert(parent == kNoNode || parent < nodes_.size());
  const NodeId id = static_cast<NodeId>(nodes_.size());
  PendingNode& n = nodes_.emplace_back();
  n.record.box = box;
  n.record.origin = box.center();
  n.parent = parent;
  if (parent != kNoNode) nodes_[parent].children.push_back(id);
  return id;
}

void DatasetWriter::setNodeBox(NodeId node, const Box3& box) {
  assert(open_ && node < nodes_.size() && nodes_[node].record.level_count == 0);
  nodes_[node].record.box = box;
  nodes_[node].record.origin = box.center();
}

float DatasetWriter::childrenCoarsestError(NodeId node) const {
  assert(node < nodes_.size());
  float e = 0.f;
  for (NodeId c : nodes_[node].children) {
    const NodeRecord& r = nodes_[c].record;
    if (r.level_count > 0) e = std::max(e, r.levels[r.level_count - 1].error_m);
  }
  return e;
}

void DatasetWriter::setVisibility(NodeId node, const std::array<std::uint8_t, kVisibilitySamples>& coverage) {
  assert(node < nodes_.size());
  nodes_[node].record.visibility = coverage;
}

void DatasetWriter::setNormalCone(NodeId node, const glm::vec3& axis, float cos_half_angle) {
  assert(node < nodes_.size());
  nodes_[node].record.cone_axis = axis;
  nodes_[node].record.cone_cos = cos_half_angle;
}

void DatasetWriter::setCell(NodeId node, const OctreeCell& cell) {
  assert(node < nodes_.size());
  nodes_[node].cell = cell;
  nodes_[node].has_cell = true;
}

void DatasetWriter::setCellParameters(const CellBuildParameters& parameters) {
  write_cells_ = true;
  cell_parameters_ = parameters;
}

bool DatasetWriter::closePack(std::string& error) {
  if (pack_fd_ < 0) return true;
  const std::string path = temp_dir_ + "/" + packFileName(static_cast<std::uint32_t>(pack_bytes_.size() - 1));
  bool ok = ::fsync(pack_fd_) == 0;
  if (!ok) error = sysError(path, "fsync");
  if (::close(pack_fd_) != 0 && ok) ok = false, error = sysError(path, "close");
  pack_fd_ = -1;
  return ok;
}

bool DatasetWriter::appendPayload(const std::vector<std::uint8_t>& bytes, std::uint16_t& pack, std::uint64_t& offset,
                                  std::string& error) {
  const std::uint64_t align = options_.payload_alignment;
  const auto aligned = [&](std::uint64_t v) { return (v + align - 1) / align * align; };
  if (pack_fd_ >= 0) {
    const std::uint64_t start = aligned(pack_bytes_.back());
    if (start + bytes.size() > options_.pack_limit_bytes && pack_bytes_.back() > kPackHeaderBytes) {
      if (!closePack(error)) return false;
    }
  }
  if (pack_fd_ < 0) {
    if (pack_bytes_.size() >= kMaxPacks) {
      error = "more than " + std::to_string(kMaxPacks) + " packs; raise pack_limit_bytes";
      return false;
    }
    const auto index = static_cast<std::uint32_t>(pack_bytes_.size());
    const std::string path = temp_dir_ + "/" + packFileName(index);
    pack_fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (pack_fd_ < 0) {
      error = sysError(path, "create");
      return false;
    }
    std::vector<std::uint8_t> header;
    detail::ByteWriter w(header);
    w.put(kPackMagic), w.put(kFormatVersion), w.put(std::uint16_t{0}), w.put(index);
    w.putZeros(kPackHeaderBytes - header.size());
    if (!writeAll(pack_fd_, header.data(), header.size())) {
      error = sysError(path, "write");
      return false;
    }
    pack_bytes_.push_back(kPackHeaderBytes);
  }
  const std::uint64_t start = aligned(pack_bytes_.back());
  const std::vector<std::uint8_t> pad(start - pack_bytes_.back(), 0);
  const std::string path = temp_dir_ + "/" + packFileName(static_cast<std::uint32_t>(pack_bytes_.size() - 1));
  if (!writeAll(pack_fd_, pad.data(), pad.size()) || !writeAll(pack_fd_, bytes.data(), bytes.size())) {
    error = sysError(path, "write");
    return false;
  }
  pack = static_cast<std::uint16_t>(pack_bytes_.size() - 1);
  offset = start;
  pack_bytes_.back() = start + bytes.size();
  return true;
}

PayloadOptions DatasetWriter::payloadOptions() const {
  PayloadOptions po;
  po.keep_normals = options_.has_normals;
  po.keep_colors = options_.has_colors;
  po.normal_bits = options_.normal_bits;
  po.optimize_order = options_.optimize_order;
  po.compress = options_.compress;
  po.zstd_level = options_.zstd_level;
  return po;
}

bool DatasetWriter::addLevel(NodeId node, const MeshView& mesh, float error_m, std::string& error, LevelStats* stats) {
  assert(open_ && node < nodes_.size());
  EncodedPayload encoded;
  std::string why;
  if (!encodePayload(mesh, nodes_[node].record.box, payloadOptions(), encoded, why)) {
    error = "node " + std::to_string(node) + " level " + std::to_string(nodes_[node].record.level_count) + ": " + why;
    return false;
  }
  return addEncodedLevel(node, encoded, error_m, error, stats);
}

PointPayloadOptions DatasetWriter::pointPayloadOptions() const {
  PointPayloadOptions po;
  po.keep_normals = options_.has_normals;
  po.keep_colors = options_.has_colors;
  po.keep_scalars = options_.has_scalars;
  po.compress = options_.compress;
  po.zstd_level = options_.zstd_level;
  return po;
}

bool DatasetWriter::addPointLevel(NodeId node, const PointView& points, float error_m, std::string& error,
                                  LevelStats* stats) {
  assert(open_ && node < nodes_.size() && options_.points);
  EncodedPayload encoded;
  std::string why;
  if (!encodePointPayload(points, nodes_[node].record.box, pointPayloadOptions(), encoded, why)) {
    error = "node " + std::to_string(node) + " level " + std::to_string(nodes_[node].record.level_count) + ": " + why;
    return false;
  }
  if (options_.has_scalars) {
    for (std::size_t i = 0; i < points.count; ++i) noteScalar(points.scalars[i]);
  }
  return addEncodedLevel(node, encoded, error_m, error, stats);
}

void DatasetWriter::noteScalar(float value) {
  if (!std::isfinite(value)) return;
  if (!have_scalars_) {
    scalar_min_ = scalar_max_ = value;
    have_scalars_ = true;
  }
  scalar_min_ = std::min(scalar_min_, value);
  scalar_max_ = std::max(scalar_max_, value);
}

bool DatasetWriter::addEncodedLevel(NodeId node, const EncodedPayload& encoded, float error_m, std::string& error,
                                    LevelStats* stats) {
  assert(open_ && node < nodes_.size());
  if (failed_) {
    error = "the writer failed earlier; abort() and start again";
    return false;
  }
  NodeRecord& r = nodes_[node].record;
  const std::string where = "node " + std::to_string(node) + " level " + std::to_string(r.level_count) + ": ";
  if (r.level_count >= kMaxLevels) {
    error = where + "a node holds at most " + std::to_string(kMaxLevels) + " levels";
    return false;
  }
  if (!std::isfinite(error_m) || error_m < 0.0f ||
      (r.level_count > 0 && error_m < r.levels[r.level_count - 1].error_m)) {
    error = where + "error " + std::to_string(error_m) + " m must be finite, >= 0 and >= the finer level's";
    return false;
  }
  std::string why;
  if (encoded.bytes.size() > 0xffffffffu) {
    error = where + "payload exceeds 4 GiB";
    return false;
  }
  LevelRecord& l = r.levels[r.level_count];
  if (!appendPayload(encoded.bytes, l.pack, l.offset, why)) {
    failed_ = true;
    error = where + why;
    return false;
  }
  l.triangle_count = encoded.triangle_count;
  l.vertex_count = encoded.vertex_count;
  l.length = static_cast<std::uint32_t>(encoded.bytes.size());
  l.error_m = error_m;
  l.checksum = checksum64(encoded.bytes.data(), encoded.bytes.size());
  ++r.level_count;
  if (stats) *stats = {l.vertex_count, l.triangle_count, l.length};
  return true;
}

bool DatasetWriter::addStoredLevel(NodeId node, const LevelRecord& source, const std::vector<std::uint8_t>& bytes,
                                   std::string& error) {
  assert(open_ && node < nodes_.size());
  const std::string where =
      "node " + std::to_string(node) + " level " + std::to_string(nodes_[node].record.level_count) + ": ";
  if (bytes.size() != source.length || checksum64(bytes.data(), bytes.size()) != source.checksum) {
    error = where + "stored payload does not match its record (length or checksum)";
    return false;
  }
  if (bytes.size() < kPayloadHeaderBytes) {
    error = where + "stored payload is shorter than its header";
    return false;
  }
  const std::uint8_t flags = bytes[8];
  const bool normals = (flags & kPayloadNormals) != 0, colors = (flags & kPayloadColors) != 0;
  const bool normals16 = (flags & kPayloadNormals16) != 0;
  if (normals != options_.has_normals || colors != options_.has_colors ||
      (normals && normals16 != (options_.normal_bits == 16))) {
    error = where + "stored payload's attributes differ from this dataset's";
    return false;
  }
  EncodedPayload payload;
  payload.bytes = bytes;
  payload.vertex_count = source.vertex_count;
  payload.triangle_count = source.triangle_count;
  return addEncodedLevel(node, payload, source.error_m, error);
}

bool DatasetWriter::writeFile(const std::string& path, const void* data, std::size_t size, std::string& error) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    error = sysError(path, "create");
    return false;
  }
  bool ok = writeAll(fd, data, size);
  if (!ok) error = sysError(path, "write");
  if (ok && ::fsync(fd) != 0) ok = false, error = sysError(path, "fsync");
  if (::close(fd) != 0 && ok) ok = false, error = sysError(path, "close");
  return ok;
}

bool DatasetWriter::finish(std::string& error) {
  assert(open_);
  if (failed_) {
    error = "the writer failed earlier; nothing was published";
    return false;
  }
  if (nodes_.empty()) {
    error = dir_ + ": a dataset needs at least a root node";
    return false;
  }
  if (!closePack(error)) return false;

  // Breadth-first order: children contiguous, each after its parent.
  std::vector<NodeId> order{0};
  for (std::size_t i = 0; i < order.size(); ++i) {
    for (NodeId c : nodes_[order[i]].children) order.push_back(c);
  }
  assert(order.size() == nodes_.size());
  file_index_.assign(nodes_.size(), 0);
  for (std::size_t i = 0; i < order.size(); ++i) file_index_[order[i]] = static_cast<std::uint32_t>(i);

  Hierarchy h;
  h.flags =
      static_cast<std::uint16_t>((options_.has_normals ? kHasNormals : 0) | (options_.has_colors ? kHasColors : 0));
  if (options_.points) {
    h.flags |= kPoints | (options_.has_scalars ? kHasScalars : 0) | (options_.scattered ? kScattered : 0);
    if (options_.has_scalars && have_scalars_) h.scalar_min = scalar_min_, h.scalar_max = scalar_max_;
  }
  h.pack_bytes = pack_bytes_;
  h.nodes.resize(order.size());
  std::uint64_t first_free = 1;
  std::uint64_t level_total = 0, stored_bytes = 0, vertices_finest = 0;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const PendingNode& p = nodes_[order[i]];
    NodeRecord r = p.record;
    r.parent = p.parent == kNoNode ? kNoParent : file_index_[p.parent];
    r.depth = p.parent == kNoNode ? 0 : static_cast<std::uint8_t>(h.nodes[r.parent].depth + 1);
    if (p.parent != kNoNode && h.nodes[r.parent].depth == 255) {
      error = dir_ + ": node " + std::to_string(order[i]) + " is deeper than 255 levels";
      return false;
    }
    if (p.children.size() > kMaxChildren) {
      error = dir_ + ": node " + std::to_string(order[i]) + " has " + std::to_string(p.children.size()) +
              " children, at most " + std::to_string(kMaxChildren);
      return false;
    }
    r.child_count = static_cast<std::uint8_t>(p.children.size());
    r.first_child = p.children.empty() ? 0 : static_cast<std::uint32_t>(first_free);
    first_free += p.children.size();
    if (r.child_count == 0 && r.level_count > 0) {
      h.total_triangles += options_.points ? r.levels[0].vertex_count : r.levels[0].triangle_count;
      vertices_finest += r.levels[0].vertex_count;
    }
    level_total += r.level_count;
    for (std::size_t l = 0; l < r.level_count; ++l) stored_bytes += r.levels[l].length;
    h.nodes[i] = r;
  }
  h.bounds = h.nodes[0].box;

  const std::string name = temp_dir_ + "/hierarchy.tsh";
  if (!validateHierarchy(h, name, error)) return false;
  const std::vector<std::uint8_t> bytes = encodeHierarchy(h);
  if (!writeFile(name, bytes.data(), bytes.size(), error)) return false;

  std::uint64_t pack_total = 0;
  for (std::uint64_t b : pack_bytes_) pack_total += b;
  nlohmann::json manifest = {
      {"format", "tessera-dataset"},
      {"format_version", kFormatVersion},
      {"note", "informative only: readers take every offset and count from hierarchy.tsh"},
      {"nodes", h.nodes.size()},
      {"levels", level_total},
      {"packs", pack_bytes_.size()},
      {options_.points ? "points_finest" : "triangles_finest", h.total_triangles},
      {"vertices_finest", vertices_finest},
      {"payload_bytes", stored_bytes},
      {"pack_bytes", pack_total},
      {"hierarchy_bytes", bytes.size()},
      {"bounds_m", boxJson(h.bounds)},
      {"attributes", options_.points
                         ? nlohmann::json{{"normals", options_.has_normals},
                                          {"colors", options_.has_colors},
                                          {"scalar", options_.scalar_name},
                                          {"scalar_range", {h.scalar_min, h.scalar_max}},
                                          {"splats", options_.scattered ? "scattered" : "surface"}}
                         : nlohmann::json{{"normals", options_.has_normals}, {"colors", options_.has_colors}}},
      {"encoding",
       {{"normal_bits", options_.normal_bits},
        {"optimize_order", options_.optimize_order},
        {"zstd", options_.compress},
        {"zstd_level", options_.zstd_level},
        {"payload_alignment", options_.payload_alignment},
        {"pack_limit_bytes", options_.pack_limit_bytes}}},
      {"build_options", options_.build_options},
  };
  if (write_cells_) {
    OctreeCells cells;
    cells.parameters = cell_parameters_;
    cells.cells.resize(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
      if (!nodes_[order[i]].has_cell) {
        error = dir_ + ": node " + std::to_string(order[i]) + " has no octree cell";
        return false;
      }
      cells.cells[i] = nodes_[order[i]].cell;
    }
    const std::string cells_name = temp_dir_ + "/" + kCellsFileName;
    const std::vector<std::uint8_t> cell_bytes = encodeOctreeCells(cells);
    OctreeCells check;
    if (!decodeOctreeCells(cell_bytes.data(), cell_bytes.size(), cells_name, h, check, error)) return false;
    if (!writeFile(cells_name, cell_bytes.data(), cell_bytes.size(), error)) return false;
    manifest["cells_bytes"] = cell_bytes.size();
  }
  const std::string text = manifest.dump(2) + "\n";
  if (!writeFile(temp_dir_ + "/dataset.json", text.data(), text.size(), error)) return false;
  if (!fsyncPath(temp_dir_ + "/packs", error) || !fsyncPath(temp_dir_, error)) return false;

  // Publish: one atomic rename. RENAME_NOREPLACE refuses an existing `dir`
  // (rename(2) alone would replace an empty one); with overwrite,
  // RENAME_EXCHANGE swaps the old dataset out in one step, then it is removed.
  std::error_code ec;
  const bool exists = fs::exists(dir_, ec);
  if (exists && !options_.overwrite) {
    error = dir_ + ": appeared while building; nothing was published (choose another name, or overwrite)";
    return false;
  }
  int rc =
      ::renameat2(AT_FDCWD, temp_dir_.c_str(), AT_FDCWD, dir_.c_str(), exists ? RENAME_EXCHANGE : RENAME_NOREPLACE);
  if (rc != 0 && errno == EINVAL && !exists)
    rc = ::rename(temp_dir_.c_str(), dir_.c_str());  // file system without renameat2 flags
  if (rc != 0) {
    error = sysError(dir_, exists ? "swap in the new dataset" : "rename the finished dataset into place");
    return false;
  }
  if (exists) fs::remove_all(temp_dir_, ec);  // now holds the old dataset
  const std::string parent = fs::path(dir_).has_parent_path() ? fs::path(dir_).parent_path().string() : ".";
  if (!fsyncPath(parent, error)) return false;
  open_ = false;
  return true;
}

void DatasetWriter::abort() {
  if (pack_fd_ >= 0) ::close(pack_fd_), pack_fd_ = -1;
  if (!temp_dir_.empty()) {
    std::error_code ec;
    fs::remove_all(temp_dir_, ec);
  }
  open_ = false;
  nodes_.clear();
  pack_bytes_.clear();
}

}  // namespace tessera::dataset
