// The OBJ and PLY parsers as the streaming sources drive them: one pass over
// the file, a little at a time. The vertices read so far stay in vertices()
// (faces may name any earlier vertex), in memory up to a budget and in a
// spill file beyond it (vertex_store.h); triangles wait in
// assembly().corners, raw and unchecked, until the caller takes them and
// calls clearPending(). readObj()/readPly() run the same parsers to the end,
// with every array in assembly(). Private to input/. One instance per
// thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <glm/vec3.hpp>

#include "input/mesh_assembly.h"
#include "input/vertex_store.h"

namespace tessera {

class IndexedParser {
 public:
  virtual ~IndexedParser() = default;
  // Parses on until at least `min_triangles` triangles are pending or the file
  // ends; false once the file has ended (triangles may still be pending).
  // Throws InputError as the Mesh readers do.
  virtual bool parseMore(std::size_t min_triangles) = 0;
  // Pending corners and the counts of faces dropped while parsing; its
  // vertex arrays stay empty.
  virtual MeshAssembly& assembly() = 0;
  // Every vertex read so far, by index; its layout has colours iff
  // hasColors().
  virtual VertexStore& vertices() = 0;
  // The file's normal for pending corner k (an index into corners) whose
  // vertex is `v` (fetched from vertices()); false when the file gives that
  // corner none (a normal index out of range too). May read the spill file.
  virtual bool cornerNormal(std::size_t k, const StoredVertex& v, glm::vec3& out) = 0;
  virtual void clearPending() = 0;
  // Whether corners carry file normals or colours; fixed once the first
  // triangle has been parsed (OBJ: a "vn" line before the first face).
  virtual bool hasNormals() const = 0;
  virtual bool hasColors() const = 0;
  virtual std::uint64_t offset() const = 0;
  virtual std::uint64_t size() const = 0;
  virtual std::string description() const = 0;  // "a.ply (binary little-endian PLY)"
};

// Open the file and parse the header (PLY) or up to the first face (OBJ).
// Throw InputError for a file that cannot be read. A PLY file whose face or
// tristrips element comes before its vertex element cannot be streamed and is
// refused (readPly reads it).
// `options` sets the memory of the vertex stores and where they spill.
std::unique_ptr<IndexedParser> openObjParser(const std::string& path, const VertexStoreOptions& options);
std::unique_ptr<IndexedParser> openPlyParser(const std::string& path, const VertexStoreOptions& options);

}  // namespace tessera
