// The built-in default scene: a procedural industrial plant (pipes, tanks,
// boxes, walkways) of high depth complexity.
#pragma once

#include <cstdint>

#include "common/mesh.h"

namespace tessera {

struct PlantOptions {
  std::uint64_t target_triangles = 2'000'000;
  std::uint64_t seed = 1;
};

// Deterministic: the same options give the same mesh, bit for bit, on every
// platform (own PRNG, no std distributions). The result has per-vertex
// normals and colours and about target_triangles triangles (within 5%).
// World frame: Z up, metres; the plant always fills plantSiteBounds(), so
// the camera paths in config/paths/ fit any triangle count: more triangles
// make a denser plant, not a larger one.
Mesh generatePlant(const PlantOptions& options);

Box3 plantSiteBounds();  // x, y in [-100, 100], z in [0, 40]

// Open corridors for fly-through camera paths, at every target and seed: the
// roads. Inside them only the ground (z = 0) and road markings (z <= 0.03)
// exist for 0.05 <= z <= 12; pipe bridges cross above z = 12.5.
//   main roads:  |y| < 7 (along x) and |x| < 7 (along y), x or y in [-100, 100]
//   ring roads:  |x - 60|, |x + 60|, |y - 60| or |y + 60| < 5, likewise full length
// They cross at (0, 0), (+-60, 0), (0, +-60) and (+-60, +-60). The bridges
// are the only solids above a road: 12.5 <= z <= 14, and only where the
// coordinate along the road, c, has 14 < |c| < 48 or 72 < |c| < 93. So a
// path may also climb out of a road, or fly above z = 14 anywhere. Details in
// plant_generator.cpp; tests/input/plant_generator_test.cpp checks them.

}  // namespace tessera
