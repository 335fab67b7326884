// Stanford PLY reader (ascii, binary little and big endian): header parsed into
// elements and typed properties, then one streaming pass over the records,
// skipping what is not used. Format: Greg Turk, "The PLY Polygon File Format",
// 1994. O(file size) time; memory for the kept arrays only.
//
// Element indices in messages count from 0, as the face lists do.
#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "input/file_reader.h"
#include "input/indexed_parser.h"
#include "input/mesh_assembly.h"
#include "input/mesh_reader.h"
#include "input/point_source.h"
#include "input/vertex_store.h"

namespace tessera {

namespace {

enum class PlyType : std::uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct PlyTypeName {
  const char* name;
  PlyType type;
};
constexpr PlyTypeName kTypeNames[] = {
    {"char", PlyType::kInt8},       {"uchar", PlyType::kUint8},    {"short", PlyType::kInt16},
    {"ushort", PlyType::kUint16},   {"int", PlyType::kInt32},      {"uint", PlyType::kUint32},
    {"float", PlyType::kFloat32},   {"double", PlyType::kFloat64}, {"int8", PlyType::kInt8},
    {"uint8", PlyType::kUint8},     {"int16", PlyType::kInt16},    {"uint16", PlyType::kUint16},
    {"int32", PlyType::kInt32},     {"uint32", PlyType::kUint32},  {"float32", PlyType::kFloat32},
    {"float64", PlyType::kFloat64},
};
constexpr const char* kTypeList =
    "char, uchar, short, ushort, int, uint, float, double, int8, uint8, int16, uint16, int32, "
    "uint32, float32, float64";

std::size_t typeBytes(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

const char* typeName(PlyType t) {
  for (const PlyTypeName& n : kTypeNames) {
    if (n.type == t) return n.name;
  }
  return "?";
}

bool isFloat(PlyType t) { return t == PlyType::kFloat32 || t == PlyType::kFloat64; }

// What a property is used for; kSkip for everything the Mesh does not hold.
// kRadius and kScalar: point clouds only.
enum class Role : std::uint8_t {
  kSkip,
  kX,
  kY,
  kZ,
  kNx,
  kNy,
  kNz,
  kRed,
  kGreen,
  kBlue,
  kAlpha,
  kIndices,
  kRadius,
  kScalar,
};

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
  Role role = Role::kSkip;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::uint64_t header_line = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

// One decoded scalar: `i` is exact for integer types; `f` for every type.
struct Value {
  double f = 0.0;
  std::int64_t i = 0;
  bool integral = true;  // false for a float value that is not a whole number
};

class PlyParser final : public IndexedParser {
 public:
  // `streaming` not null: faces must come after the vertices (they are
  // taken as read), and vertices go to a bounded store; null: every array
  // stays in assembly() for readPly.
  PlyParser(const std::string& path, const VertexStoreOptions* streaming)
      : in_(path), streaming_(streaming != nullptr) {
    if (streaming_) store_options_ = *streaming;
  }
  // A point cloud: vertex records go to the batch parsePoints() is given,
  // with their radius and the scalar named `scalar_property` (empty: a usual
  // name); an element of faces with records is refused.
  struct PointMode {
    std::string scalar_property;
  };
  PlyParser(const std::string& path, const PointMode& mode)
      : in_(path), streaming_(false), point_mode_(true), scalar_property_(mode.scalar_property) {}
  // Parses vertex records into `out` until it holds `max_points` or the
  // file ends; false once it has ended.
  bool parsePoints(PointBatch& out, std::size_t max_points) {
    points_ = &out;
    max_points_ = max_points;
    const bool more = parseMore(0);
    points_ = nullptr;
    return more;
  }
  // The header alone (a point cloud's, or to tell what a file holds).
  void openHeader() {
    parseHeader();
    assignRoles();
  }
  bool declaresFaces() const {
    for (const PlyElement& e : elements_) {
      if ((e.name == "face" || e.name == "tristrips") && e.count > 0) return true;
    }
    return false;
  }
  std::uint64_t declaredVertices() const {
    for (const PlyElement& e : elements_) {
      if (e.name == "vertex") return e.count;
    }
    return 0;
  }
  bool hasRadii() const { return vertex_radii_; }
  const std::string& scalarName() const { return scalar_name_; }
  const PointReport& pointReport() const { return point_report_; }
  std::uint64_t verticesRead() const { return vertices_seen_; }
  Mesh parse(ReadReport* report);
  void open() {
    parseHeader();
    assignRoles();
    if (streaming_) {
      budget_.bytes_left = store_options_.memory_bytes;
      store_ = std::make_unique<VertexStore>(vertex_normals_, vertex_colors_, store_options_, &budget_);
    }
  }

  bool parseMore(std::size_t min_triangles) override;
  MeshAssembly& assembly() override { return mesh_; }
  VertexStore& vertices() override {
    assert(store_ != nullptr);
    return *store_;
  }
  bool cornerNormal(std::size_t, const StoredVertex& v, glm::vec3& out) override {
    if (!vertex_normals_) return false;
    out = v.normal;
    return true;
  }
  void clearPending() override { mesh_.corners.clear(); }
  bool hasNormals() const override { return vertex_normals_; }
  bool hasColors() const override { return vertex_colors_; }
  std::uint64_t offset() const override { return in_.offset(); }
  std::uint64_t size() const override { return in_.size(); }
  std::string description() const override {
    const char* kind = format_ == PlyFormat::kAscii          ? "ascii"
                       : format_ == PlyFormat::kBinaryLittle ? "binary little-endian"
                                                             : "binary big-endian";
    return in_.path() + " (" + kind + (point_mode_ ? " PLY, points)" : " PLY)");
  }

 private:
  [[noreturn]] void failLine(const std::string& what) const {
    throw InputError(in_.path() + ": line " + std::to_string(in_.line()) + ": " + what);
  }
  [[noreturn]] void failAt(const std::string& what) const {
    if (format_ == PlyFormat::kAscii) failLine(what);
    throw InputError(in_.path() + ": byte " + std::to_string(in_.offset()) + ": " + what);
  }
  std::string where() const {
    return std::string(element_->name) + " " + std::to_string(record_) + " of " + std::to_string(element_->count);
  }

  void parseHeader();
  void assignRoles();
  void assignPointRoles(PlyElement& vertex);
  bool beginElement(const PlyElement& element);  // false: nothing to read record by record
  void readRecord(const PlyElement& element);
  Value readValue(PlyType type, const PlyProperty& prop);
  Value readBinary(PlyType type);
  Value readAscii(PlyType type, const PlyProperty& prop);
  void skipBinaryList(const PlyProperty& prop, std::uint64_t count);
  std::uint64_t listCount(const PlyProperty& prop);
  void addPolygon();
  void addStrip();
  void addPoint(const glm::dvec3& pos, const glm::dvec3& normal, const Rgba8& color, double radius, double scalar);

  FileReader in_;
  bool streaming_;
  VertexStoreOptions store_options_;
  MemoryBudget budget_;
  std::unique_ptr<VertexStore> store_;  // streaming: the vertex element
  std::size_t element_index_ = 0;       // the element parseMore() is in
  bool element_begun_ = false;
  bool vertices_read_ = false;
  PlyFormat format_ = PlyFormat::kAscii;
  bool have_format_ = false;
  std::vector<PlyElement> elements_;
  MeshAssembly mesh_;
  const PlyElement* element_ = nullptr;  // the element being read, for messages
  std::uint64_t record_ = 0;
  std::string_view ascii_rest_;     // unread tokens of the current ascii line
  std::vector<std::int64_t> list_;  // the indices of the current face or strip
  bool vertex_normals_ = false, vertex_colors_ = false;
  // Point clouds.
  bool point_mode_ = false;
  std::string scalar_property_;  // asked for; empty: a usual name
  std::string scalar_name_;      // the property that gives the scalar
  bool vertex_radii_ = false;
  PointBatch* points_ = nullptr;  // during parsePoints()
  std::size_t max_points_ = 0;
  PointReport point_report_;
  std::uint64_t vertices_seen_ = 0;
};

// ---- Header ---------------------------------------------------------------

void PlyParser::parseHeader() {
  constexpr std::size_t kMaxHeaderLine = 64 * 1024;
  std::string_view line;
  if (!in_.readLine(line, kMaxHeaderLine)) throw InputError(in_.path() + ": file is empty");
  if (line != "ply") failLine("expected 'ply' (the first line of a PLY file), found " + quoted(line));
  while (true) {
    if (!in_.readLine(line, kMaxHeaderLine)) {
      throw InputError(in_.path() + ": line " + std::to_string(in_.line()) +
                       ": file ends inside the header (no end_header line)");
    }
    std::string_view rest = line;
    const std::string_view keyword = nextToken(rest);
    if (keyword == "comment" || keyword == "obj_info" || keyword.empty()) continue;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      if (have_format_) failLine("a second format line");
      const std::string_view name = nextToken(rest);
      if (name == "ascii") {
        format_ = PlyFormat::kAscii;
      } else if (name == "binary_little_endian") {
        format_ = PlyFormat::kBinaryLittle;
      } else if (name == "binary_big_endian") {
        format_ = PlyFormat::kBinaryBig;
      } else {
        failLine("unknown format " + quoted(name) + "; expected ascii, binary_little_endian or binary_big_endian");
      }
      const std::string_view version = nextToken(rest);
      double v = 0.0;
      if (!parseDouble(version, v) || v != 1.0) {
        failLine("unsupported PLY version " + quoted(version) + "; expected 1.0");
      }
      have_format_ = true;
    } else if (keyword == "element") {
      PlyElement element;
      element.name = std::string(nextToken(rest));
      const std::string_view count = nextToken(rest);
      std::int64_t n = 0;
      if (element.name.empty()) failLine("expected 'element <name> <count>'");
      if (!parseInt(count, n) || n < 0) {
        failLine("expected a count for element '" + element.name + "', found " + quoted(count));
      }
      element.count = static_cast<std::uint64_t>(n);
      element.header_line = in_.line();
      elements_.push_back(std::move(element));
    } else if (keyword == "property") {
      if (elements_.empty()) failLine("'property' before any 'element' line");
      auto parseType = [&](std::string_view name) {
        for (const PlyTypeName& t : kTypeNames) {
          if (name == t.name) return t.type;
        }
        failLine("unknown property type " + quoted(name) + "; expected one of " + kTypeList);
      };
      PlyProperty prop;
      std::string_view type = nextToken(rest);
      if (type == "list") {
        prop.is_list = true;
        prop.count_type = parseType(nextToken(rest));
        if (isFloat(prop.count_type)) {
          failLine("list count type " + quoted(typeName(prop.count_type)) + " is not an integer type");
        }
        type = nextToken(rest);
      }
      prop.type = parseType(type);
      prop.name = std::string(nextToken(rest));
      if (prop.name.empty()) failLine("property without a name");
      elements_.back().properties.push_back(std::move(prop));
    } else {
      failLine("unknown header keyword " + quoted(keyword) +
               "; expected format, comment, obj_info, element, property or end_header");
    }
  }
  if (!have_format_) failLine("end_header before any format line");
}

void PlyParser::assignRoles() {
  auto missing = [&](const PlyElement& e, const std::string& what) {
    throw InputError(in_.path() + ": line " + std::to_string(e.header_line) + ": element '" + e.name + "' " + what);
  };
  bool have_vertex = false;
  for (PlyElement& e : elements_) {
    if (e.name == "vertex") {
      if (have_vertex) missing(e, "appears twice");
      have_vertex = true;
      bool xyz[3] = {}, nrm[3] = {}, rgb[3] = {};
      for (PlyProperty& p : e.properties) {
        if (p.is_list) continue;
        const std::string& n = p.name;
        struct Named {
          const char* name;
          Role role;
        };
        static constexpr Named kRoles[] = {
            {"x", Role::kX},
            {"y", Role::kY},
            {"z", Role::kZ},
            {"nx", Role::kNx},
            {"ny", Role::kNy},
            {"nz", Role::kNz},
            {"red", Role::kRed},
            {"green", Role::kGreen},
            {"blue", Role::kBlue},
            {"alpha", Role::kAlpha},
            {"diffuse_red", Role::kRed},
            {"diffuse_green", Role::kGreen},
            {"diffuse_blue", Role::kBlue},
            {"diffuse_alpha", Role::kAlpha},
        };
        for (const Named& r : kRoles) {
          if (n == r.name) p.role = r.role;
        }
        switch (p.role) {
          case Role::kX:
            xyz[0] = true;
            break;
          case Role::kY:
            xyz[1] = true;
            break;
          case Role::kZ:
            xyz[2] = true;
            break;
          case Role::kNx:
            nrm[0] = true;
            break;
          case Role::kNy:
            nrm[1] = true;
            break;
          case Role::kNz:
            nrm[2] = true;
            break;
          case Role::kRed:
            rgb[0] = true;
            break;
          case Role::kGreen:
            rgb[1] = true;
            break;
          case Role::kBlue:
            rgb[2] = true;
            break;
          default:
            break;
        }
      }
      static const char* const kAxis[3] = {"x", "y", "z"};
      for (int a = 0; a < 3; ++a) {
        if (!xyz[a]) missing(e, std::string("has no property ") + kAxis[a]);
      }
      vertex_normals_ = nrm[0] && nrm[1] && nrm[2];
      vertex_colors_ = rgb[0] && rgb[1] && rgb[2];
      if (!vertex_normals_) {
        for (PlyProperty& p : e.properties) {
          if (p.role == Role::kNx || p.role == Role::kNy || p.role == Role::kNz) p.role = Role::kSkip;
        }
      }
      if (!vertex_colors_) {
        for (PlyProperty& p : e.properties) {
          if (p.role >= Role::kRed && p.role <= Role::kAlpha) p.role = Role::kSkip;
        }
      }
      if (point_mode_) assignPointRoles(e);
    } else if (e.name == "face" || e.name == "tristrips") {
      bool found = false;
      for (PlyProperty& p : e.properties) {
        if (p.name == "vertex_indices" || (e.name == "face" && p.name == "vertex_index")) {
          if (!p.is_list) missing(e, "has a property '" + p.name + "' that is not a list");
          if (found) missing(e, "has two vertex index lists");
          p.role = Role::kIndices;
          found = true;
        }
      }
      if (!found) {
        missing(e, e.name == "face" ? "has no list property vertex_indices or vertex_index"
                                    : "has no list property vertex_indices");
      }
    }
  }
  if (!have_vertex) {
    throw InputError(in_.path() + ": header has no 'vertex' element");
  }
}

void PlyParser::assignPointRoles(PlyElement& vertex) {
  auto free = [](const PlyProperty& p) { return !p.is_list && p.role == Role::kSkip; };
  for (PlyProperty& p : vertex.properties) {
    if (free(p) && p.name == "radius") {
      p.role = Role::kRadius;
      vertex_radii_ = true;
    }
  }
  PlyProperty* scalar = nullptr;
  if (!scalar_property_.empty()) {
    for (PlyProperty& p : vertex.properties) {
      if (p.name == scalar_property_ && free(p)) scalar = &p;
    }
    if (scalar == nullptr) {
      std::string names;
      for (const PlyProperty& p : vertex.properties) {
        if (free(p)) names += (names.empty() ? "" : ", ") + p.name;
      }
      throw InputError(in_.path() + ": line " + std::to_string(vertex.header_line) +
                       ": the vertex element has no free numeric property " + quoted(scalar_property_) +
                       " to take the scalar from; it has: " + (names.empty() ? "none" : names));
    }
  } else {
    static constexpr const char* kUsual[] = {"intensity", "scalar", "value", "density", "temperature"};
    for (const char* name : kUsual) {
      for (PlyProperty& p : vertex.properties) {
        if (scalar == nullptr && free(p) && p.name == name) scalar = &p;
      }
    }
    for (PlyProperty& p : vertex.properties) {
      if (scalar == nullptr && free(p) && p.name.rfind("scalar_", 0) == 0) scalar = &p;
    }
  }
  if (scalar != nullptr) {
    scalar->role = Role::kScalar;
    scalar_name_ = scalar->name;
  }
}

// ---- Values ---------------------------------------------------------------

template <typename T>
T load(const unsigned char* bytes, bool swap) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, bytes, sizeof(T));
  if (swap) {
    for (std::size_t k = 0; k < sizeof(T) / 2; ++k) std::swap(b[k], b[sizeof(T) - 1 - k]);
  }
  T value;
  std::memcpy(&value, b, sizeof(T));
  return value;
}

