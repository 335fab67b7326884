// `tessera-build add` (iWalk's section insertion, 000 ch. 3.1): the root grows
// towards the new data, which goes down the old octree; only the leaves it
// reaches are rebuilt, their ancestors re-simplified, the rest copied byte for
// byte. Cost: the new triangles' build plus a decode of each merged leaf.
#include <algorithm>
#include <array>
#include <filesystem>
#include <system_error>

#include <glm/common.hpp>

#include "builder/builder.h"
#include "builder/cell_cubes.h"
#include "builder/output_dir.h"
#include "builder/spill_pass.h"

namespace tessera::builder {

namespace fs = std::filesystem;

// Level `level` of old node `index` as a world-space mesh, clamped into the
// node box (float offsets from the origin may overshoot it by rounding).
bool Builder::decodeOld(std::uint32_t index, std::uint32_t level, Mesh& mesh, std::string& error) {
  std::vector<std::uint8_t> raw;
  return old_->readLevel(index, level, raw, error) && decodeOld(index, level, raw, mesh, error);
}

bool Builder::decodeOld(std::uint32_t index, std::uint32_t level, const std::vector<std::uint8_t>& raw, Mesh& mesh,
                        std::string& error) {
  dataset::NodeGeometry g;
  if (!dataset::DatasetReader::decodeLevel(old_->hierarchy(), index, level, raw.data(), raw.size(), g, error)) {
    return false;
  }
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
  for (std::size_t t = 0; t < batch.triangleCount(); ++t) {
    glm::dvec3 c;
    Box3 b;
    recordGeometry(bytes.data() + t * rb, layout_, c, b);
    cell.stats.add(c, b);
  }
  summary_.spill_bytes_written += bytes.size();
  return out.append(bytes.data(), bytes.size(), error);
}

// Appends the records of `from`'s spill files to `out` (and removes them).
bool Builder::appendSpill(const Cell& from, SpillWriter& out, Cell& cell, std::string& error) {
  const std::size_t rb = layout_.recordBytes();
  const bool ok =
      forEachRecord(from.segments, 0, from.segments.size(), layout_, plan_.batch_triangles, options_.cancel, error,
                    AfterRead::kRemove, [&](const std::uint8_t* rec, std::size_t, const glm::dvec3& c, const Box3& b) {
                      cell.stats.add(c, b);
                      summary_.spill_bytes_written += rb;
                      return out.append(rec, rb, error);
                    });
  std::error_code ec;
  for (const std::string& path : from.segments) fs::remove(path, ec);
  return ok;
}

// Old node `index`'s cell as it was, deeper by the growth steps above the old root.
bool Builder::oldCell(std::uint32_t index, dataset::OctreeCell& cell, std::string& error) const {
  cell = old_cells_.cells[index];
  const int cell_depth = cell.cell_depth + static_cast<int>(grow_octants_.size());
  if (cell_depth > 255) {
    error = "growing the root made a cell deeper than 255 subdivisions";
    return false;
  }
  cell.cell_depth = static_cast<std::uint8_t>(cell_depth);
  return true;
}

// An untouched subtree: boxes, cells, coefficients and payload bytes as they
// were. `coarsest` (null where the caller needs none: the nodes under the
// subtree's top) gets the level the parent's HLOD step reads, decoded from
// the bytes copied.
bool Builder::copySubtree(std::uint32_t index, NodeId parent, int depth, LodLevel* coarsest,
                          VisibilityCoefficients& visibility, std::string& error) {
  const dataset::NodeRecord& r = old_->hierarchy().nodes[index];
  const NodeId node = writer_.addNode(parent, r.box);
  writer_.setVisibility(node, r.visibility);
  writer_.setNormalCone(node, r.cone_axis, r.cone_cos);
  dataset::OctreeCell cell;
  if (!oldCell(index, cell, error)) return false;
  writer_.setCell(node, cell);
  countNode(depth);
  ++summary_.nodes_copied;
  std::vector<std::uint64_t> counts;
  for (std::uint32_t l = 0; l < r.level_count; ++l) counts.push_back(r.levels[l].triangle_count);
  const std::uint32_t input_level = r.level_count > 0 ? static_cast<std::uint32_t>(hlodInputLevel(counts)) : 0;
  std::vector<std::uint8_t> raw, input_raw;
  for (std::uint32_t l = 0; l < r.level_count; ++l) {
    if (!old_->readLevel(index, l, raw, error) || !writer_.addStoredLevel(node, r.levels[l], raw, error)) return false;
    summary_.triangles_stored += r.levels[l].triangle_count;
    if (coarsest != nullptr && l == input_level) input_raw = raw;
  }
  if (r.child_count == 0) countLeaf(r.levels[0].triangle_count);
  for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
    VisibilityCoefficients child_visibility;
    if (!copySubtree(c, node, depth + 1, nullptr, child_visibility, error)) return false;
  }
  visibility = r.visibility;
  if (coarsest == nullptr) return true;
  *coarsest = LodLevel{};
  if (r.level_count > 0) {
    if (!decodeOld(index, input_level, input_raw, coarsest->mesh, error)) return false;
    coarsest->error_m = r.levels[input_level].error_m;
  }
  return true;
}

