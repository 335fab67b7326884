// The dataset directory of a build (iWalk's HS file and node files, 000
// ch. 3.1): what the writer is told of the build, the cell parameters that
// `add` reads back, each node's cell. Cost: a few fields.
#pragma once

#include <cstdint>
#include <string>

#include "builder/dataset_builder.h"
#include "builder/spill_file.h"
#include "common/mesh.h"
#include "dataset/dataset_writer.h"
#include "dataset/octree_cells.h"

namespace tessera::builder {

// `dir` without its trailing slashes ("/" stays "/"; "" stays "").
std::string trimmedDir(const std::string& dir);

// The writer's options for a build of `options` whose records have
// `layout`'s attributes: encoding, and build_options as dataset.json shows them.
dataset::WriterOptions writerOptions(const BuildOptions& options, const SpillLayout& layout, bool overwrite);

// cells.tsc's record of the parameters a build used, and `options` with
// those parameters in place of its own (what `add` builds with).
dataset::CellBuildParameters cellParameters(const BuildOptions& options);
BuildOptions withCellParameters(const BuildOptions& options, const dataset::CellBuildParameters& parameters);

// A node's cell in cells.tsc: the cube `region` (its x extent is the edge)
// after `cell_depth` subdivisions, clamped to 0 .. 255.
dataset::OctreeCell cellOf(const Box3& region, int cell_depth);

// The bytes of every regular file under `dir`.
std::uint64_t directoryBytes(const std::string& dir);

}  // namespace tessera::builder