Value fromFloat(double f) {
  Value v;
  v.f = f;
  v.integral = std::isfinite(f) && f == std::floor(f) && std::fabs(f) < 9.0e18;
  v.i = v.integral ? static_cast<std::int64_t>(f) : 0;
  return v;
}

Value fromInt(std::int64_t i) {
  Value v;
  v.i = i;
  v.f = static_cast<double>(i);
  return v;
}

Value PlyParser::readBinary(PlyType type) {
  unsigned char b[8];
  const std::size_t n = typeBytes(type);
  if (in_.read(b, n) != n) failAt("file ends inside " + where() + " (truncated?)");
  const bool swap = (format_ == PlyFormat::kBinaryBig) != (std::endian::native == std::endian::big);
  switch (type) {
    case PlyType::kInt8:
      return fromInt(static_cast<std::int8_t>(b[0]));
    case PlyType::kUint8:
      return fromInt(b[0]);
    case PlyType::kInt16:
      return fromInt(load<std::int16_t>(b, swap));
    case PlyType::kUint16:
      return fromInt(load<std::uint16_t>(b, swap));
    case PlyType::kInt32:
      return fromInt(load<std::int32_t>(b, swap));
    case PlyType::kUint32:
      return fromInt(load<std::uint32_t>(b, swap));
    case PlyType::kFloat32:
      return fromFloat(load<float>(b, swap));
    case PlyType::kFloat64:
      return fromFloat(load<double>(b, swap));
  }
  return Value{};
}

