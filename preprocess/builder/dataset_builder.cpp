// Out-of-core octree build (iWalk, 000 ch. 3.1) with HLOD (001 sec. 4.1).
// 1. The source is streamed once into the root's spill file; that pass also
//    gives the exact root box (a TriangleSource cannot be rewound, and a
//    file's parse is the slow part, so no separate bounds pass).
// 2. A cell over max_triangles_per_leaf is split into its 8 octants by
//    re-reading its spill file; a triangle goes to the octant of its centroid
//    (no clipping, no replication), so node boxes are the loose union of
//    their triangles' boxes. Octants with nothing are not made; a cell whose
//    centroids all fall in one octant shrinks to it without any I/O, up to
//    max_cell_depth (coincident clusters stop there and are counted).
// 3. Depth-first: a leaf is loaded, welded and simplified into its levels
//    (lod_simplifier.h); an inner node, once its children are done, gets the
//    simplified union of their coarsest levels.
// Cost: each triangle is written and read once per octree level it passes
// through, plus O(n log n) simplification.
#include "preprocess/builder/dataset_builder.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include <glm/common.hpp>

#include "common/dataset/dataset_reader.h"
#include "common/dataset/dataset_writer.h"
#include "common/dataset/octree_cells.h"
#include "preprocess/builder/lod_simplifier.h"
#include "preprocess/builder/spill_file.h"
#include "preprocess/builder/visibility_coefficients.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;
using dataset::NodeId;

struct Cell {
  std::string path;
  std::uint64_t count = 0;
  Box3 loose;      // union of its triangles' boxes: the node box
  Box3 centroids;  // box of its triangles' centroids: what a split can separate
  Box3 region;     // the octree cell; splits are at its centre
  int cell_depth = 0;

  void add(const std::uint8_t* record) {
    glm::dvec3 c;
    Box3 b;
    recordGeometry(record, c, b);
    loose.extend(b);
    centroids.extend(c);
    ++count;
  }
};

int octantOf(const glm::dvec3& p, const glm::dvec3& mid) {
  return (p.x >= mid.x ? 1 : 0) | (p.y >= mid.y ? 2 : 0) | (p.z >= mid.z ? 4 : 0);
}

Box3 octantRegion(const Box3& region, int octant) {
  const glm::dvec3 mid = region.center();
  Box3 r;
  for (int a = 0; a < 3; ++a) {
    const bool upper = (octant >> a) & 1;
    r.min[a] = upper ? mid[a] : region.min[a];
    r.max[a] = upper ? region.max[a] : mid[a];
  }
  return r;
}

class Builder {
 public:
  Builder(const BuildOptions& options, BuildSummary& summary, const ProgressFn& progress)
      : options_(options), summary_(summary), progress_(progress) {}

  bool run(TriangleSource& source, std::string& error);
  // `tessera-build add`: options_ already hold the dataset's parameters.
  bool runAppend(const std::string& dir, TriangleSource& source, std::string& error);

 private:
  // One node of the dataset being grown: an old node, or one of the roots
  // added above the old root (grown = 1 is the old root's new parent).
  struct OldRef {
    std::int64_t index = -1;
    int grown = 0;
  };
  bool openOutput(const std::string& dir, bool overwrite, std::string& error);
  bool publish(const std::string& dir, std::string& error);
  bool buildInnerLevels(NodeId node, std::vector<LodLevel>& coarse, LodLevel& coarsest, std::string& error);
  void recordCell(NodeId node, const Cell& cell);
  bool mergeNode(OldRef ref, Cell& fresh, NodeId parent, int depth, LodLevel& coarsest,
                 VisibilityCoefficients& visibility, std::string& error);
  bool copySubtree(std::uint32_t index, NodeId parent, int depth, LodLevel& coarsest,
                   VisibilityCoefficients& visibility, std::string& error);
  bool appendOldLeaves(std::uint32_t index, SpillWriter& out, Cell& cell, std::string& error);
  bool appendSpill(const Cell& from, SpillWriter& out, Cell& cell, std::string& error);
  bool decodeOld(std::uint32_t index, std::uint32_t level, Mesh& mesh, std::string& error);
  bool readSource(TriangleSource& source, Cell& root, std::string& error);
  bool processCell(Cell& cell, NodeId parent, int depth, LodLevel& coarsest, VisibilityCoefficients& visibility,
                   std::string& error);
  void measureLeaf(NodeId node, const Mesh& mesh, const Box3& box, VisibilityCoefficients& visibility);
  bool splitCell(const Cell& cell, std::array<Cell, 8>& children, std::string& error);
  bool writeLevels(NodeId node, const std::vector<LodLevel>& levels, std::string& error);
  std::string newSpillPath() { return spill_.path() + "/c" + std::to_string(next_spill_++) + ".spill"; }
  void report(const char* phase, std::uint64_t done, std::uint64_t total) {
    if (progress_) progress_(phase, done, total);
  }

