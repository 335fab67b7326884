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
class ParseError;
}  // namespace CLI

namespace tessera {

struct SceneSource {
  std::string mesh_path;                             // empty: the plant generator
  std::uint64_t triangles = 2'000'000;               // plant only
  std::uint64_t seed = 1;                            // plant only
  double crease_angle_deg = kDefaultCreaseAngleDeg;  // a mesh without normals (common/crease_normals.h)
};

// Adds --mesh, --triangles, --seed and --crease-angle to a command line.
void addSceneOptions(CLI::App& app, SceneSource& source);

// Adds --config FILE: any of the command line's options from a TOML file,
// `name = value` with the long name without its dashes (a scene's look, e.g.
// a point cloud's `color-map = "inferno"`; config/points/). The command line
// overrides the file; a key that names no option is an error.
void addConfigOption(CLI::App& app);

// When `e` is an error of the --config file: prints it to stderr after
// `program` (unless null: another rank prints it), naming the file, and
// returns true.
bool reportConfigError(const CLI::App& app, const CLI::ParseError& e, const char* program);

// Loads or generates the scene; a mesh file without (usable) normals gets
// them from the crease-angle rule, as tessera-build gives its dataset.
// Throws InputError for a bad mesh file.
// `description` (optional) receives one line such as
// "plant seed 1: 2000000 triangles, 1818258 vertices".
Mesh loadScene(const SceneSource& source, std::string* description = nullptr);

}  // namespace tessera
