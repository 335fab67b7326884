// Where a process's in-memory scene comes from: the built-in plant generator
// or a mesh file. Shared by tessera-server and tessera-render so that both
// draw exactly the same triangles.
#pragma once

#include <cstdint>
#include <string>

#include "common/crease_normals.h"
#include "common/mesh.h"

namespace CLI {
class App;
}

namespace tessera {

struct SceneSource {
  std::string mesh_path;                             // empty: the plant generator
  std::uint64_t triangles = 2'000'000;               // plant only
  std::uint64_t seed = 1;                            // plant only
  double crease_angle_deg = kDefaultCreaseAngleDeg;  // a mesh without normals (common/crease_normals.h)
};

// Adds --mesh, --triangles, --seed and --crease-angle to a command line.
void addSceneOptions(CLI::App& app, SceneSource& source);

// Loads or generates the scene; a mesh file without (usable) normals gets
// them from the crease-angle rule, as tessera-build gives its dataset.
// Throws InputError for a bad mesh file.
// `description` (optional) receives one line such as
// "plant seed 1: 2000000 triangles, 1818258 vertices".
Mesh loadScene(const SceneSource& source, std::string* description = nullptr);

}  // namespace tessera