Value PlyParser::readAscii(PlyType type, const PlyProperty& prop) {
  std::string_view token = nextToken(ascii_rest_);
  while (token.empty()) {
    if (!in_.readLine(ascii_rest_)) failLine("file ends inside " + where() + " (truncated?)");
    token = nextToken(ascii_rest_);
  }
  if (isFloat(type)) {
    double f = 0.0;
    if (!parseDouble(token, f)) {
      failLine("expected a number for property '" + prop.name + "' of " + where() + ", found " + quoted(token));
    }
    return fromFloat(type == PlyType::kFloat32 ? static_cast<double>(static_cast<float>(f)) : f);
  }
  std::int64_t i = 0;
  if (!parseInt(token, i)) {
    failLine("expected an integer (" + std::string(typeName(type)) + ") for property '" + prop.name + "' of " +
             where() + ", found " + quoted(token));
  }
  std::int64_t lo = 0, hi = 0;
  switch (type) {
    case PlyType::kInt8:
      lo = -128;
      hi = 127;
      break;
    case PlyType::kUint8:
      hi = 255;
      break;
    case PlyType::kInt16:
      lo = -32768;
      hi = 32767;
      break;
    case PlyType::kUint16:
      hi = 65535;
      break;
    case PlyType::kInt32:
      lo = -2147483648LL;
      hi = 2147483647LL;
      break;
    default:
      hi = 4294967295LL;
      break;
  }
  if (i < lo || i > hi) {
    failLine("value " + quoted(token) + " of property '" + prop.name + "' of " + where() + " is out of range for " +
             typeName(type));
  }
  return fromInt(i);
}

