// STL reader, binary and ascii: a streaming pass over the facets (StlParser),
// then, for the Mesh path, corners welded by exact position (STL has no
// shared vertices) and MeshAssembly's checks. Format: 3D Systems,
// "StereoLithography Interface Specification", 1989. O(file size) time; the
// Mesh path holds a hash map of the distinct positions.
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <unordered_map>

#include "input/mesh_assembly.h"
#include "input/mesh_reader.h"
#include "input/stl_parser.h"

namespace tessera {

namespace {

constexpr std::uint64_t kHeaderBytes = 84;
constexpr std::uint64_t kRecordBytes = 50;

float loadFloatLe(const unsigned char* b) {
  std::uint32_t u =
      std::uint32_t{b[0]} | std::uint32_t{b[1]} << 8 | std::uint32_t{b[2]} << 16 | std::uint32_t{b[3]} << 24;
  return std::bit_cast<float>(u);
}

bool equalsNoCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != b[i]) return false;
  }
  return true;
}

}  // namespace

StlParser::StlParser(const std::string& path) : in_(path) {
  const std::uint64_t size = in_.size();
  // Peek at the first KiB through a second handle: in_ only reads forwards.
  unsigned char head[1024];
  std::size_t got = 0;
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    got = std::fread(head, 1, sizeof head, f);
    std::fclose(f);
  }
  if (got == 0) throw InputError(path + ": file is empty");
  std::uint64_t count = 0;
  if (got >= kHeaderBytes) {
    count = std::uint64_t{head[80]} | std::uint64_t{head[81]} << 8 | std::uint64_t{head[82]} << 16 |
            std::uint64_t{head[83]} << 24;
  }
  const bool size_fits = got >= kHeaderBytes && size == kHeaderBytes + kRecordBytes * count;
  bool text = got >= 5 && std::memcmp(head, "solid", 5) == 0;
  for (std::size_t i = 0; i < got && text; ++i) {
    text = head[i] >= 0x20 || head[i] == '\t' || head[i] == '\n' || head[i] == '\r';
  }
  binary_ = size_fits || !text;
  if (!binary_) return;
  declared_ = count;
  if (size < kHeaderBytes) {
    throw InputError(path + ": byte " + std::to_string(size) +
                     ": file ends inside the 84-byte binary STL header (truncated?)");
  }
  if (size != kHeaderBytes + kRecordBytes * count) {
    const std::uint64_t room = (size - kHeaderBytes) / kRecordBytes;
    if (size < kHeaderBytes + kRecordBytes * count) {
      throw InputError(path + ": byte " + std::to_string(size) + ": file ends inside facet " + std::to_string(room) +
                       " of " + std::to_string(count) + " that the header declares (truncated, or the count lies?)");
    }
    throw InputError(path + ": byte " + std::to_string(kHeaderBytes + kRecordBytes * count) + ": " +
                     std::to_string(size - kHeaderBytes - kRecordBytes * count) + " bytes after the last of the " +
                     std::to_string(count) +
                     " facets the header declares (the count lies?); expected a file of 84 + 50 * " +
                     std::to_string(count) + " bytes");
  }
  in_.skip(kHeaderBytes);
}

void StlParser::failLine(const std::string& what) const {
  throw InputError(in_.path() + ": line " + std::to_string(in_.line()) + ": " + what);
}

std::string_view StlParser::token() {
  std::string_view t = nextToken(rest_);
  while (t.empty()) {
    if (!in_.readLine(rest_)) return {};
    // Tabs and spaces separate tokens; a stray '\r' or '\f' does too.
    t = nextToken(rest_);
    while (!t.empty() && (t.back() == '\r' || t.back() == '\f')) t.remove_suffix(1);
  }
  return t;
}

void StlParser::expect(std::string_view word) {
  const std::string_view t = token();
  if (!equalsNoCase(t, word)) {
    failLine("expected '" + std::string(word) + "', found " +
             (t.empty() ? std::string("the end of the file (truncated?)") : quoted(t)));
  }
}

double StlParser::number(const char* what) {
  const std::string_view t = token();
  double v = 0.0;
  if (!parseDouble(t, v)) {
    failLine(std::string("expected a number for ") + what + ", found " +
             (t.empty() ? std::string("the end of the file (truncated?)") : quoted(t)));
  }
  return v;
}