  const BuildOptions& options_;
  BuildSummary& summary_;
  const ProgressFn& progress_;
  SpillLayout layout_;
  std::size_t batch_triangles_ = 0;
  std::size_t spill_buffer_bytes_ = 0;
  TempDirectory spill_;
  std::uint64_t next_spill_ = 0;
  dataset::DatasetWriter writer_;
  LodChainOptions chain_;
  VisibilityRenderer visibility_;
  // add: the dataset being grown
  const dataset::DatasetReader* old_ = nullptr;
  dataset::OctreeCells old_cells_;
  std::vector<int> grow_octants_;  // octant the previous root takes in each added root, innermost first
  std::uint64_t build_total_ = 0;  // triangles the "build" phase places
};

bool Builder::readSource(TriangleSource& source, Cell& root, std::string& error) {
  root.path = newSpillPath();
  SpillWriter out;
  if (!out.open(root.path, spill_buffer_bytes_, error)) return false;
  TriangleBatch batch;
  std::vector<std::uint8_t> bytes;
  const std::size_t rb = layout_.recordBytes();
  while (source.next(batch, batch_triangles_)) {
    const std::size_t n = batch.triangleCount();
    if (batch.corners.size() != 3 * n || (layout_.normals && batch.normals.size() != 3 * n) ||
        (layout_.colors && batch.colors.size() != 3 * n)) {
      error = source.description() + ": a batch lacks the normals or colours the source announced";
      return false;
    }
    bytes.clear();
    encodeRecords(batch, layout_, bytes);
    for (std::size_t t = 0; t < n; ++t) root.add(bytes.data() + t * rb);
    if (!out.append(bytes.data(), bytes.size(), error)) return false;
    summary_.spill_bytes_written += bytes.size();
    report("read", source.progressDone(), source.progressTotal());
  }
  if (!out.close(error)) return false;
  summary_.triangles_in = root.count;
  if (root.count == 0) {
    error = source.description() + ": no usable triangles (" + source.report().summary() + ")";
    return false;
  }
  // The root cell is the cube around the data, so cells stay cubes.
  const glm::dvec3 size = root.loose.size();
  const double half = 0.5 * std::max({size.x, size.y, size.z});
  const glm::dvec3 c = root.loose.center();
  root.region.min = c - glm::dvec3(half);
  root.region.max = c + glm::dvec3(half);
  return true;
}

bool Builder::splitCell(const Cell& cell, std::array<Cell, 8>& children, std::string& error) {
  const glm::dvec3 mid = cell.region.center();
  std::array<std::unique_ptr<SpillWriter>, 8> outs;
  SpillReader in;
  const std::size_t rb = layout_.recordBytes();
  if (!in.open(cell.path, rb, error)) return false;
  std::vector<std::uint8_t> bytes;
  for (;;) {
    const long long n = in.read(bytes, batch_triangles_, error);
    if (n < 0) return false;
    if (n == 0) break;
    for (long long t = 0; t < n; ++t) {
      const std::uint8_t* rec = bytes.data() + static_cast<std::size_t>(t) * rb;
      glm::dvec3 c;
      Box3 b;
      recordGeometry(rec, c, b);
      const int o = octantOf(c, mid);
      if (!outs[o]) {
        outs[o] = std::make_unique<SpillWriter>();
        children[o].path = newSpillPath();
        children[o].region = octantRegion(cell.region, o);
        children[o].cell_depth = cell.cell_depth + 1;
        if (!outs[o]->open(children[o].path, spill_buffer_bytes_, error)) return false;
      }
      children[o].loose.extend(b);
      children[o].centroids.extend(c);
      ++children[o].count;
      if (!outs[o]->append(rec, rb, error)) return false;
    }
    summary_.spill_bytes_written += bytes.size();
  }
  for (auto& o : outs) {
    if (o && !o->close(error)) return false;
  }
  return true;
}

