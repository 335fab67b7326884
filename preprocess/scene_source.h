// Where a process's in-memory scene comes from: the built-in plant generator
// or a mesh file. Shared by tessera-server and tessera-render so that both
// draw exactly the same triangles.
#pragma once

#include <cstdint>
#include <string>

#include "common/mesh.h"

namespace CLI {
class App;
}

namespace tessera {

struct SceneSource {
  std::string mesh_path;                  // empty: the plant generator
  std::uint64_t triangles = 2'000'000;    // plant only
  std::uint64_t seed = 1;                 // plant only
};

// Adds --mesh, --triangles and --seed to a command line.
void addSceneOptions(CLI::App& app, SceneSource& source);

// Loads or generates the scene. Throws InputError for a bad mesh file.
// `description` (optional) receives one line such as
// "plant seed 1: 2000000 triangles, 1818258 vertices".
Mesh loadScene(const SceneSource& source, std::string* description = nullptr);

}  // namespace tessera
