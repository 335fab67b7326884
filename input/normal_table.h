// Normals for streamed inputs that have none: the smoothing groups of every
// vertex (common/crease_normals.h), gathered by a pass over the whole file
// before the builder's own pass, so that a corner's normal is the one the
// in-memory path gives the same vertex.
//
// OBJ and PLY (IndexedNormalTable): groups by the file's vertex index. The
// pass reads the file through a parser of its own, accumulating the groups
// of one window of vertex indices at a time in memory; a file whose vertices
// do not fit one window is read once per window. Finished windows go to a
// RecordStore (vertex_store.h) that spills to disk past its budget, read
// back by index like the vertices.
//
// STL (StlNormalTable): facets share no vertices, so corners are welded by
// bit-identical position, as readStl does, in a hash map of positions to
// groups. A file whose distinct positions do not fit the budget keeps its
// facet normals (flat shading) and says so in note().
//
// Both apply the readers' dropping rules (index out of range, a non-finite
// corner, repeated corners) so that dropped triangles add nothing.
// Errors reading the file throw InputError. One instance per thread.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "common/crease_normals.h"
#include "input/indexed_parser.h"
#include "input/vertex_store.h"

namespace tessera {

using ProgressBytes = std::function<void(std::uint64_t done, std::uint64_t total)>;

class IndexedNormalTable {
 public:
  // `open` opens a fresh parser of the file (called once per window).
  // `options.memory_bytes` bounds the window and the store of finished
  // groups (half each); `options.spill_dir` is where the store spills.
  // `progress`, when set, is called now and then with the bytes read in the
  // current pass and the file's size.
  IndexedNormalTable(const std::function<std::unique_ptr<IndexedParser>()>& open, const CreaseNormalRule& rule,
                     const VertexStoreOptions& options, const ProgressBytes& progress);

  // The groups of vertex `index`; zero groups for an index the file does not
  // have (the caller drops such triangles anyway).
  void get(std::uint64_t index, NormalSlots& out);
  int passes() const { return passes_; }

 private:
  MemoryBudget budget_;
  std::unique_ptr<RecordStore> store_;
  int passes_ = 0;
};

class StlNormalTable {
 public:
  // Reads the STL file at `path` to its end, welding corners in at most
  // `memory_bytes` of map.
  StlNormalTable(const std::string& path, const CreaseNormalRule& rule, std::uint64_t memory_bytes,
                 const ProgressBytes& progress);

  // False when the file did not fit (use facet normals then).
  bool complete() const { return complete_; }
  // The groups of a corner at `position` (complete() only).
  const NormalSlots& at(const glm::dvec3& position) const;
  const std::string& note() const { return note_; }

 private:
  struct Hash {
    std::size_t operator()(const glm::dvec3& p) const;
  };
  std::unordered_map<glm::dvec3, NormalSlots, Hash> groups_;
  NormalSlots none_;
  bool complete_ = true;
  std::string note_;
};

}  // namespace tessera