Value PlyParser::readValue(PlyType type, const PlyProperty& prop) {
  return format_ == PlyFormat::kAscii ? readAscii(type, prop) : readBinary(type);
}

std::uint64_t PlyParser::listCount(const PlyProperty& prop) {
  const Value v = readValue(prop.count_type, prop);
  if (v.i < 0) {
    failAt("negative list length " + std::to_string(v.i) + " for property '" + prop.name + "' of " + where());
  }
  const std::uint64_t count = static_cast<std::uint64_t>(v.i);
  if (format_ != PlyFormat::kAscii && count * typeBytes(prop.type) > in_.size() - std::min(in_.size(), in_.offset())) {
    throw InputError(in_.path() + ": byte " + std::to_string(in_.size()) + ": file ends inside " + where() +
                     " (list '" + prop.name + "' of " + std::to_string(count) + " items; truncated?)");
  }
  return count;
}

void PlyParser::skipBinaryList(const PlyProperty& prop, std::uint64_t count) {
  const std::uint64_t bytes = count * typeBytes(prop.type);
  if (in_.skip(bytes) != bytes) failAt("file ends inside " + where() + " (truncated?)");
}

// ---- Records --------------------------------------------------------------

std::uint8_t colorChannel(const Value& v, PlyType type) {
  double c = v.f;
  if (isFloat(type)) {
    c *= 255.0;
  } else if (type == PlyType::kUint16) {
    c /= 257.0;
  }
  return toChannel8(c);
}