bool Builder::writeLevels(NodeId node, const std::vector<LodLevel>& levels, std::string& error) {
  for (const LodLevel& l : levels) {
    if (!writer_.addLevel(node, dataset::MeshView::of(l.mesh), l.error_m, error)) return false;
    summary_.triangles_stored += l.mesh.triangleCount();
  }
  return true;
}

// Leaves: coefficients and cone measured (255 and -1 when off or without GL).
void Builder::measureLeaf(NodeId node, const Mesh& mesh, const Box3& box, VisibilityCoefficients& visibility) {
  visibility.fill(255);
  if (!options_.visibility) return;
  const auto t0 = std::chrono::steady_clock::now();
  const NormalCone cone = computeNormalCone(mesh);
  writer_.setNormalCone(node, cone.axis, cone.cos_half_angle);
  if (visibility_.compute(mesh, box, visibility)) ++summary_.visibility_leaves;
  writer_.setVisibility(node, visibility);
  summary_.visibility_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

bool Builder::processCell(Cell& cell, NodeId parent, int depth, LodLevel& coarsest, VisibilityCoefficients& visibility,
                          std::string& error) {
  const NodeId node = writer_.addNode(parent, cell.loose);
  visibility.fill(255);  // until measured: never cull on it
  writer_.setVisibility(node, visibility);
  ++summary_.nodes;
  summary_.max_depth = std::max(summary_.max_depth, depth);

  bool leaf = cell.count <= options_.max_triangles_per_leaf;
  if (!leaf) {
    // Shrink to the octant holding every centroid, as often as that holds:
    // arithmetic only, no I/O. A cluster no split separates ends at the cap.
    for (;;) {
      if (cell.cell_depth >= options_.max_cell_depth) {
        leaf = true;
        ++summary_.depth_cap_hits;
        break;
      }
      const glm::dvec3 mid = cell.region.center();
      const int lo = octantOf(cell.centroids.min, mid), hi = octantOf(cell.centroids.max, mid);
      if (lo != hi) break;
      cell.region = octantRegion(cell.region, lo);
      ++cell.cell_depth;
    }
  }

  recordCell(node, cell);
  std::error_code ec;
  if (leaf) {
    Mesh soup;
    {
      SpillReader in;
      if (!in.open(cell.path, layout_.recordBytes(), error)) return false;
      std::vector<std::uint8_t> bytes;
      for (;;) {
        const long long n = in.read(bytes, batch_triangles_, error);
        if (n < 0) return false;
        if (n == 0) break;
        decodeRecords(bytes.data(), static_cast<std::size_t>(n), layout_, soup);
      }
    }
    fs::remove(cell.path, ec);
    weldVertices(soup);
    std::vector<LodLevel> levels(1);
    levels[0].mesh = std::move(soup);
    levels[0].error_m = 0.f;
    if (options_.lod == LodMethod::kMeshopt) buildLodChain(levels, chain_);
    if (!writeLevels(node, levels, error)) return false;
    measureLeaf(node, levels[0].mesh, cell.loose, visibility);
    ++summary_.leaves;
    summary_.triangles_finest += levels[0].mesh.triangleCount();
    summary_.largest_leaf = std::max<std::uint64_t>(summary_.largest_leaf, levels[0].mesh.triangleCount());
    report("build", summary_.triangles_finest, build_total_);
    coarsest = std::move(levels.back());
    return true;
  }

  std::array<Cell, 8> children;
  if (!splitCell(cell, children, error)) return false;
  fs::remove(cell.path, ec);  // its triangles now live in the children's files
  std::vector<LodLevel> coarse;
  coarse.reserve(8);
  visibility.fill(0);  // inner node: per-direction maximum of its children (conservative); cone stays -1
  for (Cell& child : children) {
    if (child.count == 0) continue;
    LodLevel child_coarsest;
    VisibilityCoefficients child_visibility;
    if (!processCell(child, node, depth + 1, child_coarsest, child_visibility, error)) return false;
    coarse.push_back(std::move(child_coarsest));
    mergeVisibility(visibility, child_visibility);
  }
  writer_.setVisibility(node, visibility);
  return buildInnerLevels(node, coarse, coarsest, error);
}

// An inner node's own levels: the simplified union of its children's coarsest
// levels (HLOD), error = max(children) + this step, then the usual chain.
bool Builder::buildInnerLevels(NodeId node, std::vector<LodLevel>& coarse, LodLevel& coarsest, std::string& error) {
  if (options_.lod == LodMethod::kNone) return true;  // inner nodes without geometry of their own
  std::vector<const LodLevel*> inputs;
  std::uint64_t gathered = 0;
  float max_child_error = 0.f;
  for (const LodLevel& l : coarse) {
    inputs.push_back(&l);
    gathered += l.mesh.triangleCount();
    max_child_error = std::max(max_child_error, l.error_m);
  }
  const std::size_t target = static_cast<std::size_t>(std::min<std::uint64_t>(options_.max_triangles_per_leaf, gathered / 2));
  std::vector<LodLevel> levels;
  levels.push_back(simplifyGathered(inputs, std::max<std::size_t>(target, 1)));
  coarse.clear();
  levels[0].error_m = std::max(levels[0].error_m, max_child_error);
  buildLodChain(levels, chain_);
  if (!writeLevels(node, levels, error)) return false;
  coarsest = std::move(levels.back());
  return true;
}

void Builder::recordCell(NodeId node, const Cell& cell) {
  dataset::OctreeCell c;
  c.min = cell.region.min;
  c.size_m = cell.region.max.x - cell.region.min.x;
  c.cell_depth = static_cast<std::uint8_t>(std::clamp(cell.cell_depth, 0, 255));
  writer_.setCell(node, c);
}

// Checks the options, sizes the buffers for layout_ (set by the caller),
// opens the writer on `dir` and creates the spill directory.
bool Builder::openOutput(const std::string& dir, bool overwrite, std::string& error) {
  std::string out = dir;
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  if (out.empty()) {
    error = "no output directory given";
    return false;
  }
  if (options_.max_triangles_per_leaf < 1 || options_.max_triangles_per_leaf > dataset::kMaxLevelTriangles) {
    error = "max_triangles_per_leaf must be in 1 .. " + std::to_string(dataset::kMaxLevelTriangles) + ", not " +
            std::to_string(options_.max_triangles_per_leaf);
    return false;
  }
  if (options_.max_cell_depth < 0 || options_.max_cell_depth > 200) {
    error = "max_cell_depth must be in 0 .. 200, not " + std::to_string(options_.max_cell_depth);
    return false;
  }
  const std::uint64_t rb = layout_.recordBytes();
  // About an eighth of the budget for a read batch (source batch + records),
  // a sixty-fourth for each of the 8 spill writers' buffers.
  batch_triangles_ = options_.batch_triangles != 0
                         ? static_cast<std::size_t>(options_.batch_triangles)
                         : static_cast<std::size_t>(std::clamp<std::uint64_t>(options_.memory_bytes / 8 / (2 * rb), 1024, 1u << 18));
  spill_buffer_bytes_ = static_cast<std::size_t>(std::clamp<std::uint64_t>(options_.memory_bytes / 64 / 8, 64u << 10, 4u << 20));

  dataset::WriterOptions wo;
  wo.has_normals = layout_.normals;
  wo.has_colors = layout_.colors;
  wo.overwrite = overwrite;
  wo.compress = options_.compress;
  wo.build_options = {{"max_triangles_per_leaf", options_.max_triangles_per_leaf},
                      {"max_cell_depth", options_.max_cell_depth},
                      {"lod", options_.lod == LodMethod::kMeshopt ? "meshopt" : "none"},
                      {"partition", "octree, triangles by centroid, loose boxes"},
                      {"visibility", options_.visibility ? "leaves: coverage at 64x64 (iWalk 3.2), inner: max of children"
                                                         : "not computed (255)"},
                      {"normal_cones", options_.visibility ? "leaves: area-weighted, -1 over 90 degrees; inner: -1"
                                                           : "not computed (cos -1)"}};
  wo.normal_bits = options_.normal_bits;
  if (!writer_.open(out, wo, error)) return false;
  dataset::CellBuildParameters cp;
  cp.max_triangles_per_leaf = static_cast<std::uint32_t>(options_.max_triangles_per_leaf);
  cp.max_cell_depth = static_cast<std::uint8_t>(options_.max_cell_depth);
  cp.lod_meshopt = options_.lod == LodMethod::kMeshopt;
  cp.visibility = options_.visibility;
  cp.compress = options_.compress;
  cp.normal_bits = static_cast<std::uint8_t>(options_.normal_bits);
  writer_.setCellParameters(cp);
  const std::string spill_path =
      options_.spill_dir.empty() ? out + ".spill-" + std::to_string(::getpid()) : options_.spill_dir;
  return spill_.create(spill_path, error);
}

bool Builder::run(TriangleSource& source, std::string& error) {
  layout_.normals = source.hasNormals();
  layout_.colors = source.hasColors();
  if (!openOutput(options_.output_dir, options_.overwrite, error)) return false;

  summary_.input = source.description();
  Cell root;
  try {
    if (!readSource(source, root, error)) return false;
  } catch (const InputError& e) {
    error = e.what();
    return false;
  }
  summary_.read_report = source.report().summary();
  build_total_ = summary_.triangles_in;
  LodLevel coarsest;
  VisibilityCoefficients root_visibility;
  if (!processCell(root, dataset::kNoNode, 0, coarsest, root_visibility, error)) return false;
  return publish(options_.output_dir, error);
}

bool Builder::publish(const std::string& dir, std::string& error) {
  if (options_.visibility && !visibility_.available()) {
    summary_.visibility_note = visibility_.unavailableReason() + "; visibility coefficients left at 255";
    writer_.setBuildOption("visibility", "not computed (255): " + visibility_.unavailableReason());
  }
  if (!writer_.finish(error)) return false;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) summary_.dataset_bytes += entry.file_size();
  }
  return true;
}


