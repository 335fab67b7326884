// MeshTriangleSource: a Mesh handed out in batches of triangle soup; and the
// builder's input spec (plant generator or a mesh file). Cost: O(triangles).
#include "builder/mesh_triangle_source.h"

#include <charconv>

#include "input/isosurface_generator.h"
#include "input/mesh_reader.h"
#include "input/plant_generator.h"
#include "input/sources.h"

namespace tessera::builder {

MeshTriangleSource::MeshTriangleSource(Mesh mesh, std::string description)
    : mesh_(std::move(mesh)), description_(std::move(description)) {
  report_.triangles = mesh_.triangleCount();
}

bool MeshTriangleSource::next(TriangleBatch& out, std::size_t max_triangles) {
  out.clear();
  const std::size_t total = mesh_.triangleCount();
  const std::size_t end = std::min(total, next_triangle_ + max_triangles);
  for (std::size_t t = next_triangle_; t < end; ++t) {
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = mesh_.indices[3 * t + c];
      out.corners.push_back(mesh_.positions[v]);
      if (mesh_.hasNormals()) out.normals.push_back(mesh_.normals[v]);
      if (mesh_.hasColors()) out.colors.push_back(mesh_.colors[v]);
    }
  }
  next_triangle_ = end;
  return !out.corners.empty();
}

namespace {

bool parseU64(const std::string& s, std::uint64_t& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty();
}

}  // namespace

namespace {

// "NAME:TRIANGLES[:SEED]" -> (triangles, seed); false when malformed.
bool parseGenerator(const std::string& rest, std::uint64_t& triangles, std::uint64_t& seed) {
  const std::size_t colon = rest.find(':');
  seed = 1;
  return parseU64(rest.substr(0, colon), triangles) &&
         (colon == std::string::npos || parseU64(rest.substr(colon + 1), seed)) && triangles > 0;
}

// A generator's stream without its normals (--normals none).
class WithoutNormals final : public TriangleSource {
 public:
  explicit WithoutNormals(std::unique_ptr<TriangleSource> in) : in_(std::move(in)) {}
  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    const bool more = in_->next(out, max_triangles);
    out.normals.clear();
    return more;
  }
  bool hasNormals() const override { return false; }
  bool hasColors() const override { return in_->hasColors(); }
  std::uint64_t progressDone() const override { return in_->progressDone(); }
  std::uint64_t progressTotal() const override { return in_->progressTotal(); }
  const ReadReport& report() const override { return in_->report(); }
  std::string description() const override { return in_->description(); }
  std::string normalsNote() const override { return "none (--normals none; the generator's dropped)"; }

 private:
  std::unique_ptr<TriangleSource> in_;
};

std::unique_ptr<TriangleSource> generated(std::unique_ptr<TriangleSource> in, const NormalOptions& normals) {
  if (normals.mode == NormalOptions::Mode::kNone) return std::make_unique<WithoutNormals>(std::move(in));
  return in;
}

}  // namespace

// Every input is streamed: the generators unit by unit (plant) or slab by
// slab (isosurface), mesh files through the readers' resumable parsers.
std::unique_ptr<TriangleSource> openBuilderInput(const std::string& spec, const VertexStoreOptions& vertex_store,
                                                 const NormalOptions& normals) {
  if (spec.rfind("plant:", 0) == 0) {
    PlantOptions po;
    if (!parseGenerator(spec.substr(6), po.target_triangles, po.seed)) {
      throw InputError(spec + ": expected plant:TRIANGLES[:SEED] with positive integers, e.g. plant:2000000:1");
    }
    return generated(plantSource(po), normals);
  }
  if (spec.rfind("iso:", 0) == 0) {
    IsosurfaceOptions io;
    if (!parseGenerator(spec.substr(4), io.target_triangles, io.seed)) {
      throw InputError(spec + ": expected iso:TRIANGLES[:SEED] with positive integers, e.g. iso:2000000:1");
    }
    return generated(isosurfaceSource(io), normals);
  }
  return openTriangleSource(spec, vertex_store, normals);  // throws InputError naming the file and the valid extensions
}

}  // namespace tessera::builder
