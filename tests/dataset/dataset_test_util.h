// Shared fixtures of the dataset tests: scratch directories, small meshes,
// and the plant split naively into a root and its 8 octant children.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "common/mesh.h"
#include "dataset/dataset_reader.h"
#include "dataset/dataset_writer.h"

namespace tessera::dataset::test {

// A fresh, empty directory under the system temp dir, removed on destruction.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// An axis-aligned box surface (12 triangles) spanning `box`, with normals and colours.
Mesh boxMesh(const Box3& box, Rgba8 color = {200, 100, 50, 255});

// Root (box [0,4]^3, one coarse level) with two children, each with two
// levels; deterministic. Returns false with a reason when the writer fails.
bool writeSmallDataset(const std::string& dir, const WriterOptions& options, std::string& error);

struct SplitScene {
  Mesh whole;
  std::vector<Mesh> children;  // non-empty octants
  Mesh coarse;                 // meshopt_simplify of the whole
  float coarse_error_m = 0.0f;
};
// The mesh split by triangle centroid octant around the box centre (vertices
// duplicated per child), plus a simplified root level.
SplitScene splitByOctant(const Mesh& mesh, std::size_t coarse_triangles);

// Writes root + children; the root holds the coarse level, children level 0.
bool writeSplitScene(const std::string& dir, const SplitScene& scene, const WriterOptions& options, std::string& error);

std::vector<std::uint8_t> readFile(const std::string& path);
void writeBytes(const std::string& path, const std::vector<std::uint8_t>& bytes);

}  // namespace tessera::dataset::test
