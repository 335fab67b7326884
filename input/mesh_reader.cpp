// Mesh file dispatch by extension and the one-line summary of a ReadReport.
// O(1) besides the chosen reader.
#include "input/mesh_reader.h"

#include <string>

#include "input/mesh_assembly.h"

namespace tessera {

std::string ReadReport::summary() const {
  std::string out = std::to_string(triangles) + " triangles kept";
  if (polygons_split != 0) {
    out += ", " + std::to_string(polygons_split) + " polygons fan-triangulated";
  }
  const std::uint64_t dropped = degenerate_dropped + bad_index_dropped + non_finite_dropped;
  if (dropped == 0) {
    out += ", none dropped";
  } else {
    out += ", " + std::to_string(dropped) + " dropped (" + std::to_string(degenerate_dropped) + " degenerate, " +
           std::to_string(bad_index_dropped) + " with an index out of range, " + std::to_string(non_finite_dropped) +
           " touching a NaN/inf vertex)";
  }
  return out;
}

Mesh readMesh(const std::string& path, ReadReport* report) {
  const std::string ext = meshExtension(path);
  if (ext == ".obj") return readObj(path, report);
  if (ext == ".ply") return readPly(path, report);
  if (ext == ".stl") return readStl(path, report);
  refuseMeshExtension(path, ext);
}

}  // namespace tessera
