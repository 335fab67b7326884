// The plant generator in pieces, for the streaming plant source: the same
// triangles as generatePlant(), in the same order, one unit (the ground, a
// plot's racks, a cell, the bridges, the filler) at a time. Private to
// input/. One instance per thread.
#pragma once

#include <cstdint>
#include <memory>

#include "common/mesh.h"
#include "input/plant_generator.h"

namespace tessera {

class PlantStream {
 public:
  // Runs the generator's budget solve (its counting passes, O(items)).
  explicit PlantStream(const PlantOptions& options);
  ~PlantStream();
  PlantStream(const PlantStream&) = delete;
  PlantStream& operator=(const PlantStream&) = delete;

  // Replaces `unit` with the next unit's vertices and triangles (indices
  // local to `unit`); false after the last. Units may hold no triangle.
  bool nextUnit(Mesh& unit);
  // Triangles and vertices of the whole plant (exact).
  std::uint64_t totalTriangles() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
