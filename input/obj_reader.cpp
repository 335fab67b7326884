// Wavefront OBJ reader: one streaming pass over the lines (v, vn, f; the rest
// skipped), polygons fan-triangulated, then MeshAssembly's checks. Format as in
// the Wavefront "Advanced Visualizer" manual, appendix B1. O(file size).
#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include <glm/geometric.hpp>

#include "input/file_reader.h"
#include "input/indexed_parser.h"
#include "input/mesh_assembly.h"
#include "input/mesh_reader.h"
#include "input/vertex_store.h"

namespace tessera {

namespace {

constexpr std::uint32_t kNoNormal = 0xffffffffu;

// 0..1 float colours become 0..255; a file whose largest channel is over 1
// was written in 0..255 already (as some exporters do).
float colourScale(float max_value) { return max_value > 1.0f ? 1.0f : 255.0f; }

// A vertex colour as the Mesh path and the stream both convert it: each
// channel as a float, scaled, rounded and clamped.
Rgba8 channels(double r, double g, double b, float scale) {
  const auto channel = [scale](double value) { return toChannel8(static_cast<float>(value) * scale); };
  return Rgba8{channel(r), channel(g), channel(b), 255};
}

class ObjParser final : public IndexedParser {
 public:
  // `streaming` not null: vertices and normals go to bounded stores, and
  // vertex colours too when `colour_scale` > 0 (the file's colourScale, from
  // a scan: colours are kept only when every vertex has one); null: every
  // array stays in assembly() for readObj.
  ObjParser(const std::string& path, const VertexStoreOptions* streaming, float colour_scale = 0.0f)
      : in_(path), streaming_(streaming != nullptr), colour_scale_(colour_scale) {
    if (streaming_) {
      budget_.bytes_left = streaming->memory_bytes;
      positions_ = std::make_unique<VertexStore>(false, colour_scale_ > 0.0f, *streaming, &budget_);
      normal_store_ = std::make_unique<RecordStore>(sizeof(glm::vec3), *streaming, &budget_, "normals");
    }
  }
  // A pass over the whole file that reads only its vertices' colours: the
  // scale their channels take, 0 when some vertex has none (or none has).
  static float scanColours(const std::string& path) {
    ObjParser scan(path, nullptr);
    scan.scan_only_ = true;
    while (scan.parseMore(~std::size_t{0})) {
    }
    return scan.all_colored_ && scan.scanned_vertices_ > 0 ? colourScale(scan.max_channel_) : 0.0f;
  }

  Mesh parse(ReadReport* report);

  bool parseMore(std::size_t min_triangles) override;
  MeshAssembly& assembly() override { return mesh_; }
  VertexStore& vertices() override {
    assert(streaming_);
    return *positions_;
  }
  bool cornerNormal(std::size_t k, const StoredVertex&, glm::vec3& out) override {
    const std::uint32_t nrm = corner_normals_[k];
    if (nrm >= normalCount()) return false;
    if (streaming_) {
      normal_store_->get(nrm, &out);
    } else {
      out = file_normals_[nrm];
    }
    return true;
  }
  // Streaming, fixed by the first face (see openObjParser).
  void fixNormals() { has_normals_ = normalCount() > 0; }
  void clearPending() override {
    mesh_.corners.clear();
    corner_normals_.clear();
  }
  bool hasNormals() const override { return has_normals_; }
  bool hasColors() const override { return colour_scale_ > 0.0f; }
  std::uint64_t offset() const override { return in_.offset(); }
  std::uint64_t size() const override { return in_.size(); }
  std::string description() const override { return in_.path() + " (OBJ)"; }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(in_.path() + ": line " + std::to_string(in_.line()) + ": " + what);
  }
  double number(std::string_view token, const char* what) const {
    double value = 0.0;
    if (!parseDouble(token, value)) {
      fail(std::string("expected a number for ") + what + ", found " + quoted(token));
    }
    return value;
  }
  // Resolves a 1-based or negative (relative) OBJ index against `count`
  // elements read so far; returns MeshAssembly::kBadIndex for 0 or out of range.
  std::uint32_t index(std::string_view token, std::size_t count, const char* what) const {
    std::int64_t value = 0;
    if (!parseInt(token, value)) {
      fail(std::string("expected an integer ") + what + " index, found " + quoted(token));
    }
    // Streaming, a face can only name vertices already read: a forward
    // reference is out of range, whatever the parse chunk.
    if (value > 0 && streaming_ && value > static_cast<std::int64_t>(count)) {
      return MeshAssembly::kBadIndex;
    }
    if (value > 0) return MeshAssembly::toCorner(value - 1);
    if (value < 0) return MeshAssembly::toCorner(static_cast<std::int64_t>(count) + value);
    return MeshAssembly::kBadIndex;
  }