// One facet, or false at the end of the file. Between solids, "solid <name>"
// and "endsolid <name>" lines are taken whole (names may contain spaces).
bool StlParser::readAsciiFacet(std::vector<StlFacet>& out, ReadReport& report) {
  while (true) {
    const std::string_view t = token();
    if (t.empty()) {
      if (in_solid_) failLine("file ends inside a solid (no 'endsolid'; truncated?)");
      return false;
    }
    if (!in_solid_) {
      if (!equalsNoCase(t, "solid")) failLine("expected 'solid', found " + quoted(t));
      in_solid_ = true;
      rest_ = {};  // the name
      continue;
    }
    if (equalsNoCase(t, "endsolid")) {
      in_solid_ = false;
      rest_ = {};
      continue;
    }
    if (!equalsNoCase(t, "facet")) {
      failLine("expected 'facet' or 'endsolid', found " + quoted(t));
    }
    expect("normal");
    glm::vec3 normal;
    normal.x = static_cast<float>(number("the x component of a facet normal"));
    normal.y = static_cast<float>(number("the y component of a facet normal"));
    normal.z = static_cast<float>(number("the z component of a facet normal"));
    expect("outer");
    expect("loop");
    loop_.clear();
    while (true) {
      const std::string_view v = token();
      if (equalsNoCase(v, "endloop")) break;
      if (!equalsNoCase(v, "vertex")) {
        failLine("expected 'vertex' or 'endloop', found " +
                 (v.empty() ? std::string("the end of the file (truncated?)") : quoted(v)));
      }
      glm::dvec3 p;
      p.x = number("the x coordinate of a vertex");
      p.y = number("the y coordinate of a vertex");
      p.z = number("the z coordinate of a vertex");
      loop_.push_back(p);
    }
    expect("endfacet");
    if (loop_.size() < 3) {
      ++report.degenerate_dropped;
      continue;
    }
    if (loop_.size() > 3) ++report.polygons_split;
    for (std::size_t k = 1; k + 1 < loop_.size(); ++k) {
      out.push_back(StlFacet{{loop_[0], loop_[k], loop_[k + 1]}, normal});
    }
    return true;
  }
}

std::size_t StlParser::read(std::vector<StlFacet>& out, std::size_t max_facets, ReadReport& report) {
  const std::size_t start = out.size();
  if (binary_) {
    unsigned char rec[kRecordBytes];
    while (out.size() - start < max_facets && done_ < declared_) {
      if (in_.read(rec, kRecordBytes) != kRecordBytes) {
        // The size was checked at open: only a file that shrank since gets here.
        throw InputError(in_.path() + ": byte " + std::to_string(in_.offset()) + ": file ends inside facet " +
                         std::to_string(done_) + " of " + std::to_string(declared_) + " (truncated while reading?)");
      }
      StlFacet f;
      f.normal = {loadFloatLe(rec), loadFloatLe(rec + 4), loadFloatLe(rec + 8)};
      for (int c = 0; c < 3; ++c) {
        const unsigned char* p = rec + 12 + 12 * c;
        f.corners[c] = {loadFloatLe(p), loadFloatLe(p + 4), loadFloatLe(p + 8)};
      }
      out.push_back(f);
      ++done_;
    }
    return out.size() - start;
  }
  while (out.size() - start < max_facets && readAsciiFacet(out, report)) {
  }
  return out.size() - start;
}

Mesh readStl(const std::string& path, ReadReport* report) {
  StlParser parser(path);
  MeshAssembly mesh;
  struct Hash {
    std::size_t operator()(const glm::dvec3& p) const {
      std::uint64_t h = 0x9e3779b97f4a7c15ull;
      for (int a = 0; a < 3; ++a) {
        const double v = p[a] == 0.0 ? 0.0 : p[a];  // -0 and +0 weld
        h = (h ^ std::bit_cast<std::uint64_t>(v)) * 0xff51afd7ed558ccdull;
        h ^= h >> 32;
      }
      return static_cast<std::size_t>(h);
    }
  };
  std::unordered_map<glm::dvec3, std::uint32_t, Hash> index;
  auto weld = [&](const glm::dvec3& p) {
    // NaN never equals itself: each non-finite corner gets its own vertex,
    // which finish() then drops with its triangles.
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) {
      mesh.positions.push_back(p);
      return static_cast<std::uint32_t>(mesh.positions.size() - 1);
    }
    const auto [it, added] = index.try_emplace(p, static_cast<std::uint32_t>(mesh.positions.size()));
    if (added) mesh.positions.push_back(p);
    return it->second;
  };
  std::vector<StlFacet> facets;
  constexpr std::size_t kChunk = 1 << 14;
  while (true) {
    facets.clear();
    if (parser.read(facets, kChunk, mesh.report) == 0) break;
    for (const StlFacet& f : facets) {
      const std::uint32_t a = weld(f.corners[0]);
      const std::uint32_t b = weld(f.corners[1]);
      const std::uint32_t c = weld(f.corners[2]);
      mesh.addTriangle(a, b, c);
    }
  }
  return mesh.finish(path, report);
}

}  // namespace tessera
