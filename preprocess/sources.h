// Where the dataset builder's triangles come from: mesh files of any size,
// read in one streaming pass, and the built-in generators, each a
// TriangleSource (preprocess/triangle_source.h).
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

#include <memory>
#include <string>

#include "preprocess/plant_generator.h"
#include "preprocess/triangle_source.h"
#include "preprocess/vertex_store.h"

namespace tessera {

// Opens a mesh file by extension (.obj, .ply, .stl, case-insensitive) and
// reads its header. Throws InputError naming the file and the valid
// extensions for another extension, and for a file that cannot be opened or
// whose header is bad. The stream holds exactly the triangles that
// readMesh() keeps for the same file (as corner positions), with the same
// counts in report() once the end is reached, except that:
//  - OBJ: a face that names a vertex defined after it is dropped as an index
//    out of range (readObj accepts it); file normals are used only when a
//    "vn" line comes before the first face; OBJ vertex colours are not
//    streamed;
//  - PLY: a face element before the vertex element is refused;
//  - STL: facet normals become the corners' normals (recomputed from the
//    corners where the facet normal is zero, not finite or not unit).
// Corners without a file normal get their triangle's flat normal.
// Progress is in bytes of the file. `vertex_store` bounds the memory of OBJ
// and PLY vertices and names the spill directory (STL needs neither); the
// triangles are bit-identical whether or not the vertices spill. Errors of
// the spill file (a full disk) throw InputError naming it.
std::unique_ptr<TriangleSource> openTriangleSource(const std::string& path,
                                                   const VertexStoreOptions& vertex_store = {});

// The built-in plant, streamed unit by unit (the ground, each plot's racks,
// each cell, the bridges, the filler): the same triangles, in the same order,
// as generatePlant(options), with normals and colours, holding one unit at a
// time. Opening costs the generator's counting passes (O(items)). Progress
// is in triangles.
std::unique_ptr<TriangleSource> plantSource(const PlantOptions& options);

}  // namespace tessera
