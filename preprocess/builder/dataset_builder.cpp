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

#include "common/dataset/dataset_writer.h"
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

 private:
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
    report("build", summary_.triangles_finest, summary_.triangles_in);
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

bool Builder::run(TriangleSource& source, std::string& error) {
  std::string out = options_.output_dir;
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
  layout_.normals = source.hasNormals();
  layout_.colors = source.hasColors();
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
  wo.overwrite = options_.overwrite;
  wo.compress = options_.compress;
  wo.build_options = {{"max_triangles_per_leaf", options_.max_triangles_per_leaf},
                      {"max_cell_depth", options_.max_cell_depth},
                      {"lod", options_.lod == LodMethod::kMeshopt ? "meshopt" : "none"},
                      {"partition", "octree, triangles by centroid, loose boxes"},
                      {"visibility", options_.visibility ? "leaves: coverage at 64x64 (iWalk 3.2), inner: max of children"
                                                         : "not computed (255)"},
                      {"normal_cones", options_.visibility ? "leaves: area-weighted, -1 over 90 degrees; inner: -1"
                                                           : "not computed (cos -1)"}};
  if (!writer_.open(out, wo, error)) return false;
  const std::string spill_path =
      options_.spill_dir.empty() ? out + ".spill-" + std::to_string(::getpid()) : options_.spill_dir;
  if (!spill_.create(spill_path, error)) return false;

  summary_.input = source.description();
  Cell root;
  try {
    if (!readSource(source, root, error)) return false;
  } catch (const InputError& e) {
    error = e.what();
    return false;
  }
  summary_.read_report = source.report().summary();
  LodLevel coarsest;
  VisibilityCoefficients root_visibility;
  if (!processCell(root, dataset::kNoNode, 0, coarsest, root_visibility, error)) return false;
  if (options_.visibility && !visibility_.available()) {
    summary_.visibility_note = visibility_.unavailableReason() + "; visibility coefficients left at 255";
    writer_.setBuildOption("visibility", "not computed (255): " + visibility_.unavailableReason());
  }
  if (!writer_.finish(error)) return false;
  for (const auto& entry : fs::recursive_directory_iterator(out)) {
    if (entry.is_regular_file()) summary_.dataset_bytes += entry.file_size();
  }
  return true;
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

}  // namespace tessera::builder
