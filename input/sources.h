// Where the dataset builder's triangles come from: mesh files of any size,
// read in one streaming pass, and the built-in generators, each a
// TriangleSource (input/triangle_source.h).
//
// Memory: an STL source holds one read buffer (1 MiB) and a few thousand
// facets. OBJ and PLY faces name vertices by index, so their sources keep
// every vertex read so far (24 bytes per vertex for positions, plus 12 for
// normals and (PLY) 4 for colours, so 24-40 bytes per vertex) in a store
// bounded by VertexStoreOptions::memory_bytes: beyond it the vertices spill
// to an unlinked temporary file read back through a block cache of that
// size (vertex_store.h). Besides, each holds the 1 MiB buffer and a chunk of
// 8192 pending triangles. Faces are never held.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "common/crease_normals.h"

#include "input/plant_generator.h"
#include "input/triangle_source.h"
#include "input/vertex_store.h"

namespace tessera {

// How a streamed mesh file gets its normals.
struct NormalOptions {
  enum class Mode { kAuto, kNone };
  Mode mode = Mode::kAuto;
  double crease_angle_deg = kDefaultCreaseAngleDeg;
  // Memory of the normal pass's groups (a window and the store of finished
  // ones, half each); the store spills to VertexStoreOptions::spill_dir.
  std::uint64_t memory_bytes = VertexStoreOptions::kDefaultMemoryBytes;
  // Called during the normal pass with bytes read and the file's size.
  std::function<void(std::uint64_t done, std::uint64_t total)> progress;
};

// Opens a mesh file by extension (.obj, .ply, .stl, case-insensitive) and
// reads its header. Throws InputError naming the file and the valid
// extensions for another extension, and for a file that cannot be opened or
// whose header is bad. The stream holds exactly the triangles that
// readMesh() keeps for the same file (as corner positions), with the same
// counts in report() once the end is reached, except that:
//  - OBJ: a face that names a vertex defined after it is dropped as an index
//    out of range (readObj accepts it); file normals are used only when a
//    "vn" line comes before the first face; vertex colours ("v x y z r g
//    b") cost a scan of the file's vertices first (their 0..1 or 0..255
//    scale is the whole file's), made only when the first vertex has one;
//  - PLY: a face element before the vertex element is refused;
//  - STL: facet normals become the corners' normals (recomputed from the
//    corners where the facet normal is zero, not finite or not unit).
// Corners without a file normal get their triangle's flat normal.
// Progress is in bytes of the file. `vertex_store` bounds the memory of OBJ
// and PLY vertices and names the spill directory (STL needs neither); the
// triangles are bit-identical whether or not the vertices spill. Errors of
// the spill file (a full disk) throw InputError naming it.
//
// Normals (`normals`): a file's own where every corner has a usable one;
// otherwise the crease-angle rule of common/crease_normals.h computes them,
// giving the normals applyCreaseNormals() gives the Mesh readMesh() reads
// (a corner without a usable file normal, in a file that has them, gets the
// rule's normal for its vertex, where the Mesh path recomputes every normal
// of such a file). That costs a pass over the file before the first batch
// (normal_table.h): for OBJ and PLY one per window of vertices that
// NormalOptions::memory_bytes holds, for STL one, with welding; an STL file
// whose distinct positions do not fit keeps its facet normals (flat) and
// says so in normalsNote(). kNone: no normals at all, the file's dropped.
std::unique_ptr<TriangleSource> openTriangleSource(const std::string& path, const VertexStoreOptions& vertex_store = {},
                                                   const NormalOptions& normals = {});

// The built-in plant, streamed unit by unit (the ground, each plot's racks,
// each cell, the bridges, the filler): the same triangles, in the same order,
// as generatePlant(options), with normals and colours, holding one unit at a
// time. Opening costs the generator's counting passes (O(items)). Progress
// is in triangles.
std::unique_ptr<TriangleSource> plantSource(const PlantOptions& options);

}  // namespace tessera