void PlyParser::addPolygon() {
  if (list_.size() < 3) {
    ++mesh_.report.degenerate_dropped;
    return;
  }
  if (list_.size() > 3) ++mesh_.report.polygons_split;
  const std::uint32_t first = MeshAssembly::toCorner(list_[0]);
  for (std::size_t k = 1; k + 1 < list_.size(); ++k) {
    mesh_.addTriangle(first, MeshAssembly::toCorner(list_[k]), MeshAssembly::toCorner(list_[k + 1]));
  }
}

// A strip with -1 as restart; every other triangle is flipped so that all
// keep the winding of the first.
void PlyParser::addStrip() {
  std::size_t start = 0;
  for (std::size_t k = 0; k <= list_.size(); ++k) {
    if (k < list_.size() && list_[k] != -1) continue;
    for (std::size_t j = start + 2; j < k; ++j) {
      const std::uint32_t a = MeshAssembly::toCorner(list_[j - 2]);
      const std::uint32_t b = MeshAssembly::toCorner(list_[j - 1]);
      const std::uint32_t c = MeshAssembly::toCorner(list_[j]);
      if ((j - start) % 2 == 0) {
        mesh_.addTriangle(a, b, c);
      } else {
        mesh_.addTriangle(b, a, c);
      }
    }
    start = k + 1;
  }
}

