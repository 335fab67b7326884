// Streaming sources for mesh files: STL facets and OBJ/PLY faces read a chunk
// at a time through the same parsers as the Mesh readers, checked with the
// same dropping rules, and handed out as triangle soup; OBJ/PLY vertices come
// from a bounded store that spills to disk (vertex_store.h). O(file size)
// time; memory as in sources.h.
#include <cassert>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>

#include <glm/geometric.hpp>

#include "input/indexed_parser.h"
#include "input/mesh_assembly.h"
#include "input/normal_table.h"
#include "input/sources.h"
#include "input/stl_parser.h"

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
  out = glm::vec3(static_cast<float>(n.x / len), static_cast<float>(n.y / len), static_cast<float>(n.z / len));
  return true;
}

std::string creaseNote(const CreaseNormalRule& rule) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "computed (crease angle %g deg)", rule.creaseAngleDeg());
  return buf;
}

class StlSource final : public TriangleSource {
 public:
  StlSource(const std::string& path, const NormalOptions& normals)
      : parser_(path), rule_(normals.crease_angle_deg), mode_(normals.mode) {
    if (mode_ == NormalOptions::Mode::kNone) {
      note_ = "none (--normals none)";
      return;
    }
    table_ = std::make_unique<StlNormalTable>(path, rule_, normals.memory_bytes, normals.progress);
    note_ = table_->complete() ? creaseNote(rule_) : "facet normals: " + table_->note();
  }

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
      if (!keepTriangle(report_, false, !(finite(a) && finite(b) && finite(c)), a == b || b == c || a == c)) {
        continue;
      }
      for (int k = 0; k < 3; ++k) out.corners.push_back(f.corners[k]);
      if (mode_ == NormalOptions::Mode::kNone) {
        // no normals
      } else if (table_->complete()) {
        for (int k = 0; k < 3; ++k) {
          glm::vec3 n;
          rule_.cornerNormal(a, b, c, table_->at(f.corners[k]), n);
          out.normals.push_back(n);
        }
      } else {
        // A facet normal off unit length by more than 1e-3 is not trusted.
        glm::vec3 n;
        const double len = glm::length(glm::dvec3(f.normal));
        if (!(std::fabs(len - 1.0) < 1e-3) || !usableNormal(f.normal, n)) n = flatNormal(a, b, c);
        for (int k = 0; k < 3; ++k) out.normals.push_back(n);
      }
      ++report_.triangles;
    }
    return out.triangleCount() > 0;
  }
  bool hasNormals() const override { return mode_ != NormalOptions::Mode::kNone; }
  bool hasColors() const override { return false; }
  std::uint64_t progressDone() const override { return parser_.offset(); }
  std::uint64_t progressTotal() const override { return parser_.size(); }
  const char* progressUnit() const override { return "B"; }
  const ReadReport& report() const override { return report_; }
  std::string description() const override {
    return parser_.path() + (parser_.binary() ? " (binary STL)" : " (ascii STL)");
  }
  std::string normalsNote() const override { return note_; }
  bool normalsComputed() const override { return table_ != nullptr && table_->complete(); }

 private:
  StlParser parser_;
  CreaseNormalRule rule_;
  NormalOptions::Mode mode_;
  std::unique_ptr<StlNormalTable> table_;  // null under kNone
  std::string note_;
  ReadReport report_;
  std::vector<StlFacet> facets_;
  std::size_t pos_ = 0;
};

