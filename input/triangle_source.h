// Streams of triangles for the out-of-core dataset builder: each input
// (a mesh file or a generator) is read in batches whose size the caller
// chooses, so the builder's memory is set by its budget, not by the input.
//
// A batch is a triangle soup: three corners per triangle, in world metres
// (double), with per-corner normals and colours when the input has them.
// Bad primitives are dropped and counted in report(), as the Mesh readers do.
// One source belongs to one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"
#include "input/mesh_reader.h"  // InputError, ReadReport

namespace tessera {

struct TriangleBatch {
  std::vector<glm::dvec3> corners;  // 3 per triangle
  std::vector<glm::vec3> normals;   // empty, or 3 per triangle (unit length)
  std::vector<Rgba8> colors;        // empty, or 3 per triangle
  std::size_t triangleCount() const { return corners.size() / 3; }
  void clear() {
    corners.clear();
    normals.clear();
    colors.clear();
  }
};

class TriangleSource {
 public:
  virtual ~TriangleSource() = default;
  // Replaces `out` with the next at most `max_triangles` triangles. Returns
  // false (and an empty batch) at the end. Throws InputError for input that
  // cannot be read on (naming the file and the line or byte offset).
  virtual bool next(TriangleBatch& out, std::size_t max_triangles) = 0;
  virtual bool hasNormals() const = 0;
  virtual bool hasColors() const = 0;
  // Progress: work done and total in the same unit (bytes of a file,
  // triangles of a generator); total 0 when unknown.
  virtual std::uint64_t progressDone() const = 0;
  virtual std::uint64_t progressTotal() const = 0;
  virtual const ReadReport& report() const = 0;
  // The unit of progressDone(): "B" for bytes of a file, else "tri".
  virtual const char* progressUnit() const { return "tri"; }
  // One line for summaries, e.g. "bunny.ply (binary little-endian PLY)".
  virtual std::string description() const = 0;
  // Where the normals came from, e.g. "computed (crease angle 40 deg)";
  // empty when the source has none to speak of (a generator's own).
  virtual std::string normalsNote() const { return {}; }
  // Whether every normal is computed by the crease rule (the input has none).
  virtual bool normalsComputed() const { return false; }
};

}  // namespace tessera