bool PlyParser::beginElement(const PlyElement& element) {
  element_ = &element;
  const bool is_vertex = element.name == "vertex";
  const bool binary = format_ != PlyFormat::kAscii;

  // A binary element whose records have no lists and no used property is
  // skipped in one step.
  bool fixed = true;
  std::uint64_t record_bytes = 0;
  for (const PlyProperty& p : element.properties) {
    fixed = fixed && !p.is_list;
    record_bytes += typeBytes(p.type);
  }
  if (element.properties.empty()) return false;  // records of nothing, however many
  if (binary && fixed && !is_vertex) {
    const std::uint64_t remaining = in_.size() - std::min(in_.size(), in_.offset());
    const std::uint64_t whole = std::min(element.count, remaining / record_bytes);
    const std::uint64_t skipped = in_.skip(whole * record_bytes);
    if (whole < element.count || skipped != whole * record_bytes) {
      record_ = skipped / record_bytes;
      in_.skip(~std::uint64_t{0});  // to the end, whose offset the message names
      failAt("file ends inside " + where() + " (truncated?)");
    }
    return false;
  }
  if (streaming_ && !is_vertex && !vertices_read_ && (element.name == "face" || element.name == "tristrips")) {
    throw InputError(in_.path() + ": line " + std::to_string(element.header_line) + ": element '" + element.name +
                     "' comes before the vertices: faces cannot be streamed; expected the "
                     "'vertex' element first (readPly reads such files whole)");
  }

  if (is_vertex && !streaming_ && !point_mode_) {
    // Reserve no more than the file can hold, whatever the header claims.
    const std::uint64_t min_bytes = binary ? std::max<std::uint64_t>(record_bytes, 1) : 2;
    constexpr std::uint64_t kMaxReserve = std::uint64_t{1} << 26;  // beyond: grow as read
    const std::size_t reserve =
        static_cast<std::size_t>(std::min({element.count, in_.size() / min_bytes, kMaxReserve}));
    mesh_.positions.reserve(reserve);
    if (vertex_normals_) mesh_.normals.reserve(reserve);
    if (vertex_colors_) mesh_.colors.reserve(reserve);
  }
  return true;
}

