// The dataset directory of a build (output_dir.h): the writer's options, the
// cell parameters both ways, node cells, and the Builder's prepare (writer and
// spill directory opened) and publish. Cost: a few fields and one listing.
#include "builder/output_dir.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include <unistd.h>

#include "builder/builder.h"

namespace tessera::builder {
namespace {

const char* lodMethodName(LodMethod m) {
  switch (m) {
    case LodMethod::kMeshopt:
      return "meshopt";
    case LodMethod::kCluster:
      return "cluster";
    case LodMethod::kNone:
      return "none";
  }
  return "none";
}

// dataset.json's build_options "normals".
std::string normalsOrigin(const BuildOptions& options, const SpillLayout& layout) {
  if (!layout.normals) return "none";
  if (options.level_normals_crease_deg < 0.0) return "the input's";
  char buf[96];
  std::snprintf(buf, sizeof buf, "computed (crease angle %g deg), on every level from its own triangles",
                options.level_normals_crease_deg);
  return buf;
}

}  // namespace

std::string trimmedDir(const std::string& dir) {
  std::string out = dir;
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  return out;
}

dataset::WriterOptions writerOptions(const BuildOptions& options, const SpillLayout& layout, bool overwrite) {
  dataset::WriterOptions wo;
  wo.has_normals = layout.normals;
  wo.has_colors = layout.colors;
  wo.overwrite = overwrite;
  wo.compress = options.compress;
  wo.build_options = {{"max_triangles_per_leaf", options.max_triangles_per_leaf},
                      {"max_cell_depth", options.max_cell_depth},
                      {"lod", lodMethodName(options.lod)},
                      {"normals", normalsOrigin(options, layout)},
                      {"partition", "octree, triangles by centroid, loose boxes"},
                      {"visibility", options.visibility
                                         ? "leaves: coverage at 64x64 (iWalk 3.2), inner: max of children"
                                         : "not computed (255)"},
                      {"normal_cones", options.visibility ? "leaves: area-weighted, -1 over 90 degrees; inner: -1"
                                                          : "not computed (cos -1)"}};
  wo.normal_bits = options.normal_bits;
  return wo;
}

dataset::CellBuildParameters cellParameters(const BuildOptions& options) {
  dataset::CellBuildParameters cp;
  cp.max_triangles_per_leaf = static_cast<std::uint32_t>(options.max_triangles_per_leaf);
  cp.max_cell_depth = static_cast<std::uint8_t>(options.max_cell_depth);
  cp.lod_meshopt = options.lod == LodMethod::kMeshopt;
  cp.lod_cluster = options.lod == LodMethod::kCluster;
  cp.visibility = options.visibility;
  cp.compress = options.compress;
  cp.normal_bits = static_cast<std::uint8_t>(options.normal_bits);
  return cp;
}

BuildOptions withCellParameters(const BuildOptions& options, const dataset::CellBuildParameters& parameters) {
  BuildOptions o = options;
  o.max_triangles_per_leaf = parameters.max_triangles_per_leaf;
  o.max_cell_depth = parameters.max_cell_depth;
  o.lod = parameters.lod_cluster   ? LodMethod::kCluster
          : parameters.lod_meshopt ? LodMethod::kMeshopt
                                   : LodMethod::kNone;
  o.visibility = parameters.visibility;
  o.compress = parameters.compress;
  o.normal_bits = parameters.normal_bits;
  return o;
}

dataset::OctreeCell cellOf(const Box3& region, int cell_depth) {
  dataset::OctreeCell c;
  c.min = region.min;
  c.size_m = region.max.x - region.min.x;
  c.cell_depth = static_cast<std::uint8_t>(std::clamp(cell_depth, 0, 255));
  return c;
}

std::uint64_t directoryBytes(const std::string& dir) {
  std::uint64_t bytes = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) bytes += entry.file_size();
  }
  return bytes;
}

bool Builder::prepare(const std::string& dir, bool overwrite, std::string& error) {
  const std::string out = trimmedDir(dir);
  if (out.empty()) {
    error = "no output directory given";
    return false;
  }
  const bool planned = planBuild(options_, layout_.recordBytes(), plan_, error);
  summary_.threads = plan_.threads;
  summary_.memory_note = plan_.memory_note;
  if (!planned) return false;
  applyPlan(plan_);

  if (!writer_.open(out, writerOptions(options_, layout_, overwrite), error)) return false;
  writer_.setCellParameters(cellParameters(options_));
  payload_options_ = writer_.payloadOptions();
  const std::string spill_path =
      options_.spill_dir.empty() ? out + ".spill-" + std::to_string(::getpid()) : options_.spill_dir;
  if (!spill_.create(spill_path, options_.spill_dir.empty(), error)) return false;
  return true;
}

bool Builder::publish(const std::string& dir, std::string& error) {
  if (options_.visibility && !visibility_.available()) {
    summary_.visibility_note = visibility_.unavailableReason() + "; visibility coefficients left at 255";
    writer_.setBuildOption("visibility", "not computed (255): " + visibility_.unavailableReason());
  }
  if (!writer_.finish(error)) return false;
  summary_.dataset_bytes += directoryBytes(dir);
  return true;
}

}  // namespace tessera::builder
