// Streams of points for the point-cloud builder: a PLY file without faces,
// or one of the built-in point generators, read in batches whose size the
// caller chooses, so the builder's memory is set by its budget, not by the
// input. Points that cannot be placed (a NaN or infinite coordinate) are
// dropped and counted in report(). One source belongs to one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"
#include "input/mesh_reader.h"  // InputError

namespace tessera {

// Positions in world metres (double); each other array is empty or holds one
// entry per point.
struct PointBatch {
  std::vector<glm::dvec3> positions;
  std::vector<glm::vec3> normals;  // unit length, or zero where a file gives none usable
  std::vector<Rgba8> colors;
  std::vector<float> scalars;  // one named quantity per point (PointSource::scalarName)
  std::vector<float> radii;    // metres; a splat's radius
  std::size_t size() const { return positions.size(); }
  void clear() {
    positions.clear();
    normals.clear();
    colors.clear();
    scalars.clear();
    radii.clear();
  }
};

struct PointReport {
  std::uint64_t points = 0;              // points kept
  std::uint64_t non_finite_dropped = 0;  // a coordinate NaN or infinite
  std::uint64_t bad_radius = 0;          // a radius NaN, infinite or negative: the default radius instead
  std::string summary() const;
};

class PointSource {
 public:
  virtual ~PointSource() = default;
  // Replaces `out` with the next at most `max_points` points; false (and an
  // empty batch) at the end. Throws InputError for input that cannot be read
  // on, naming the file and the line or byte offset.
  virtual bool next(PointBatch& out, std::size_t max_points) = 0;
  virtual bool hasNormals() const = 0;
  virtual bool hasColors() const = 0;
  virtual bool hasRadii() const = 0;
  // The scalar's name ("intensity", "density"); empty when there is none.
  virtual std::string scalarName() const = 0;
  bool hasScalars() const { return !scalarName().empty(); }
  // Points the source will give at most (a file's header count, a
  // generator's exact count); progress is counted in points.
  virtual std::uint64_t expectedPoints() const = 0;
  virtual std::uint64_t progressDone() const = 0;
  virtual const PointReport& report() const = 0;
  // One line for summaries, e.g. "scan.ply (binary little-endian PLY, points)".
  virtual std::string description() const = 0;
  // What a splat of this input should look like when the user does not say:
  // true for samples of surfaces (opaque, depth-tested), false for scattered
  // data such as particles (additive or blended splats).
  virtual bool surfaceSamples() const = 0;
};

// Whether `path` is a PLY file whose points are the data: a vertex element
// and no face or tristrips element with records. Reads the header only;
// throws InputError as the PLY reader does for a bad header.
bool isPointCloudPly(const std::string& path);

// A PLY point cloud, streamed: x, y, z (any numeric type); nx, ny, nz;
// red, green, blue (uchar 0..255 or float 0..1); a radius from "radius" (or
// "scale", "size": a diameter is not guessed); and the scalar named
// `scalar_property`, or when that is empty the first of "intensity",
// "scalar", "value", "density", "temperature" the vertex element has.
// Faces are refused (that is a mesh: openTriangleSource). Throws InputError
// naming the file and the reason.
std::unique_ptr<PointSource> openPlyPointSource(const std::string& path, const std::string& scalar_property = {});

}  // namespace tessera