void PlyParser::readRecord(const PlyElement& element) {
  const bool is_vertex = element.name == "vertex";
  const bool is_face = element.name == "face";
  const bool is_strip = element.name == "tristrips";
  const bool binary = format_ != PlyFormat::kAscii;
  glm::dvec3 pos(0.0);
  glm::dvec3 nrm(0.0);
  Rgba8 color;
  double radius = 0.0, scalar = 0.0;
  list_.clear();
  for (const PlyProperty& p : element.properties) {
    if (p.is_list) {
      const std::uint64_t count = listCount(p);
      if (p.role == Role::kIndices) {
        for (std::uint64_t k = 0; k < count; ++k) {
          const Value v = readValue(p.type, p);
          list_.push_back(v.integral ? v.i : std::int64_t{-2});
        }
      } else if (binary) {
        skipBinaryList(p, count);
      } else {
        for (std::uint64_t k = 0; k < count; ++k) readAscii(p.type, p);
      }
      continue;
    }
    const Value v = readValue(p.type, p);
    switch (p.role) {
      case Role::kX:
        pos.x = v.f;
        break;
      case Role::kY:
        pos.y = v.f;
        break;
      case Role::kZ:
        pos.z = v.f;
        break;
      case Role::kNx:
        nrm.x = v.f;
        break;
      case Role::kNy:
        nrm.y = v.f;
        break;
      case Role::kNz:
        nrm.z = v.f;
        break;
      case Role::kRed:
        color.r = colorChannel(v, p.type);
        break;
      case Role::kGreen:
        color.g = colorChannel(v, p.type);
        break;
      case Role::kBlue:
        color.b = colorChannel(v, p.type);
        break;
      case Role::kAlpha:
        color.a = colorChannel(v, p.type);
        break;
      case Role::kRadius:
        radius = v.f;
        break;
      case Role::kScalar:
        scalar = v.f;
        break;
      default:
        break;
    }
  }
  if (is_vertex && point_mode_) {
    addPoint(pos, nrm, color, radius, scalar);
  } else if (is_vertex && streaming_) {
    store_->append(pos, glm::vec3(nrm), color);
  } else if (is_vertex) {
    mesh_.positions.push_back(pos);
    if (vertex_normals_) mesh_.normals.emplace_back(nrm);
    if (vertex_colors_) mesh_.colors.push_back(color);
  } else if (is_face) {
    addPolygon();
  } else if (is_strip) {
    addStrip();
  }
}

void PlyParser::addPoint(const glm::dvec3& pos, const glm::dvec3& normal, const Rgba8& color, double radius,
                         double scalar) {
  ++vertices_seen_;
  if (!std::isfinite(pos.x) || !std::isfinite(pos.y) || !std::isfinite(pos.z)) {
    ++point_report_.non_finite_dropped;
    return;
  }
  PointBatch& out = *points_;
  out.positions.push_back(pos);
  if (vertex_normals_) {
    const double length = std::sqrt(normal.x * normal.x + normal.y * normal.y + normal.z * normal.z);
    const bool usable = std::isfinite(length) && length > 0.0;
    out.normals.push_back(usable ? glm::vec3(normal / length) : glm::vec3(0.0f));
  }
  if (vertex_colors_) out.colors.push_back(color);
  if (vertex_radii_) {
    if (!(radius >= 0.0 && radius <= 3.0e38)) {  // NaN, negative, infinite or past float
      ++point_report_.bad_radius;
      radius = 0.0;  // the builder's default radius
    }
    out.radii.push_back(static_cast<float>(radius));
  }
  if (!scalar_name_.empty()) {
    out.scalars.push_back(std::isfinite(scalar) ? static_cast<float>(std::clamp(scalar, -3.0e38, 3.0e38)) : 0.0f);
  }
  ++point_report_.points;
}

