// The out-of-core split (disk_split.h; iWalk, 000 ch. 3.1): the records counted
// per fine cell a few levels down, the split rules run on the counts, then one
// pass writes each record to its cell. Cost: two reads and one write a split.
#include "builder/disk_split.h"

#include <memory>

#include "builder/fine_cells.h"
#include "builder/spill_pass.h"

namespace tessera::builder {

// What one task of routeRecords wrote: a file per output it reached (its
// path, empty where none), the records in each, and their bytes.
struct DiskSplitter::RoutedFiles {
  std::vector<std::string> paths;
  std::vector<std::uint64_t> counts;
  std::uint64_t bytes = 0;
  std::string error;
};

// One pass over the cell's spill files by `tasks` tasks on the workers, task
// t reading the segments [t n / tasks, (t + 1) n / tasks) and removing them
// once read: each record goes to output route(record, segment, centroid,
// box, task, error) (kNoPlannedCell: stop with `error` set), into a file of
// that task's for that output, `buffer_bytes` buffered. So an output's files
// in task order hold its records in the input's order, whatever the number
// of tasks. The bytes written are counted in spill_bytes_written_.
template <class Route>
bool DiskSplitter::routeRecords(const Cell& cell, std::size_t tasks, std::size_t outputs, std::size_t buffer_bytes,
                                Route&& route, std::vector<RoutedFiles>& files, std::string& error) {
  const std::size_t rb = layout_.recordBytes();
  const std::size_t n = cell.segments.size();
  files.assign(tasks, RoutedFiles{});
  pool_.runAll(tasks, [&](std::size_t t) {
    RoutedFiles& part = files[t];
    part.paths.resize(outputs);
    part.counts.resize(outputs);
    std::vector<std::unique_ptr<SpillWriter>> outs(outputs);
    const bool ok = forEachRecord(cell.segments, t * n / tasks, (t + 1) * n / tasks, layout_, plan_.batch_triangles,
                                  options_.cancel, part.error, AfterRead::kRemove,
                                  [&](const std::uint8_t* rec, std::size_t s, const glm::dvec3& c, const Box3& b) {
                                    const std::uint32_t o = route(rec, s, c, b, t, part.error);
                                    if (o == kNoPlannedCell) return false;
                                    if (!outs[o]) {
                                      outs[o] = std::make_unique<SpillWriter>();
                                      part.paths[o] = new_spill_path_();
                                      if (!outs[o]->open(part.paths[o], buffer_bytes, part.error)) return false;
                                    }
                                    ++part.counts[o];
                                    part.bytes += rb;
                                    return outs[o]->append(rec, rb, part.error);
                                  });
    if (!ok) return;
    for (auto& o : outs) {
      if (o && !o->close(part.error)) return;
    }
  });
  for (const RoutedFiles& part : files) {
    if (!part.error.empty()) {
      error = part.error;
      return false;
    }
    spill_bytes_written_ += part.bytes;
  }
  return true;  // the cell's files were removed as they were read
}

bool DiskSplitter::splitOctants(const Cell& cell, const glm::dvec3& mid, std::array<Cell, 8>& children,
                                std::string& error) {
  // A task per segment.
  const std::size_t n = cell.segments.size();
  std::vector<std::array<CellStats, 8>> stats(n);
  std::vector<RoutedFiles> files;
  if (!routeRecords(
          cell, n, 8, plan_.spill_buffer_bytes,
          [&](const std::uint8_t*, std::size_t, const glm::dvec3& c, const Box3& b, std::size_t t, std::string&) {
            const int o = octantOf(c, mid);
            stats[t][o].add(c, b);
            return static_cast<std::uint32_t>(o);
          },
          files, error)) {
    return false;
  }
  for (std::size_t s = 0; s < n; ++s) {
    for (int o = 0; o < 8; ++o) {
      if (files[s].paths[o].empty()) continue;
      children[o].segments.push_back(files[s].paths[o]);
      children[o].stats.add(stats[s][o]);
    }
  }
  for (int o = 0; o < 8; ++o) {
    children[o].region = octantRegion(cell.region, mid, o);
    children[o].cell_depth = cell.cell_depth + 1;
  }
  return true;
}

bool DiskSplitter::split(Cell& cell, TreeNode& node, Frontier& frontier, std::string& error) {
  node.box = cell.stats.loose;
  if (loadable(cell.stats) || shrinkRegion(cell.stats, options_.max_cell_depth, cell.region, cell.cell_depth)) {
    frontier.emplace_back(std::move(cell), &node);  // loaded whole; its split rules run again in memory
    return true;
  }
  return splitLevels(cell, node, frontier, error);
}

// A cell of a split's plan: loaded next, or split on disk again when the
// plan's levels do not reach far enough to separate it.
struct DiskSplitter::PlannedCell {
  Cell cell;
  TreeNode* node = nullptr;
  bool load = false;
  std::uint32_t first_fine = 0, fine_count = 0;  // its cells of the count
};

// Splitting level by level wrote every record once per level (the 50M
// plant at --memory 1G: 13 GB of spill files for 3 GB of records). Here one
// pass counts the records per cell `levels` octree levels down (a few MiB
// of stats), the split rules run on those counts as they would on the
// records (the same cells, stats, shrink steps and depth cap: the same
// tree), and a second pass writes each record once, to the cell it ends
// in. Deeper than the counted levels, a cell is split on disk again.
bool DiskSplitter::splitLevels(Cell& cell, TreeNode& node, Frontier& frontier, std::string& error) {
  // Levels: at most 5 (32768 cells), while a count per group and their sum
  // fit in a quarter of the loaded cells' share (nothing is loaded yet).
  const std::size_t groups = segmentGroups(cell);
  int levels = 5;
  while (levels > 1 &&
         (groups + 1) * (std::size_t{1} << (3 * levels)) * sizeof(CellStats) > plan_.loaded_budget_bytes / 4) {
    --levels;
  }
  std::vector<CellStats> fine;
  if (!countFineCells(cell, levels, fine, error)) return false;
  // The writers of a pass: at most what the level-by-level split used
  // (8 per group at spill_buffer_bytes), none under 16 KiB, and few enough file
  // descriptors.
  const std::size_t max_cells = std::min<std::size_t>(8 * plan_.spill_buffer_bytes / (16u << 10), 512 / groups);
  std::vector<PlannedCell> planned;
  for (;;) {
    planned.clear();
    plan(fine, levels, cell.region, cell.cell_depth, 0, 0, nullptr, planned);
    if (planned.size() <= max_cells || levels == 1) break;
    std::vector<CellStats> coarser(fine.size() / 8);  // one level less
    for (std::size_t i = 0; i < fine.size(); ++i) coarser[i / 8].add(fine[i]);
    fine.swap(coarser);
    --levels;
  }
  planned.clear();
  plan(fine, levels, cell.region, cell.cell_depth, 0, 0, &node, planned);
  std::vector<std::uint32_t> planned_of_fine(fine.size(), kNoPlannedCell);
  for (std::size_t p = 0; p < planned.size(); ++p) {
    for (std::uint32_t i = 0; i < planned[p].fine_count; ++i) {
      planned_of_fine[planned[p].first_fine + i] = static_cast<std::uint32_t>(p);
    }
  }
  if (!distribute(cell, levels, planned_of_fine, planned, error)) return false;
  for (PlannedCell& p : planned) {
    if (p.load) {
      frontier.emplace_back(std::move(p.cell), p.node);
    } else if (!split(p.cell, *p.node, frontier, error)) {
      return false;
    }
  }
  return true;
}

// The split rules of split() on the counts: `region` (at `cell_depth`,
// `rel` levels below the counted cell, its cells from `prefix` on) is split
// into octants; each is planned to be loaded, split further here, or split
// on disk again. Appends the planned cells in depth-first order; makes the
// tree under `node` unless it is null (then it only counts).
void DiskSplitter::plan(const std::vector<CellStats>& fine, int levels, const Box3& region, int cell_depth, int rel,
                        std::uint64_t prefix, TreeNode* node, std::vector<PlannedCell>& planned) const {
  if (node) {
    node->region = region;
    node->cell_depth = cell_depth;
    node->shaped = true;
  }
  for (int o = 0; o < 8; ++o) {
    const std::uint64_t path = prefix << 3 | static_cast<std::uint64_t>(o);
    const int shift = 3 * (levels - rel - 1);
    PlannedCell p;
    p.first_fine = static_cast<std::uint32_t>(path << shift);
    p.fine_count = std::uint32_t{1} << shift;
    for (std::uint32_t i = 0; i < p.fine_count; ++i) p.cell.stats.add(fine[p.first_fine + i]);
    if (p.cell.stats.count == 0) continue;
    p.cell.region = octantRegion(region, o);
    p.cell.cell_depth = cell_depth + 1;
    if (node) {
      auto c = std::make_unique<TreeNode>();
      c->parent = node;
      c->depth = node->depth + 1;
      c->box = p.cell.stats.loose;
      p.node = c.get();
      node->children.push_back(std::move(c));
      ++node->children_pending;
    }
    Box3 shrunk = p.cell.region;
    int shrunk_depth = p.cell.cell_depth;
    std::uint64_t shrunk_path = path;
    if (loadable(p.cell.stats)) {
      p.load = true;
    } else if (shrinkRegion(p.cell.stats, options_.max_cell_depth, shrunk, shrunk_depth, &shrunk_path)) {
      p.load = true;  // the depth cap: loaded whole, as split() hands it on
      p.cell.region = shrunk;
      p.cell.cell_depth = shrunk_depth;
    } else if (const int shrunk_rel = rel + 1 + (shrunk_depth - p.cell.cell_depth); shrunk_rel < levels) {
      plan(fine, levels, shrunk, shrunk_depth, shrunk_rel, shrunk_path, p.node, planned);
      continue;  // its octants are planned instead
    }
    planned.push_back(std::move(p));  // split on disk again when !load: split() redoes its rules
  }
}

bool DiskSplitter::countFineCells(const Cell& cell, int levels, std::vector<CellStats>& fine, std::string& error) {
  const std::size_t n = cell.segments.size();
  const std::size_t groups = segmentGroups(cell);
  std::vector<std::vector<CellStats>> counts(groups);
  std::vector<std::string> errors(groups);
  pool_.runAll(groups, [&](std::size_t g) {
    std::vector<CellStats>& mine = counts[g];
    mine.resize(std::size_t{1} << (3 * levels));
    forEachRecord(cell.segments, g * n / groups, (g + 1) * n / groups, layout_, plan_.batch_triangles, options_.cancel,
                  errors[g], AfterRead::kKeep,
                  [&, grid = FineCellGrid(cell.region, levels)](const std::uint8_t*, std::size_t, const glm::dvec3& c,
                                                                const Box3& b) {
                    mine[grid.cellOf(c)].add(c, b);
                    return true;
                  });
  });
  for (std::size_t g = 0; g < groups; ++g) {
    if (!errors[g].empty()) {
      error = errors[g];
      return false;
    }
  }
  fine = std::move(counts[0]);
  for (std::size_t g = 1; g < groups; ++g) {
    for (std::size_t i = 0; i < fine.size(); ++i) fine[i].add(counts[g][i]);
  }
  return true;
}

bool DiskSplitter::distribute(const Cell& cell, int levels, const std::vector<std::uint32_t>& planned_of_fine,
                              std::vector<PlannedCell>& planned, std::string& error) {
  // Groups of consecutive segments, each writing a file per planned cell.
  const std::size_t buffer_bytes =
      std::clamp<std::size_t>(8 * plan_.spill_buffer_bytes / planned.size(), 16u << 10, plan_.spill_buffer_bytes);
  std::vector<RoutedFiles> files;
  if (!routeRecords(
          cell, segmentGroups(cell), planned.size(), buffer_bytes,
          [&, grid = FineCellGrid(cell.region, levels)](const std::uint8_t*, std::size_t s, const glm::dvec3& c,
                                                        const Box3&, std::size_t, std::string& why) {
            const std::uint32_t p = planned_of_fine[grid.cellOf(c)];
            if (p == kNoPlannedCell) {
              why = cell.segments[s] + ": a record lies in a cell the count found empty (the file changed)";
            }
            return p;
          },
          files, error)) {
    return false;
  }
  for (std::size_t p = 0; p < planned.size(); ++p) {
    std::uint64_t written = 0;
    for (const RoutedFiles& part : files) {
      if (part.paths[p].empty()) continue;
      planned[p].cell.segments.push_back(part.paths[p]);
      written += part.counts[p];
    }
    if (written != planned[p].cell.stats.count) {
      error = cell.segments.front() + ": the second pass over the cell's spill files found " + std::to_string(written) +
              " records where the count found " + std::to_string(planned[p].cell.stats.count) + " (the files changed)";
      return false;
    }
  }
  return true;
}

}  // namespace tessera::builder