  std::size_t vertexCount() const { return streaming_ ? positions_->size() : mesh_.positions.size(); }
  std::size_t normalCount() const { return streaming_ ? normal_store_->size() : file_normals_.size(); }

  void vertex(std::string_view rest);
  void normal(std::string_view rest);
  void face(std::string_view rest);
  void resolveNormals();

  FileReader in_;
  bool streaming_;
  float colour_scale_;        // streaming: > 0 when vertices carry colours
  bool scan_only_ = false;    // scanColours: vertices' colour channels only
  float max_channel_ = 0.0f;  // scanColours: the largest channel value
  std::uint64_t scanned_vertices_ = 0;
  bool has_normals_ = false;
  MemoryBudget budget_;                        // shared by the two stores below
  std::unique_ptr<VertexStore> positions_;     // streaming: the v list
  std::unique_ptr<RecordStore> normal_store_;  // streaming: the vn list
  std::string joined_;                         // a logical line continued with a trailing backslash
  MeshAssembly mesh_;
  std::vector<glm::vec3> colors_;  // as read; one per vertex while all have one
  bool all_colored_ = true;
  std::vector<glm::vec3> file_normals_;        // the vn list (readObj)
  std::vector<std::uint32_t> corner_normals_;  // parallel to mesh_.corners
  std::vector<std::uint32_t> face_pos_, face_nrm_;
};

void ObjParser::vertex(std::string_view rest) {
  double v[7];
  int count = 0;
  static const char* const kWhat[7] = {"the x coordinate of a vertex", "the y coordinate of a vertex",
                                       "the z coordinate of a vertex", "a vertex's 4th value",
                                       "a vertex's 5th value",         "a vertex's 6th value",
                                       "a vertex's 7th value"};
  for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
    if (count == 7) fail("too many values after 'v': expected x y z [w] or x y z r g b");
    v[count] = number(token, kWhat[count]);
    ++count;
  }
  if (count != 3 && count != 4 && count != 6) {
    fail("expected 3, 4 or 6 numbers after 'v' (x y z [w] or x y z r g b), found " + std::to_string(count));
  }
  if (scan_only_) {
    ++scanned_vertices_;
    if (count != 6) all_colored_ = false;
    if (all_colored_) {
      max_channel_ =
          std::max({max_channel_, static_cast<float>(v[3]), static_cast<float>(v[4]), static_cast<float>(v[5])});
    }
    return;
  }
  if (streaming_) {
    Rgba8 colour{};
    if (colour_scale_ > 0.0f) colour = channels(v[3], v[4], v[5], colour_scale_);
    positions_->append(glm::dvec3(v[0], v[1], v[2]), glm::vec3(0.0f), colour);
    return;
  }
  mesh_.positions.emplace_back(v[0], v[1], v[2]);
  if (count == 6 && all_colored_) {
    colors_.emplace_back(static_cast<float>(v[3]), static_cast<float>(v[4]), static_cast<float>(v[5]));
  } else {
    all_colored_ = false;
    colors_.clear();
  }
}