// ---- add: growing an existing dataset (000 ch. 3.1) ----

bool containsPoints(const Box3& region, const Box3& points) {
  for (int a = 0; a < 3; ++a) {
    if (points.min[a] < region.min[a] || points.max[a] > region.max[a]) return false;
  }
  return true;
}

// Level `level` of old node `index` as a world-space mesh, clamped into the
// node box (float offsets from the origin may overshoot it by rounding).
bool Builder::decodeOld(std::uint32_t index, std::uint32_t level, Mesh& mesh, std::string& error) {
  dataset::NodeGeometry g;
  if (!old_->loadLevel(index, level, g, error)) return false;
  const dataset::NodeRecord& r = old_->hierarchy().nodes[index];
  mesh = Mesh{};
  mesh.positions.resize(g.positions.size());
  for (std::size_t v = 0; v < g.positions.size(); ++v) {
    mesh.positions[v] = glm::clamp(r.origin + glm::dvec3(g.positions[v]), r.box.min, r.box.max);
  }
  mesh.normals.reserve(g.normals.size());
  for (std::uint32_t n : g.normals) mesh.normals.push_back(dataset::unpackNormal2101010(n));
  mesh.colors = std::move(g.colors);
  mesh.indices = std::move(g.indices);
  return true;
}

// Appends the finest triangles of every leaf under old node `index` to `out`.
bool Builder::appendOldLeaves(std::uint32_t index, SpillWriter& out, Cell& cell, std::string& error) {
  const dataset::NodeRecord& r = old_->hierarchy().nodes[index];
  if (r.child_count > 0) {
    for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
      if (!appendOldLeaves(c, out, cell, error)) return false;
    }
    return true;
  }
  Mesh mesh;
  if (!decodeOld(index, 0, mesh, error)) return false;
  TriangleBatch batch;
  for (std::uint32_t i : mesh.indices) {
    batch.corners.push_back(mesh.positions[i]);
    if (layout_.normals) batch.normals.push_back(mesh.normals[i]);
    if (layout_.colors) batch.colors.push_back(mesh.colors[i]);
  }
  std::vector<std::uint8_t> bytes;
  encodeRecords(batch, layout_, bytes);
  const std::size_t rb = layout_.recordBytes();
  for (std::size_t t = 0; t < batch.triangleCount(); ++t) cell.add(bytes.data() + t * rb);
  summary_.spill_bytes_written += bytes.size();
  return out.append(bytes.data(), bytes.size(), error);
}