bool PlyParser::parseMore(std::size_t min_triangles) {
  while (element_index_ < elements_.size()) {
    const PlyElement& e = elements_[element_index_];
    if (!element_begun_) {
      element_begun_ = true;
      record_ = 0;
      if (!beginElement(e)) record_ = e.count;
    }
    element_ = &e;
    while (record_ < e.count) {
      if (points_ != nullptr ? points_->size() >= max_points_ : mesh_.corners.size() / 3 >= min_triangles) {
        return true;
      }
      readRecord(e);
      ++record_;
    }
    if (e.name == "vertex") vertices_read_ = true;
    ++element_index_;
    element_begun_ = false;
  }
  return false;
}

Mesh PlyParser::parse(ReadReport* report) {
  open();
  while (parseMore(~std::size_t{0})) {
  }
  return mesh_.finish(in_.path(), report);
}

}  // namespace

Mesh readPly(const std::string& path, ReadReport* report) {
  PlyParser parser(path, nullptr);
  return parser.parse(report);
}

namespace {

class PlyPointSource final : public PointSource {
 public:
  PlyPointSource(const std::string& path, const std::string& scalar_property)
      : parser_(path, PlyParser::PointMode{scalar_property}) {
    parser_.openHeader();
    if (parser_.declaresFaces()) {
      throw InputError(path + ": has faces: it is a mesh, not a point cloud (build it as a mesh)");
    }
    if (parser_.declaredVertices() == 0) throw InputError(path + ": the vertex element has no records: no points");
  }
  bool next(PointBatch& out, std::size_t max_points) override {
    out.clear();
    if (ended_) return false;
    while (out.size() == 0) {
      if (!parser_.parsePoints(out, std::max<std::size_t>(max_points, 1))) {
        ended_ = true;
        break;
      }
    }
    if (ended_ && parser_.pointReport().points == 0) {
      throw InputError(parser_.description() + ": no point with finite coordinates (" +
                       std::to_string(parser_.pointReport().non_finite_dropped) + " dropped)");
    }
    return out.size() > 0;
  }
  bool hasNormals() const override { return parser_.hasNormals(); }
  bool hasColors() const override { return parser_.hasColors(); }
  bool hasRadii() const override { return parser_.hasRadii(); }
  std::string scalarName() const override { return parser_.scalarName(); }
  std::uint64_t expectedPoints() const override { return parser_.declaredVertices(); }
  std::uint64_t progressDone() const override { return parser_.verticesRead(); }
  const PointReport& report() const override { return parser_.pointReport(); }
  std::string description() const override { return parser_.description(); }
  // Normals say the points lie on a surface.
  bool surfaceSamples() const override { return parser_.hasNormals(); }

 private:
  PlyParser parser_;
  bool ended_ = false;
};

}  // namespace

bool isPointCloudPly(const std::string& path) {
  PlyParser parser(path, nullptr);
  parser.openHeader();
  return !parser.declaresFaces();
}

std::unique_ptr<PointSource> openPlyPointSource(const std::string& path, const std::string& scalar_property) {
  return std::make_unique<PlyPointSource>(path, scalar_property);
}

std::unique_ptr<IndexedParser> openPlyParser(const std::string& path, const VertexStoreOptions& options) {
  auto parser = std::make_unique<PlyParser>(path, &options);
  parser->open();
  return parser;
}

}  // namespace tessera