// `fresh` holds the new triangles of this node, all centroids inside
// fresh.region, the part of the parent's region routed here (an octant of
// it); `parent_cell` is the parent's cell in cells.tsc (null for the root).
bool Builder::mergeNode(OldRef ref, Cell& fresh, NodeId parent, const dataset::OctreeCell* parent_cell, int depth,
                        LodLevel& coarsest, VisibilityCoefficients& visibility, std::string& error) {
  const dataset::Hierarchy& h = old_->hierarchy();
  if (ref.grown == 0 && fresh.stats.count == 0) {
    return copySubtree(static_cast<std::uint32_t>(ref.index), parent, depth, &coarsest, visibility, error);
  }
  if (ref.grown == 0) {
    const auto index = static_cast<std::uint32_t>(ref.index);
    const dataset::NodeRecord& r = h.nodes[index];
    if (r.child_count == 0 || !containsPoints(old_cells_.cells[index].region(), fresh.stats.centroids)) {
      // A leaf, or a shrunk inner cell the new data falls outside of: its old
      // triangles and the new ones are built again as one cell.
      Cell merged;
      merged.segments.push_back(newSpillPath());
      merged.region = fresh.region;
      merged.cell_depth = fresh.cell_depth;
      SpillWriter out;
      if (!out.open(merged.segments.back(), plan_.spill_buffer_bytes, error) ||
          !appendOldLeaves(index, out, merged, error) || !appendSpill(fresh, out, merged, error) || !out.close(error)) {
        return false;
      }
      ++(r.child_count == 0 ? summary_.leaves_merged : summary_.subtrees_rebuilt);
      NodeId node = 0;
      return buildCellSubtree(std::move(merged), parent, parent_cell, depth, node, coarsest, visibility, error);
    }
  }

  // An inner node that stays: new triangles go to its octants, split at `mid`.
  Box3 box = fresh.stats.loose;
  Box3 region;               // where its new triangles may lie
  glm::dvec3 mid;            // the corner its octants share
  dataset::OctreeCell cell;  // its cell in cells.tsc
  std::array<std::int64_t, 8> old_children;
  old_children.fill(-1);
  if (ref.grown == 0) {
    // An old node keeps its cell, after the shrink steps of the old build.
    const auto index = static_cast<std::uint32_t>(ref.index);
    const dataset::NodeRecord& r = h.nodes[index];
    box.extend(r.box);
    if (!oldCell(index, cell, error)) return false;
    region = cell.region();
    mid = region.center();
    for (std::uint32_t c = r.first_child; c < r.first_child + r.child_count; ++c) {
      old_children[octantOf(old_cells_.cells[c].region().center(), mid)] = c;
    }
  } else {
    // A grown root: its cube holds the one below (grownCell), and the split
    // point puts exactly the points of that one's cube in its octant.
    const int below = grow_octants_[ref.grown - 1];
    box.extend(h.nodes[0].box);
    cell = grown_cells_[ref.grown];
    cell.cell_depth = static_cast<std::uint8_t>(grow_octants_.size() - ref.grown);
    region = fresh.region;
    mid = grownSplitPoint(grown_cells_[ref.grown - 1], below);
    old_children[below] = -2;  // the root below
  }
  const int cell_depth = cell.cell_depth;
  const NodeId node = writer_.addNode(parent, box);
  writer_.setCell(node, cell);
  countNode(depth);

  std::array<Cell, 8> children;
  if (fresh.stats.count > 0) {
    fresh.region = region;
    fresh.cell_depth = cell_depth;
    if (!diskSplitter().splitOctants(fresh, mid, children, error)) return false;
  } else {
    for (int o = 0; o < 8; ++o) {
      children[o].region = octantRegion(region, mid, o);
      children[o].cell_depth = cell_depth + 1;
    }
  }
  std::vector<LodLevel> coarse;
  visibility.fill(0);  // per-direction maximum of the children
  for (int o = 0; o < 8; ++o) {
    Cell& child = children[o];
    LodLevel child_coarsest;
    VisibilityCoefficients child_visibility{};
    if (old_children[o] == -2) {
      const OldRef below = ref.grown > 1 ? OldRef{-1, ref.grown - 1} : OldRef{0, 0};
      if (!mergeNode(below, child, node, &cell, depth + 1, child_coarsest, child_visibility, error)) return false;
    } else if (old_children[o] >= 0) {
      if (!mergeNode({old_children[o], 0}, child, node, &cell, depth + 1, child_coarsest, child_visibility, error)) {
        return false;
      }
    } else if (child.stats.count > 0) {
      NodeId child_id = 0;
      if (!buildCellSubtree(std::move(child), node, &cell, depth + 1, child_id, child_coarsest, child_visibility,
                            error)) {
        return false;
      }
    } else {
      continue;
    }
    coarse.push_back(std::move(child_coarsest));
    mergeVisibility(visibility, child_visibility);
  }
  writer_.setVisibility(node, visibility);
  if (options_.lod == LodMethod::kNone) return true;  // inner nodes without geometry of their own
  std::vector<LodLevel> levels = innerLevels(std::move(coarse), box, region);
  // As buildInner: the coarsest error at least the children's coarsest
  // (theirs are written: the children come first).
  if (!levels.empty()) levels.back().error_m = std::max(levels.back().error_m, writer_.childrenCoarsestError(node));
  for (const LodLevel& l : levels) {
    if (!writer_.addLevel(node, dataset::MeshView::of(l.mesh), l.error_m, error)) return false;
    summary_.triangles_stored += l.mesh.triangleCount();
  }
  coarsest = hlodInput(levels);
  return true;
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
            " has " + attributes(layout_.normals, layout_.colors) +
            ": a dataset keeps the attributes it was built with";
    return false;
  }
  if (!prepare(dir, true, error)) return false;

  Cell fresh;
  if (!readInput(source, fresh, error)) return false;
  build_total_ = summary_.triangles_in + summary_.triangles_existing;

  // Grow the root cell towards the new data, the old root taking one octant
  // of each new root, until it holds every new centroid. Each new root is
  // made from the cube below it (grownCell), never halved back down from the
  // top: rounding then cannot move the old root out of its new parent.
  grown_cells_ = {old_cells_.cells[0]};
  while (!containsPoints(grown_cells_.back().region(), fresh.stats.centroids)) {
    if (grow_octants_.size() >= 64) {
      error = summary_.input + ": new data lies more than 2^64 root cells away from " + dir;
      return false;
    }
    const Box3 region = grown_cells_.back().region();
    int octant = 0;
    for (int a = 0; a < 3; ++a) {
      if (fresh.stats.centroids.min[a] < region.min[a]) octant |= 1 << a;  // the old root is the upper half
    }
    grown_cells_.push_back(grownCell(grown_cells_.back(), octant));
    grow_octants_.push_back(octant);
  }
  summary_.root_growth = static_cast<int>(grow_octants_.size());
  fresh.region = grown_cells_.back().region();
  fresh.cell_depth = 0;
  startWorkers();
  const OldRef root = grow_octants_.empty() ? OldRef{0, 0} : OldRef{-1, static_cast<int>(grow_octants_.size())};
  LodLevel coarsest;
  VisibilityCoefficients root_visibility;
  if (!mergeNode(root, fresh, dataset::kNoNode, nullptr, 0, coarsest, root_visibility, error)) return false;
  finishWorkers();
  old.close();
  return publish(dir, error);
}

bool appendToDataset(const std::string& dir, TriangleSource& source, const BuildOptions& options, BuildSummary& summary,
                     std::string& error, const ProgressFn& progress) {
  return timedBuild(summary, [&] {
    // The parameters of the first build, from its cells.tsc.
    dataset::DatasetReader probe;
    dataset::OctreeCells cells;
    if (!probe.open(dir, error) || !dataset::readOctreeCells(probe.dir(), probe.hierarchy(), cells, error)) {
      return false;
    }
    probe.close();
    BuildOptions o = withCellParameters(options, cells.parameters);
    o.output_dir = dir;
    Builder b(o, summary, progress);
    return b.runAppend(dir, source, error);
  });
}

}  // namespace tessera::builder
