// STL (stereolithography) parsing shared by readStl() and the streaming STL
// source: binary (80-byte header, u32 count, 50-byte records) and ascii
// (solid / facet normal / outer loop / vertex / endloop / endfacet /
// endsolid). Facets come out raw, as in the file: the caller applies the
// dropping rules. Private to input/.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "input/file_reader.h"
#include "input/mesh_reader.h"

namespace tessera {

struct StlFacet {
  glm::dvec3 corners[3];
  glm::vec3 normal;  // as written: may be zero, not unit, or NaN
};

// Binary or ascii is decided once at construction: binary when the size is
// exactly 84 + 50 n for the count n at byte 80, ascii when the file starts
// with "solid" and its first KiB is text, otherwise binary, and then a size
// that disagrees with the count is refused (InputError naming the byte
// offset: truncated, or a count that lies). One instance per thread.
class StlParser {
 public:
  explicit StlParser(const std::string& path);

  bool binary() const { return binary_; }
  // Binary: the count in the header; ascii: 0 (unknown).
  std::uint64_t declaredFacets() const { return declared_; }
  // Appends up to `max_facets` facets to `out` (not cleared); returns the
  // number appended, 0 only at the end. Ascii facets with more than three
  // vertices are fan-triangulated (counted in polygons_split) and those with
  // fewer dropped (degenerate_dropped) in `report`.
  std::size_t read(std::vector<StlFacet>& out, std::size_t max_facets, ReadReport& report);

  std::uint64_t offset() const { return in_.offset(); }
  std::uint64_t size() const { return in_.size(); }
  const std::string& path() const { return in_.path(); }

 private:
  [[noreturn]] void failLine(const std::string& what) const;
  std::string_view token();  // next ascii token across lines; empty at the end
  void expect(std::string_view word);
  double number(const char* what);
  bool readAsciiFacet(std::vector<StlFacet>& out, ReadReport& report);

  FileReader in_;
  bool binary_ = false;
  std::uint64_t declared_ = 0;
  std::uint64_t done_ = 0;  // binary facets read
  std::string_view rest_;   // unread part of the current ascii line
  bool in_solid_ = false;
  std::vector<glm::dvec3> loop_;  // vertices of the current ascii facet
};

}  // namespace tessera