void ObjParser::normal(std::string_view rest) {
  double v[3];
  static const char* const kWhat[3] = {"the x component of a normal", "the y component of a normal",
                                       "the z component of a normal"};
  for (int i = 0; i < 3; ++i) {
    const std::string_view token = nextToken(rest);
    if (token.empty()) fail("expected 3 numbers after 'vn', found " + std::to_string(i));
    v[i] = number(token, kWhat[i]);
  }
  if (!nextToken(rest).empty()) fail("expected 3 numbers after 'vn', found more");
  const glm::vec3 n(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
  if (streaming_) {
    normal_store_->append(&n);
  } else {
    file_normals_.push_back(n);
  }
}

void ObjParser::face(std::string_view rest) {
  face_pos_.clear();
  face_nrm_.clear();
  for (std::string_view token = nextToken(rest); !token.empty(); token = nextToken(rest)) {
    // i, i/t, i//n or i/t/n; the texture index is not used.
    const std::size_t s1 = token.find('/');
    const std::string_view pos_text = token.substr(0, s1);
    std::uint32_t nrm = kNoNormal;
    if (s1 != std::string_view::npos) {
      const std::size_t s2 = token.find('/', s1 + 1);
      if (s2 != std::string_view::npos) {
        const std::string_view nrm_text = token.substr(s2 + 1);
        if (nrm_text.find('/') != std::string_view::npos) {
          fail("expected a face corner i, i/t, i//n or i/t/n, found " + quoted(token));
        }
        if (!nrm_text.empty()) nrm = index(nrm_text, normalCount(), "normal");
      }
    }
    face_pos_.push_back(index(pos_text, vertexCount(), "vertex"));
    face_nrm_.push_back(nrm);
  }
  if (face_pos_.size() < 3) {
    ++mesh_.report.degenerate_dropped;  // a face with fewer than 3 corners
    return;
  }
  if (face_pos_.size() > 3) ++mesh_.report.polygons_split;
  for (std::size_t i = 1; i + 1 < face_pos_.size(); ++i) {
    mesh_.addTriangle(face_pos_[0], face_pos_[i], face_pos_[i + 1]);
    corner_normals_.push_back(face_nrm_[0]);
    corner_normals_.push_back(face_nrm_[i]);
    corner_normals_.push_back(face_nrm_[i + 1]);
  }
}

namespace {

// The direction of a file normal, as finish() renormalises it.
glm::dvec3 directionOf(const glm::vec3& n) {
  const glm::dvec3 d(n);
  const double len = std::sqrt(glm::dot(d, d));
  return len > 0.0 && std::isfinite(len) ? d / len : d;
}

}  // namespace

// The Mesh has one normal per position: file normals are used only when every
// corner that uses a position names the same normal (by index, or by
// direction: "vn 0 0 2" and "vn 0 0 1" agree).
void ObjParser::resolveNormals() {
  if (file_normals_.empty()) return;
  has_normals_ = true;
  const std::size_t n = mesh_.positions.size();
  std::vector<std::uint32_t> chosen(n, kNoNormal);
  const std::vector<std::uint32_t>& corners = mesh_.corners;
  for (std::size_t t = 0; t + 2 < corners.size(); t += 3) {
    if (corners[t] >= n || corners[t + 1] >= n || corners[t + 2] >= n) continue;  // dropped later
    for (std::size_t k = t; k < t + 3; ++k) {
      const std::uint32_t nrm = corner_normals_[k];
      if (nrm >= file_normals_.size()) return;  // a corner without a usable normal
      std::uint32_t& mine = chosen[corners[k]];
      if (mine == kNoNormal) {
        mine = nrm;
      } else if (mine != nrm && directionOf(file_normals_[mine]) != directionOf(file_normals_[nrm])) {
        return;  // the position has two different normals
      }
    }
  }
  mesh_.normals.resize(n, glm::vec3(0.0f, 0.0f, 1.0f));
  for (std::size_t i = 0; i < n; ++i) {
    if (chosen[i] != kNoNormal) mesh_.normals[i] = file_normals_[chosen[i]];
  }
}

bool ObjParser::parseMore(std::size_t min_triangles) {
  std::string_view line;
  while (mesh_.corners.size() / 3 < min_triangles) {
    if (!in_.readLine(line)) return false;
    if (!line.empty() && line.back() == '\\') {
      joined_.append(line.substr(0, line.size() - 1));
      joined_ += ' ';
      continue;
    }
    if (!joined_.empty()) {
      joined_.append(line);
      line = joined_;
    }
    const std::size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    std::string_view rest = line;
    const std::string_view keyword = nextToken(rest);
    if (keyword == "v") {
      vertex(rest);
    } else if (scan_only_) {
      // scanColours reads vertices only
    } else if (keyword == "f") {
      face(rest);
    } else if (keyword == "vn") {
      normal(rest);
    }
    // vt, o, g, s, usemtl, mtllib, l, p and unknown keywords: skipped.
    joined_.clear();
  }
  return true;
}

Mesh ObjParser::parse(ReadReport* report) {
  while (parseMore(~std::size_t{0})) {
  }

  if (all_colored_ && colors_.size() == mesh_.positions.size() && !colors_.empty()) {
    float max_value = 0.0f;
    for (const glm::vec3& c : colors_) max_value = std::max({max_value, c.x, c.y, c.z});
    const float scale = colourScale(max_value);
    mesh_.colors.reserve(colors_.size());
    for (const glm::vec3& c : colors_) mesh_.colors.push_back(channels(c.x, c.y, c.z, scale));
  }
  resolveNormals();
  return mesh_.finish(in_.path(), report);
}

}  // namespace

Mesh readObj(const std::string& path, ReadReport* report) {
  ObjParser parser(path, nullptr);
  return parser.parse(report);
}

// Whether the file's first vertex line has six numbers (x y z r g b): only
// then is the whole file scanned for colours.
bool firstVertexHasColour(const std::string& path) {
  FileReader in(path);
  std::string_view line;
  while (in.readLine(line)) {
    std::string_view rest = line.substr(0, line.find('#'));
    if (nextToken(rest) != "v") continue;
    int count = 0;
    while (!nextToken(rest).empty()) ++count;
    return count == 6;
  }
  return false;
}

std::unique_ptr<IndexedParser> openObjParser(const std::string& path, const VertexStoreOptions& options) {
  const float colour_scale = firstVertexHasColour(path) ? ObjParser::scanColours(path) : 0.0f;
  auto parser = std::make_unique<ObjParser>(path, &options, colour_scale);
  parser->parseMore(1);  // up to the first face, so that hasNormals() is known
  parser->fixNormals();
  return parser;
}

}  // namespace tessera
