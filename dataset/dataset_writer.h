// Writes a dataset directory (dataset_format.h): nodes and their levels of
// detail go in as the builder makes them; finish() publishes the directory
// atomically. One writer is used from one thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dataset/dataset_format.h"
#include "dataset/octree_cells.h"
#include "dataset/payload_codec.h"
#include "dataset/point_payload.h"

namespace tessera::dataset {

struct WriterOptions {
  // A new pack file starts when the next payload would take the current one
  // past this size (a single larger payload gets a pack of its own).
  std::uint64_t pack_limit_bytes = 1ull << 30;
  // Payload offsets are multiples of this (zero padding), so readers that
  // round ranges out to 4 KiB pages or 64 KiB reads waste little.
  std::uint32_t payload_alignment = 64;
  bool has_normals = true;  // store normals (every level must have them)
  bool has_colors = false;  // store colours (every level must have them)
  int normal_bits = 8;      // 8 or 16, octahedral
  bool optimize_order = true;
  bool compress = true;  // zstd
  int zstd_level = 3;
  bool overwrite = false;  // replace an existing `dir` at finish()
  // A point dataset (addPointLevel): its payloads carry a scalar named
  // scalar_name when has_scalars; scattered: particles, not surface samples.
  bool points = false;
  bool has_scalars = false;
  bool scattered = false;
  std::string scalar_name;
  // Copied into dataset.json as "build_options"; informative only. Put no
  // time stamps here unless the user asks for them (invariant 6).
  nlohmann::json build_options = nlohmann::json::object();
};

// What addLevel() stored.
struct LevelStats {
  std::uint32_t vertex_count = 0;  // after unreferenced vertices were dropped
  std::uint32_t triangle_count = 0;
  std::uint32_t payload_bytes = 0;
};

using NodeId = std::uint32_t;
constexpr NodeId kNoNode = 0xffffffffu;

// Usage: open(); addNode() the root first, then any node after its parent, in
// any order (depth-first is fine); addLevel() finest first; finish(). The
// writer stores nodes breadth-first, so file indices differ from NodeIds:
// fileIndex() maps them after finish().
//
// Files go to `dir + ".partial-<pid>"`; finish() fsyncs them and renames that
// directory to `dir`, so a crash, an error or a destroyed writer never leaves
// a `dir` that looks complete. Deterministic: the same calls with the same
// options give byte-identical files.
class DatasetWriter {
 public:
  DatasetWriter() = default;
  ~DatasetWriter();  // abort()s unless finish() succeeded
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Refuses when `dir` exists and !options.overwrite, or the temporary
  // directory cannot be made. A stale temporary directory of this pid is removed.
  bool open(const std::string& dir, const WriterOptions& options, std::string& error);

  // `box`: world metres; must contain every level of the node and the boxes
  // of its children (checked at finish()). The node origin is the box centre.
  // parent == kNoNode for the root, which must be the first node.
  NodeId addNode(NodeId parent, const Box3& box);
  // Replaces the box (and the origin, its centre) of `node`, which has no
  // level yet: for a builder that knows a node's bounds only once its levels
  // are made, after its children's.
  void setNodeBox(NodeId node, const Box3& box);
  void setVisibility(NodeId node, const std::array<std::uint8_t, kVisibilitySamples>& coverage);
  void setNormalCone(NodeId node, const glm::vec3& axis, float cos_half_angle);
  // The octree cell of `node` (octree_cells.h). When setCellParameters() was
  // called, finish() writes cells.tsc and every node must have a cell.
  void setCell(NodeId node, const OctreeCell& cell);
  void setCellParameters(const CellBuildParameters& parameters);
  // Sets (or replaces) one entry of WriterOptions::build_options before finish().
  void setBuildOption(const std::string& key, const nlohmann::json& value) { options_.build_options[key] = value; }

  // Encodes and appends the next level (level_count so far) of `node`:
  // error_m is its geometric error in object-space metres, at least that of
  // the previous level. Returns false (with a reason naming the node) on bad
  // geometry, a ninth level, or an I/O error; the writer stays usable after a
  // geometry error, not after an I/O error.
  bool addLevel(NodeId node, const MeshView& mesh, float error_m, std::string& error, LevelStats* stats = nullptr);
  // The same, for a level encoded elsewhere (e.g. on another thread) by
  // encodePayload(mesh, box of `node`, payloadOptions()); gives the same
  // bytes as addLevel() of that mesh.
  bool addEncodedLevel(NodeId node, const EncodedPayload& encoded, float error_m, std::string& error,
                       LevelStats* stats = nullptr);
  // A point dataset's next level (WriterOptions::points): encoded with
  // pointPayloadOptions(); its scalars widen the dataset's scalar range.
  bool addPointLevel(NodeId node, const PointView& points, float error_m, std::string& error,
                     LevelStats* stats = nullptr);
  PointPayloadOptions pointPayloadOptions() const;
  // For levels encoded elsewhere (addEncodedLevel): widens the scalar range.
  void noteScalar(float value);
  // The largest error of the coarsest levels added so far to the children
  // of `node` (0 when none has a level).
  float childrenCoarsestError(NodeId node) const;
  // What addLevel() encodes with; fixed by open(). Any thread may read it
  // while no open() runs.
  PayloadOptions payloadOptions() const;

  // Appends the next level of `node` as stored bytes of another dataset
  // (`source` is that level's record): for a node copied unchanged, whose box
  // is the same, so its payload is too. The bytes must match the record's
  // length and checksum and the dataset's attributes.
  bool addStoredLevel(NodeId node, const LevelRecord& source, const std::vector<std::uint8_t>& bytes,
                      std::string& error);

  // Writes hierarchy.tsh and dataset.json, validates the hierarchy as a
  // reader would, fsyncs, and renames the temporary directory to `dir`.
  bool finish(std::string& error);
  // Removes the temporary directory; the writer can be open()ed again.
  void abort();

  bool isOpen() const { return open_; }
  const std::string& temporaryDir() const { return temp_dir_; }
  // File index of `node`; valid after a successful finish().
  std::uint32_t fileIndex(NodeId node) const { return file_index_.at(node); }

 private:
  struct PendingNode {
    NodeRecord record;  // parent/child fields filled at finish()
    NodeId parent = kNoNode;
    std::vector<NodeId> children;
    OctreeCell cell;
    bool has_cell = false;
  };
  bool appendPayload(const std::vector<std::uint8_t>& bytes, std::uint16_t& pack, std::uint64_t& offset,
                     std::string& error);
  bool closePack(std::string& error);
  bool writeFile(const std::string& path, const void* data, std::size_t size, std::string& error);

  bool open_ = false;
  bool failed_ = false;
  std::string dir_, temp_dir_;
  WriterOptions options_;
  std::vector<PendingNode> nodes_;
  std::vector<std::uint64_t> pack_bytes_;
  int pack_fd_ = -1;
  std::vector<std::uint32_t> file_index_;
  bool write_cells_ = false;
  CellBuildParameters cell_parameters_;
  bool have_scalars_ = false;
  float scalar_min_ = 0.0f, scalar_max_ = 0.0f;
};

}  // namespace tessera::dataset