// Appends the records of `from`'s spill file to `out` (and removes the file).
bool Builder::appendSpill(const Cell& from, SpillWriter& out, Cell& cell, std::string& error) {
  if (from.count == 0) return true;
  SpillReader in;
  const std::size_t rb = layout_.recordBytes();
  if (!in.open(from.path, rb, error)) return false;
  std::vector<std::uint8_t> bytes;
  for (;;) {
    const long long n = in.read(bytes, batch_triangles_, error);
    if (n < 0) return false;
    if (n == 0) break;
    for (long long t = 0; t < n; ++t) cell.add(bytes.data() + static_cast<std::size_t>(t) * rb);
    if (!out.append(bytes.data(), bytes.size(), error)) return false;
    summary_.spill_bytes_written += bytes.size();
  }
  std::error_code ec;
  fs::remove(from.path, ec);
  return true;
}

// An untouched subtree: boxes, cells, coefficients and payload bytes as they were.
bool Builder::copySubtree(std::uint32_t index, NodeId parent, int depth, LodLevel& coarsest,
                          VisibilityCoefficients& visibility, std::string& error) {
  const dataset::NodeRecord& r = old_->hierarchy().nodes[index];
  const NodeId node = writer_.addNode(parent, r.box);
  writer_.setVisibility(node, r.visibility);
  writer_.setNormalCone(node, r.cone_axis, r.cone_cos);
  dataset::OctreeCell cell = old_cells_.cells[index];
  const int cell_depth = cell.cell_depth + static_cast<int>(grow_octants_.size());
  if (cell_depth > 255) {
    error = "growing the root made a cell deeper than 255 subdivisions";
    return false;
  }
  cell.cell_depth = static_cast<std::uint8_t>(cell_depth);
  writer_.setCell(node, cell);
  ++summary_.nodes, ++summary_.nodes_copied;
  summary_.max_depth = std::max(summary_.max_depth, depth);
  std::vector<std::uint8_t> raw;
  for (std::uint32_t l = 0; l < r.level_count; ++l) {
    if (!old_->readLevel(index, l, raw, error) || !writer_.addStoredLevel(node, r.levels[l], raw, error)) return false;
    summary_.triangles_stored += r.levels[l].triangle_count;
  }
  if (r.child_count == 0) {
    ++summary_.leaves;
    summary_.triangles_finest += r.levels[0].triangle_count;
    summary_.largest_leaf = std::max<std::uint64_t>(summary_.largest_leaf, r.levels[0].triangle_count);
  }
  for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
    LodLevel unused;
    VisibilityCoefficients child_visibility;
    if (!copySubtree(c, node, depth + 1, unused, child_visibility, error)) return false;
  }
  visibility = r.visibility;
  coarsest = LodLevel{};
  if (r.level_count > 0) {
    if (!decodeOld(index, r.level_count - 1u, coarsest.mesh, error)) return false;
    coarsest.error_m = r.levels[r.level_count - 1].error_m;
  }
  return true;
}