class IndexedSource final : public TriangleSource {
 public:
  // `reopen` opens another parser of the same file, for the normal pass.
  IndexedSource(std::unique_ptr<IndexedParser> parser, const std::function<std::unique_ptr<IndexedParser>()>& reopen,
                const VertexStoreOptions& vertex_store, const NormalOptions& normals)
      : parser_(std::move(parser)),
        rule_(normals.crease_angle_deg),
        mode_(normals.mode),
        reopen_(reopen),
        vertex_store_(vertex_store),
        progress_(normals.progress) {
    vertex_store_.memory_bytes = normals.memory_bytes;
    if (mode_ == NormalOptions::Mode::kNone) {
      note_ = parser_->hasNormals() ? "none (--normals none; the file's dropped)" : "none (--normals none)";
    } else if (parser_->hasNormals()) {
      note_ = "from the file";
    } else {
      computeTable();
    }
  }

  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    assert(max_triangles > 0);
    out.clear();
    MeshAssembly& m = parser_->assembly();
    VertexStore& vertices = parser_->vertices();
    const bool file_normals = parser_->hasNormals() && mode_ != NormalOptions::Mode::kNone;
    const bool computed = table_ != nullptr;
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
      const bool non_finite = !bad_index && !(finite(v[0].position) && finite(v[1].position) && finite(v[2].position));
      if (!keepTriangle(report_, bad_index, non_finite, ia == ib || ib == ic || ia == ic)) continue;
      const glm::dvec3& a = v[0].position;
      const glm::dvec3& b = v[1].position;
      const glm::dvec3& c = v[2].position;
      out.corners.push_back(a);
      out.corners.push_back(b);
      out.corners.push_back(c);
      const std::uint32_t index[3] = {ia, ib, ic};
      const auto rule_normal = [&](std::size_t j) {
        glm::vec3 out_normal;
        table_->get(index[j], slots_);
        rule_.cornerNormal(a, b, c, slots_, out_normal);
        return out_normal;
      };
      if (file_normals) {
        for (std::size_t j = 0; j < 3; ++j) {
          glm::vec3 file_normal, nrm;
          if (!parser_->cornerNormal(k + j, v[j], file_normal) || !usableNormal(file_normal, nrm)) {
            // A corner the file gives no usable normal: the rule's, for
            // which the whole file is read once more, when first needed.
            if (table_ == nullptr) {
              computeTable();
              note_ = "from the file, computed where a corner has none (" + note_ + ")";
            }
            nrm = rule_normal(j);
          }
          out.normals.push_back(nrm);
        }
      } else if (computed) {
        for (std::size_t j = 0; j < 3; ++j) out.normals.push_back(rule_normal(j));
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
  bool hasNormals() const override { return mode_ != NormalOptions::Mode::kNone; }
  bool hasColors() const override { return parser_->hasColors(); }
  std::uint64_t progressDone() const override { return parser_->offset(); }
  std::uint64_t progressTotal() const override { return parser_->size(); }
  const char* progressUnit() const override { return "B"; }
  const ReadReport& report() const override { return report_; }
  std::string description() const override { return parser_->description(); }
  std::string normalsNote() const override { return note_; }
  bool normalsComputed() const override { return table_ != nullptr && !parser_->hasNormals(); }

 private:
  void computeTable() {
    table_ = std::make_unique<IndexedNormalTable>(reopen_, rule_, vertex_store_, progress_);
    note_ = creaseNote(rule_);
    if (table_->passes() > 1) note_ += ", in " + std::to_string(table_->passes()) + " passes over the file";
  }

  std::unique_ptr<IndexedParser> parser_;
  CreaseNormalRule rule_;
  NormalOptions::Mode mode_;
  std::function<std::unique_ptr<IndexedParser>()> reopen_;
  VertexStoreOptions vertex_store_;  // of the normal pass: its memory is NormalOptions::memory_bytes
  ProgressBytes progress_;
  std::unique_ptr<IndexedNormalTable> table_;  // computed normals, else null
  NormalSlots slots_;
  std::string note_;
  ReadReport report_;
  std::size_t pos_ = 0;  // next pending corner
  bool ended_ = false;
};

}  // namespace

std::unique_ptr<TriangleSource> openTriangleSource(const std::string& path, const VertexStoreOptions& options,
                                                   const NormalOptions& normals) {
  const std::string ext = meshExtension(path);
  if (ext == ".stl") return std::make_unique<StlSource>(path, normals);
  const auto open = ext == ".obj" ? openObjParser : ext == ".ply" ? openPlyParser : nullptr;
  if (open == nullptr) refuseMeshExtension(path, ext);
  // The normal pass's parsers keep their vertices in a store of their own,
  // of the same budget, gone before the main pass's first batch.
  const auto reopen = [path, options, open] { return open(path, options); };
  return std::make_unique<IndexedSource>(open(path, options), reopen, options, normals);
}

}  // namespace tessera
