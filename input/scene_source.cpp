// The scene a server or the reference renderer draws: a mesh file or the
// built-in plant, chosen on the command line. Cost: that of the reader or
// generator plus one normal pass when the file has none (crease_normals.h).
#include "input/scene_source.h"

#include <cstdio>

#include <CLI/CLI.hpp>

#include "input/mesh_reader.h"
#include "input/plant_generator.h"

namespace tessera {

void addConfigOption(CLI::App& app) {
  app.set_config("--config", "",
                 "read options from this TOML file: name = value, each name an option's long name without its "
                 "dashes (e.g. color-map = \"inferno\"; config/points/); the command line overrides it")
      ->check(CLI::ExistingFile);
  app.allow_config_extras(false);
}

bool reportConfigError(const CLI::App& app, const CLI::ParseError& e, const char* program) {
  if (dynamic_cast<const CLI::ConfigError*>(&e) == nullptr) return false;
  if (program == nullptr) return true;
  const CLI::Option* config = app.get_config_ptr();
  const std::string file = config != nullptr && config->count() > 0 ? config->as<std::string>() : "";
  std::fprintf(stderr,
               "%s: --config %s: %s (each key is an option's long name without its dashes; --help lists them)\n",
               program, file.c_str(), e.what());
  return true;
}

void addSceneOptions(CLI::App& app, SceneSource& source) {
  app.add_option("--mesh", source.mesh_path, "mesh file (.obj, .ply, .stl) to draw instead of the built-in plant");
  app.add_option("--crease-angle", source.crease_angle_deg,
                 "a mesh file without normals gets vertex normals (area- and angle-weighted), split where its "
                 "faces meet at more than this angle in degrees: a box stays faceted, a scan smooth; 180 smooths "
                 "everything, 0 draws every face flat. The same rule and default as tessera-build's")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 180.0));
  app.add_option("--triangles", source.triangles, "triangles of the built-in plant (more make it denser, not larger)")
      ->capture_default_str()
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1'000'000'000}));
  app.add_option("--seed", source.seed, "seed of the built-in plant")->capture_default_str();
}

Mesh loadScene(const SceneSource& source, std::string* description) {
  Mesh mesh;
  std::string what;
  if (source.mesh_path.empty()) {
    PlantOptions options;
    options.target_triangles = source.triangles;
    options.seed = source.seed;
    mesh = generatePlant(options);
    what = "plant seed " + std::to_string(source.seed);
  } else {
    ReadReport report;
    mesh = readMesh(source.mesh_path, &report);
    what = source.mesh_path;
    if (report.polygons_split + report.degenerate_dropped + report.bad_index_dropped + report.non_finite_dropped != 0) {
      what += " (" + report.summary() + ")";
    }
  }
  applyCreaseNormals(mesh, CreaseNormalRule(source.crease_angle_deg));
  if (description != nullptr) {
    *description = what + ": " + std::to_string(mesh.triangleCount()) + " triangles, " +
                   std::to_string(mesh.vertexCount()) + " vertices";
  }
  return mesh;
}

}  // namespace tessera