// `fresh` holds the new triangles of this node, all centroids inside
// fresh.region, which is the node's cell before any shrink step.
bool Builder::mergeNode(OldRef ref, Cell& fresh, NodeId parent, int depth, LodLevel& coarsest,
                        VisibilityCoefficients& visibility, std::string& error) {
  const dataset::Hierarchy& h = old_->hierarchy();
  if (ref.grown == 0 && fresh.count == 0) return copySubtree(static_cast<std::uint32_t>(ref.index), parent, depth,
                                                             coarsest, visibility, error);
  std::error_code ec;
  if (ref.grown == 0) {
    const auto index = static_cast<std::uint32_t>(ref.index);
    const dataset::NodeRecord& r = h.nodes[index];
    const Box3 shrunk = old_cells_.cells[index].region();
    if (r.child_count == 0 || !containsPoints(shrunk, fresh.centroids)) {
      // A leaf, or a shrunk inner cell the new data falls outside of: its old
      // triangles and the new ones are built again as one cell.
      Cell merged;
      merged.path = newSpillPath();
      merged.region = fresh.region;
      merged.cell_depth = fresh.cell_depth;
      SpillWriter out;
      if (!out.open(merged.path, spill_buffer_bytes_, error) || !appendOldLeaves(index, out, merged, error) ||
          !appendSpill(fresh, out, merged, error) || !out.close(error)) {
        return false;
      }
      ++(r.child_count == 0 ? summary_.leaves_merged : summary_.subtrees_rebuilt);
      return processCell(merged, parent, depth, coarsest, visibility, error);
    }
  }

  // An inner node that stays: new triangles go to its octants.
  Box3 box = fresh.loose;
  Cell cell;  // this node's cell, after the shrink steps of the old build
  std::array<std::int64_t, 8> old_children;
  old_children.fill(-1);
  if (ref.grown == 0) {
    const auto index = static_cast<std::uint32_t>(ref.index);
    const dataset::NodeRecord& r = h.nodes[index];
    box.extend(r.box);
    cell.region = old_cells_.cells[index].region();
    cell.cell_depth = old_cells_.cells[index].cell_depth + static_cast<int>(grow_octants_.size());
    const glm::dvec3 mid = cell.region.center();
    for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
      old_children[octantOf(old_cells_.cells[c].region().center(), mid)] = c;
    }
  } else {
    box.extend(h.nodes[0].box);
    cell.region = fresh.region;
    cell.cell_depth = fresh.cell_depth;
    old_children[grow_octants_[ref.grown - 1]] = -2;  // the root below
  }
  const NodeId node = writer_.addNode(parent, box);
  recordCell(node, cell);
  ++summary_.nodes;
  summary_.max_depth = std::max(summary_.max_depth, depth);

  std::array<Cell, 8> children;
  if (fresh.count > 0) {
    fresh.region = cell.region;
    if (!splitCell(fresh, children, error)) return false;
    fs::remove(fresh.path, ec);
  }
  std::vector<LodLevel> coarse;
  visibility.fill(0);
  for (int o = 0; o < 8; ++o) {
    Cell& child = children[o];
    if (child.count == 0) {  // splitCell leaves empty octants unset
      child.region = octantRegion(cell.region, o);
      child.cell_depth = cell.cell_depth + 1;
    }
    LodLevel child_coarsest;
    VisibilityCoefficients child_visibility;
    if (old_children[o] == -2) {
      const OldRef below = ref.grown > 1 ? OldRef{-1, ref.grown - 1} : OldRef{0, 0};
      if (!mergeNode(below, child, node, depth + 1, child_coarsest, child_visibility, error)) return false;
    } else if (old_children[o] >= 0) {
      if (!mergeNode({old_children[o], 0}, child, node, depth + 1, child_coarsest, child_visibility, error)) return false;
    } else if (child.count > 0) {
      if (!processCell(child, node, depth + 1, child_coarsest, child_visibility, error)) return false;
    } else {
      continue;
    }
    coarse.push_back(std::move(child_coarsest));
    mergeVisibility(visibility, child_visibility);
  }
  writer_.setVisibility(node, visibility);
  return buildInnerLevels(node, coarse, coarsest, error);
}

