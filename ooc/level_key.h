// The identity of one cached unit of geometry: one level of detail of one
// node of a dataset (dataset_format.h), as file indices into the hierarchy.
#pragma once

#include <cstdint>
#include <string>

namespace tessera::ooc {

struct LevelKey {
  std::uint32_t node = 0;   // index into Hierarchy::nodes
  std::uint32_t level = 0;  // 0 is the finest, < NodeRecord::level_count

  // One 64-bit value per key, used as the hash-map key.
  std::uint64_t packed() const { return (std::uint64_t{node} << 32) | level; }
  friend bool operator==(const LevelKey&, const LevelKey&) = default;
};

inline std::string toString(const LevelKey& k) {
  return "node " + std::to_string(k.node) + " level " + std::to_string(k.level);
}

}  // namespace tessera::ooc
