// Streaming sources for mesh files: STL facets and OBJ/PLY faces read a chunk
// at a time through the same parsers as the Mesh readers, checked with the
// same dropping rules, and handed out as triangle soup; OBJ/PLY vertices come
// from a bounded store that spills to disk (vertex_store.h). O(file size)
// time; memory as in sources.h.
#include <cassert>
#include <cctype>
#include <cmath>

#include <glm/geometric.hpp>

#include "preprocess/indexed_parser.h"
#include "preprocess/mesh_assembly.h"
#include "preprocess/sources.h"
#include "preprocess/stl_parser.h"

namespace tessera {

namespace {

// Parse chunk, fixed so that the stream does not depend on the batch sizes.
constexpr std::size_t kChunkTriangles = 8192;

bool finite(const glm::dvec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

// Unit normal of a triangle's plane, +z for one without area.
glm::vec3 flatNormal(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 n = glm::cross(b - a, c - a);
  const double len = glm::length(n);
  if (!(len > 0.0) || !std::isfinite(len)) return {0.0f, 0.0f, 1.0f};
  return glm::vec3(n / len);
}

// `n` made unit when it is finite and not zero; false otherwise.
bool usableNormal(glm::vec3 n, glm::vec3& out) {
  const double len = std::sqrt(double{n.x} * n.x + double{n.y} * n.y + double{n.z} * n.z);
  if (!std::isfinite(len) || len < 1e-20) return false;
  out = glm::vec3(static_cast<float>(n.x / len), static_cast<float>(n.y / len),
                  static_cast<float>(n.z / len));
  return true;
}

class StlSource final : public TriangleSource {
 public:
  explicit StlSource(const std::string& path) : parser_(path) {}

  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    assert(max_triangles > 0);
    out.clear();
    while (out.triangleCount() < max_triangles) {
      if (pos_ == facets_.size()) {
        facets_.clear();
        pos_ = 0;
        if (parser_.read(facets_, kChunkTriangles, report_) == 0) break;
      }
      const StlFacet& f = facets_[pos_++];
      const glm::dvec3& a = f.corners[0];
      const glm::dvec3& b = f.corners[1];
      const glm::dvec3& c = f.corners[2];
      if (!keepTriangle(report_, false, !(finite(a) && finite(b) && finite(c)),
                        a == b || b == c || a == c)) {
        continue;
      }
      // A facet normal off unit length by more than 1e-3 is not trusted.
      glm::vec3 n;
      const double len = glm::length(glm::dvec3(f.normal));
      if (!(std::fabs(len - 1.0) < 1e-3) || !usableNormal(f.normal, n)) n = flatNormal(a, b, c);
      for (int k = 0; k < 3; ++k) {
        out.corners.push_back(f.corners[k]);
        out.normals.push_back(n);
      }
      ++report_.triangles;
    }
    return out.triangleCount() > 0;
  }
  bool hasNormals() const override { return true; }
  bool hasColors() const override { return false; }
  std::uint64_t progressDone() const override { return parser_.offset(); }
  std::uint64_t progressTotal() const override { return parser_.size(); }
  const ReadReport& report() const override { return report_; }
  std::string description() const override {
    return parser_.path() + (parser_.binary() ? " (binary STL)" : " (ascii STL)");
  }

 private:
  StlParser parser_;
  ReadReport report_;
  std::vector<StlFacet> facets_;
  std::size_t pos_ = 0;
};

class IndexedSource final : public TriangleSource {
 public:
  explicit IndexedSource(std::unique_ptr<IndexedParser> parser) : parser_(std::move(parser)) {}

  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    assert(max_triangles > 0);
    out.clear();
    MeshAssembly& m = parser_->assembly();
    VertexStore& vertices = parser_->vertices();
    const bool normals = parser_->hasNormals();
    const bool colors = parser_->hasColors();
    StoredVertex v[3];
    while (out.triangleCount() < max_triangles) {
      if (pos_ >= m.corners.size()) {
        if (ended_) break;
        report_.polygons_split = m.report.polygons_split;
        parser_->clearPending();
        pos_ = 0;
        ended_ = !parser_->parseMore(kChunkTriangles);
        // Faces with fewer than three corners are counted by the parser.
        report_.polygons_split = m.report.polygons_split;
        report_.degenerate_dropped += m.report.degenerate_dropped;
        m.report.degenerate_dropped = 0;
        continue;
      }
      const std::size_t k = pos_;
      pos_ += 3;
      const std::uint64_t n = vertices.size();
      const std::uint32_t ia = m.corners[k], ib = m.corners[k + 1], ic = m.corners[k + 2];
      const bool bad_index = ia >= n || ib >= n || ic >= n;
      if (!bad_index) {
        vertices.get(ia, v[0]);
        vertices.get(ib, v[1]);
        vertices.get(ic, v[2]);
      }
      const bool non_finite =
          !bad_index && !(finite(v[0].position) && finite(v[1].position) && finite(v[2].position));
      if (!keepTriangle(report_, bad_index, non_finite, ia == ib || ib == ic || ia == ic)) continue;
      const glm::dvec3& a = v[0].position;
      const glm::dvec3& b = v[1].position;
      const glm::dvec3& c = v[2].position;
      out.corners.push_back(a);
      out.corners.push_back(b);
      out.corners.push_back(c);
      if (normals) {
        bool flat_done = false;
        glm::vec3 flat{};
        for (std::size_t j = 0; j < 3; ++j) {
          glm::vec3 file_normal, nrm;
          if (!parser_->cornerNormal(k + j, v[j], file_normal) || !usableNormal(file_normal, nrm)) {
            if (!flat_done) flat = flatNormal(a, b, c);
            flat_done = true;
            nrm = flat;
          }
          out.normals.push_back(nrm);
        }
      }
      if (colors) {
        out.colors.push_back(v[0].color);
        out.colors.push_back(v[1].color);
        out.colors.push_back(v[2].color);
      }
      ++report_.triangles;
    }
    return out.triangleCount() > 0;
  }
  bool hasNormals() const override { return parser_->hasNormals(); }
  bool hasColors() const override { return parser_->hasColors(); }
  std::uint64_t progressDone() const override { return parser_->offset(); }
  std::uint64_t progressTotal() const override { return parser_->size(); }
  const ReadReport& report() const override { return report_; }
  std::string description() const override { return parser_->description(); }

 private:
  std::unique_ptr<IndexedParser> parser_;
  ReadReport report_;
  std::size_t pos_ = 0;  // next pending corner
  bool ended_ = false;
};

}  // namespace

std::unique_ptr<TriangleSource> openTriangleSource(const std::string& path, const VertexStoreOptions& options) {
  const std::string ext = meshExtension(path);
  if (ext == ".stl") return std::make_unique<StlSource>(path);
  if (ext == ".obj") return std::make_unique<IndexedSource>(openObjParser(path, options));
  if (ext == ".ply") return std::make_unique<IndexedSource>(openPlyParser(path, options));
  refuseMeshExtension(path, ext);
}

}  // namespace tessera