bool Builder::runAppend(const std::string& dir, TriangleSource& source, std::string& error) {
  dataset::DatasetReader old;
  if (!old.open(dir, error)) return false;
  const dataset::Hierarchy& h = old.hierarchy();
  if (!dataset::readOctreeCells(old.dir(), h, old_cells_, error)) return false;
  old_ = &old;
  summary_.appended = true;
  summary_.triangles_existing = h.total_triangles;
  layout_.normals = h.hasNormals();
  layout_.colors = h.hasColors();
  if (source.hasNormals() != layout_.normals || source.hasColors() != layout_.colors) {
    const auto attributes = [](bool n, bool c) {
      return std::string(n ? "normals" : "no normals") + (c ? " and colours" : ", no colours");
    };
    error = source.description() + " has " + attributes(source.hasNormals(), source.hasColors()) + ", but " + dir +
            " has " + attributes(layout_.normals, layout_.colors) + ": a dataset keeps the attributes it was built with";
    return false;
  }
  if (!openOutput(dir, true, error)) return false;

  summary_.input = source.description();
  Cell fresh;
  try {
    if (!readSource(source, fresh, error)) return false;
  } catch (const InputError& e) {
    error = e.what();
    return false;
  }
  summary_.read_report = source.report().summary();
  build_total_ = summary_.triangles_in + summary_.triangles_existing;

  // Grow the root cell towards the new data, the old root taking one octant
  // of each new root, until it holds every new centroid.
  Box3 region = old_cells_.cells[0].region();
  while (!containsPoints(region, fresh.centroids)) {
    if (grow_octants_.size() >= 64) {
      error = summary_.input + ": new data lies more than 2^64 root cells away from " + dir;
      return false;
    }
    const double size = region.max.x - region.min.x;
    int octant = 0;
    for (int a = 0; a < 3; ++a) {
      if (fresh.centroids.min[a] < region.min[a]) {
        octant |= 1 << a;  // the old root is the upper half on this axis
        region.min[a] -= size;
      } else {
        region.max[a] += size;
      }
    }
    grow_octants_.push_back(octant);
  }
  summary_.root_growth = static_cast<int>(grow_octants_.size());
  fresh.region = region;
  fresh.cell_depth = 0;
  const OldRef root = grow_octants_.empty() ? OldRef{0, 0} : OldRef{-1, static_cast<int>(grow_octants_.size())};
  LodLevel coarsest;
  VisibilityCoefficients root_visibility;
  if (!mergeNode(root, fresh, dataset::kNoNode, 0, coarsest, root_visibility, error)) return false;
  old.close();
  return publish(dir, error);
}
}  // namespace

