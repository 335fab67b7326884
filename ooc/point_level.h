// A point dataset's level in the geometry cache: the fetch threads decode a
// point payload (dataset/point_payload.h) into this, kept as the entry's
// derived level in place of triangle arrays, and charged its arrays.
#pragma once

#include <cstdint>
#include <utility>

#include "dataset/dataset_format.h"
#include "dataset/point_payload.h"
#include "ooc/geometry_cache.h"

namespace tessera::ooc {

class PointLevel final : public DerivedLevel {
 public:
  explicit PointLevel(dataset::NodePoints points) : points_(std::move(points)) {}
  const dataset::NodePoints& points() const { return points_; }
  std::uint64_t bytes() const override;

 private:
  dataset::NodePoints points_;
};

// Bytes the decoded arrays of `points` points of a dataset with `h`'s
// attributes take: positions 12, radius and weight 8, normal, colour and
// scalar 4 each when present.
std::uint64_t pointArrayBytes(std::uint64_t points, const dataset::Hierarchy& h);

// The points of a pinned entry of a point dataset; null for another entry.
inline const dataset::NodePoints* pointsOf(const GeometryPin& pin) {
  const auto* level = dynamic_cast<const PointLevel*>(pin.derived());
  return level ? &level->points() : nullptr;
}

}  // namespace tessera::ooc
