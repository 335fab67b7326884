// Interim triangle sources for the builder until input/sources.h lands:
// a TriangleSource over a Mesh held in memory (tests, and the plant
// generator, which makes its whole mesh at once), and the builder's input
// spec parser. Neither streams a file: a mesh file is read whole by
// readMesh, so its memory is the file's, not the builder's budget.
#pragma once

#include <memory>
#include <string>

#include "common/mesh.h"
#include "input/sources.h"
#include "input/triangle_source.h"
#include "input/vertex_store.h"

namespace tessera::builder {

// Hands out the triangles of `mesh` (which it owns) in index order, with the
// mesh's normals and colours. Progress is in triangles.
class MeshTriangleSource : public TriangleSource {
 public:
  MeshTriangleSource(Mesh mesh, std::string description);
  bool next(TriangleBatch& out, std::size_t max_triangles) override;
  bool hasNormals() const override { return mesh_.hasNormals(); }
  bool hasColors() const override { return mesh_.hasColors(); }
  std::uint64_t progressDone() const override { return next_triangle_; }
  std::uint64_t progressTotal() const override { return mesh_.triangleCount(); }
  const ReadReport& report() const override { return report_; }
  std::string description() const override { return description_; }

 private:
  Mesh mesh_;
  std::string description_;
  std::size_t next_triangle_ = 0;
  ReadReport report_;
};

// `plant:TRIANGLES[:SEED]` (the plant generator), `iso:TRIANGLES[:SEED]`
// (the isosurface) or a mesh file path (OBJ, PLY, STL; streamed, with
// normals as `normals` says: sources.h). Under NormalOptions::Mode::kNone a
// generator's normals are dropped too. Throws InputError naming the spec and
// the valid forms.
std::unique_ptr<TriangleSource> openBuilderInput(const std::string& spec, const VertexStoreOptions& vertex_store = {},
                                                 const NormalOptions& normals = {});

}  // namespace tessera::builder
