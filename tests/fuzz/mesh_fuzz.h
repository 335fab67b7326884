// The body shared by the OBJ, PLY and STL fuzz targets. The input is the
// file's bytes, served from memory (fuzz_util.h MemoryFile) under a name with
// the format's extension, and read two ways:
//  - the Mesh reader (readObj/readPly/readStl): a returned mesh must satisfy
//    common/mesh.h (indices in range, finite positions, unit normals, arrays
//    of matching lengths) and agree with its report; otherwise InputError;
//  - the streaming source (openTriangleSource) twice: vertices in memory with
//    large batches, and a 1 KiB vertex budget that spills to disk with
//    batches of 3 triangles. Both must give bit-identical triangles and
//    reports, or the same InputError; every corner is finite, every normal
//    unit length.
#pragma once

#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "common/mesh.h"
#include "input/mesh_reader.h"
#include "input/sources.h"
#include "tests/fuzz/fuzz_util.h"

namespace tessera::fuzz {

inline bool unitLength(const glm::vec3& n) {
  const double len = std::sqrt(double{n.x} * n.x + double{n.y} * n.y + double{n.z} * n.z);
  return std::fabs(len - 1.0) < 1e-3;
}

inline bool finite3(const glm::dvec3& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

inline void checkMesh(const Mesh& m, const ReadReport& r) {
  FUZZ_CHECK(!m.indices.empty() && m.indices.size() % 3 == 0);
  FUZZ_CHECK(r.triangles == m.triangleCount());
  for (std::uint32_t i : m.indices) FUZZ_CHECK(i < m.positions.size());
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    FUZZ_CHECK(m.indices[t] != m.indices[t + 1] && m.indices[t + 1] != m.indices[t + 2] &&
               m.indices[t] != m.indices[t + 2]);
  }
  for (const glm::dvec3& p : m.positions) FUZZ_CHECK(finite3(p));
  FUZZ_CHECK(m.normals.empty() || m.normals.size() == m.positions.size());
  for (const glm::vec3& n : m.normals) FUZZ_CHECK(unitLength(n));
  FUZZ_CHECK(m.colors.empty() || m.colors.size() == m.positions.size());
}

struct StreamResult {
  std::vector<double> corners;  // x y z per corner
  std::vector<float> normals;
  std::vector<std::uint8_t> colors;
  ReadReport report;
  std::optional<std::string> error;
};

inline StreamResult readStream(const std::string& path, const VertexStoreOptions& options, std::size_t batch) {
  StreamResult out;
  try {
    std::unique_ptr<TriangleSource> source = openTriangleSource(path, options);
    TriangleBatch b;
    while (source->next(b, batch)) {
      FUZZ_CHECK(b.triangleCount() > 0 && b.triangleCount() <= batch && b.corners.size() % 3 == 0);
      FUZZ_CHECK(b.normals.size() == (source->hasNormals() ? b.corners.size() : 0));
      FUZZ_CHECK(b.colors.size() == (source->hasColors() ? b.corners.size() : 0));
      for (const glm::dvec3& p : b.corners) {
        FUZZ_CHECK(finite3(p));
        out.corners.insert(out.corners.end(), {p.x, p.y, p.z});
      }
      for (const glm::vec3& n : b.normals) {
        FUZZ_CHECK(unitLength(n));
        out.normals.insert(out.normals.end(), {n.x, n.y, n.z});
      }
      for (const Rgba8& c : b.colors) out.colors.insert(out.colors.end(), {c.r, c.g, c.b, c.a});
    }
    FUZZ_CHECK(b.triangleCount() == 0);
    out.report = source->report();
    FUZZ_CHECK(out.report.triangles * 9 == out.corners.size());
    FUZZ_CHECK(source->progressDone() <= source->progressTotal() || source->progressTotal() == 0);
  } catch (const InputError& e) {
    out.error = e.what();
    FUZZ_CHECK(!out.error->empty());
  }
  return out;
}

inline bool sameBits(const void* a, const void* b, std::size_t n) { return n == 0 || std::memcmp(a, b, n) == 0; }

inline void fuzzMeshFile(const std::uint8_t* data, std::size_t size, const char* extension,
                         Mesh (*read)(const std::string&, ReadReport*)) {
  static MemoryFile file(std::string("input") + extension);
  static ScratchDir spill;
  file.write(data, size);

  try {
    ReadReport report;
    const Mesh mesh = read(file.path(), &report);
    checkMesh(mesh, report);
  } catch (const InputError& e) {
    FUZZ_CHECK(std::strlen(e.what()) > 0);
  }

  const StreamResult in_memory = readStream(file.path(), VertexStoreOptions{}, 4096);
  VertexStoreOptions tiny;
  tiny.memory_bytes = 1024;
  tiny.block_bytes = 128;
  tiny.spill_dir = spill.path() + "/spill";
  const StreamResult spilled = readStream(file.path(), tiny, 3);
  FUZZ_CHECK(in_memory.error == spilled.error);
  if (in_memory.error) return;
  FUZZ_CHECK(in_memory.corners.size() == spilled.corners.size() &&
             sameBits(in_memory.corners.data(), spilled.corners.data(), in_memory.corners.size() * sizeof(double)));
  FUZZ_CHECK(in_memory.normals.size() == spilled.normals.size() &&
             sameBits(in_memory.normals.data(), spilled.normals.data(), in_memory.normals.size() * sizeof(float)));
  FUZZ_CHECK(in_memory.colors == spilled.colors);
  const ReadReport& a = in_memory.report;
  const ReadReport& b = spilled.report;
  FUZZ_CHECK(a.triangles == b.triangles && a.polygons_split == b.polygons_split &&
             a.degenerate_dropped == b.degenerate_dropped && a.bad_index_dropped == b.bad_index_dropped &&
             a.non_finite_dropped == b.non_finite_dropped);
}

}  // namespace tessera::fuzz
