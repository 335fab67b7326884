// What the OBJ and PLY readers share: locale-free number parsing, quoting of
// bad text for messages, and the assembly of parsed arrays into a valid Mesh
// with the dropping rules of ReadReport. Private to input/.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/mesh.h"
#include "input/mesh_reader.h"

namespace tessera {

// Whole-token parsers, independent of the C locale. parseDouble accepts a
// leading '+', exponents, "inf" and "nan" (the latter two are non-finite and
// later dropped, not refused). Both return false on any other text.
bool parseDouble(std::string_view text, double& out);
bool parseInt(std::string_view text, std::int64_t& out);

// Splits off the next token separated by spaces or tabs; empty at the end.
std::string_view nextToken(std::string_view& rest);

// `text` in single quotes for an error message, cut to 40 characters, with
// unprintable bytes shown as \xNN.
std::string quoted(std::string_view text);

// The dropping rule every reader and streaming source applies to one raw
// triangle, in this order: an index out of range, then a corner on a NaN/inf
// vertex, then repeated corners. Counts the reason in `report` and returns
// false for a dropped triangle; true (nothing counted) for a kept one.
inline bool keepTriangle(ReadReport& report, bool bad_index, bool non_finite, bool repeated) {
  if (bad_index) {
    ++report.bad_index_dropped;
  } else if (non_finite) {
    ++report.non_finite_dropped;
  } else if (repeated) {
    ++report.degenerate_dropped;
  } else {
    return true;
  }
  return false;
}

// The parsed content of one file. Readers fill the arrays, then call finish().
struct MeshAssembly {
  // Corner value for an index that cannot name any vertex (negative, or too
  // large for 32 bits).
  static constexpr std::uint32_t kBadIndex = 0xffffffffu;

  std::vector<glm::dvec3> positions;
  std::vector<glm::vec3> normals;      // empty, or one per position
  std::vector<Rgba8> colors;           // empty, or one per position
  std::vector<std::uint32_t> corners;  // three per triangle, not yet checked
  ReadReport report;                   // readers count polygons_split

  static std::uint32_t toCorner(std::int64_t index) {
    return index < 0 || index >= static_cast<std::int64_t>(kBadIndex) ? kBadIndex : static_cast<std::uint32_t>(index);
  }
  void addTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    corners.push_back(a);
    corners.push_back(b);
    corners.push_back(c);
  }

  // Drops and counts bad triangles (index out of range first, then touching a
  // non-finite vertex, then repeated corners), removes vertices that no kept
  // triangle uses, keeps normals only when every kept vertex has a finite,
  // non-zero one (renormalised), otherwise leaves none (the caller computes
  // them: applyCreaseNormals), and keeps colours only when every vertex has one. Throws
  // InputError naming `path` when no triangle is left. Fills `out_report`
  // when not null.
  Mesh finish(const std::string& path, ReadReport* out_report);
};

// A colour channel already scaled to 0..255, rounded and clamped; NaN gives 0.
std::uint8_t toChannel8(double scaled);

// The lower-case extension of `path` (".obj"), empty when it has none.
std::string meshExtension(const std::string& path);
// Throws the InputError for a file whose extension no reader takes.
[[noreturn]] void refuseMeshExtension(const std::string& path, const std::string& ext);

}  // namespace tessera