bool buildDataset(TriangleSource& source, const BuildOptions& options, BuildSummary& summary, std::string& error,
                  const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  summary = BuildSummary{};
  bool ok = false;
  {
    Builder b(options, summary, progress);
    ok = b.run(source, error);
    // ~Builder: the writer abort()s its temporary directory unless finish()
    // succeeded, and the spill directory is removed in every case.
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ok;
}


bool appendToDataset(const std::string& dir, TriangleSource& source, const BuildOptions& options,
                     BuildSummary& summary, std::string& error, const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  summary = BuildSummary{};
  bool ok = false;
  {
    // The parameters of the first build, from its cells.tsc.
    dataset::DatasetReader probe;
    dataset::OctreeCells cells;
    if (!probe.open(dir, error) || !dataset::readOctreeCells(probe.dir(), probe.hierarchy(), cells, error)) {
      return false;
    }
    probe.close();
    BuildOptions o = options;
    o.output_dir = dir;
    o.max_triangles_per_leaf = cells.parameters.max_triangles_per_leaf;
    o.max_cell_depth = cells.parameters.max_cell_depth;
    o.lod = cells.parameters.lod_meshopt ? LodMethod::kMeshopt : LodMethod::kNone;
    o.visibility = cells.parameters.visibility;
    o.compress = cells.parameters.compress;
    o.normal_bits = cells.parameters.normal_bits;
    Builder b(o, summary, progress);
    ok = b.runAppend(dir, source, error);
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ok;
}

}  // namespace tessera::builder
