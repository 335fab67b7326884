// Readers for small real meshes (OBJ, PLY ascii and binary, STL) into an in-memory
// Mesh. The streaming, out-of-core readers of the dataset builder build on
// these parsers.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "common/mesh.h"

namespace tessera {

// Refused input file. what() names the file, the line (text formats) or byte
// offset (binary formats), what was expected and what was found, e.g.
// `bunny.ply: byte 1234: file ends inside vertex 17 of 35947 (truncated?)`.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What a reader skipped; reading goes on past bad primitives and fails only
// when nothing usable remains.
struct ReadReport {
  std::uint64_t triangles = 0;           // triangles kept
  std::uint64_t polygons_split = 0;      // faces with > 3 corners fan-triangulated
  std::uint64_t degenerate_dropped = 0;  // repeated corner indices
  std::uint64_t bad_index_dropped = 0;   // corner index out of range
  std::uint64_t non_finite_dropped = 0;  // triangles touching a NaN/inf vertex
  std::string summary() const;
};

// The readers keep only vertices that some kept triangle uses (a file's
// unused or NaN vertices are dropped), so vertex counts can be below what a
// file declares. Normals are the file's when every kept vertex has a usable
// one, otherwise empty (the caller computes them with applyCreaseNormals, as
// loadScene does); colours are kept when every vertex has one.
// Record numbers in messages count from 0.
Mesh readObj(const std::string& path, ReadReport* report = nullptr);
Mesh readPly(const std::string& path, ReadReport* report = nullptr);
// Binary or ascii STL (told apart by the binary size formula, see
// stl_parser.h). STL shares no vertices: corners are welded where their
// positions are bit-identical; no normals (facet normals are not taken:
// the caller computes vertex normals); no colours.
Mesh readStl(const std::string& path, ReadReport* report = nullptr);
// Chooses the reader by extension (.obj, .ply, .stl, case-insensitive). Throws
// InputError naming the valid extensions otherwise.
Mesh readMesh(const std::string& path, ReadReport* report = nullptr);

}  // namespace tessera
