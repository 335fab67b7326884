// How far each stored level of a dataset is from the finest geometry under
// its node, measured from the dataset alone: the sampled two-sided Hausdorff
// distance (common/surface_distance.h) between the level and level 0 of the
// leaves of the node's subtree, as decoded. What the level-error benchmark
// prints and the test of the builder's stored errors checks them against.
// Cost: every level of every node measured once, the finest triangles of a
// subtree held while its nodes are measured.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "dataset/dataset_reader.h"

namespace tessera::dataset {

struct LevelDeviation {
  std::uint32_t node = 0, level = 0, depth = 0, triangles = 0;
  bool leaf = false;
  double stored_m = 0.0;   // the error the dataset stores
  double away_m = 0.0;     // from the level to the finest: geometry it adds or moves
  double missing_m = 0.0;  // from the finest to the level: geometry it lost
  double size_m = 0.0;     // the node box's largest side
  double measured() const { return away_m > missing_m ? away_m : missing_m; }
};

struct DeviationSampling {
  std::uint64_t max_triangles = 2000000;  // nodes whose subtree holds more finest triangles are left out
  std::size_t samples = 4000;             // a side: this many by area and as many by triangle, plus every vertex
  std::uint64_t seed = 11;
};

// Calls `each` for every level measured (level 0 of a leaf is the finest
// itself and is not), children before parents. `skipped` counts the levels
// left out by max_triangles. False with `error` set when a level cannot be read.
bool measureLevelDeviations(const DatasetReader& reader, const DeviationSampling& sampling,
                            const std::function<void(const LevelDeviation&)>& each, std::uint64_t& skipped,
                            std::string& error);

}  // namespace tessera::dataset
