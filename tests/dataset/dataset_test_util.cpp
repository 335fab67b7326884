#include "tests/dataset/dataset_test_util.h"

#include <fstream>
#include <iterator>

#include <meshoptimizer.h>
#include <unistd.h>

namespace tessera::dataset::test {
namespace fs = std::filesystem;

ScratchDir::ScratchDir() {
  static int counter = 0;
  path_ = (fs::temp_directory_path() /
           ("tessera_dataset_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++)))
              .string();
  fs::remove_all(path_);
  fs::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

Mesh boxMesh(const Box3& box, Rgba8 color) {
  Mesh m;
  // 6 faces x 4 vertices, so each face has its own normal.
  const glm::dvec3 lo = box.min, hi = box.max;
  const glm::dvec3 c[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                           {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
  const int faces[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};
  const glm::vec3 normals[6] = {{0, 0, -1}, {0, 0, 1}, {0, -1, 0}, {0, 1, 0}, {1, 0, 0}, {-1, 0, 0}};
  for (int f = 0; f < 6; ++f) {
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (int k = 0; k < 4; ++k) {
      m.positions.push_back(c[faces[f][k]]);
      m.normals.push_back(normals[f]);
      m.colors.push_back(color);
    }
    for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
  }
  return m;
}

bool writeSmallDataset(const std::string& dir, const WriterOptions& options, std::string& error) {
  DatasetWriter w;
  if (!w.open(dir, options, error)) return false;
  Box3 root_box{{0, 0, 0}, {4, 4, 4}};
  const NodeId root = w.addNode(kNoNode, root_box);
  const NodeId a = w.addNode(root, Box3{{0, 0, 0}, {2, 4, 4}});
  const NodeId b = w.addNode(root, Box3{{2, 0, 0}, {4, 4, 4}});
  std::array<std::uint8_t, kVisibilitySamples> vis{};
  for (std::size_t k = 0; k < vis.size(); ++k) vis[k] = static_cast<std::uint8_t>(10 * k);
  w.setVisibility(a, vis);
  w.setNormalCone(b, {0, 0, 1}, 0.5f);
  const Mesh ma = boxMesh(Box3{{0.25, 0.5, 0.5}, {1.75, 3.5, 3.5}});
  const Mesh mb = boxMesh(Box3{{2.5, 1, 1}, {3.5, 3, 3}}, {10, 20, 30, 255});
  const Mesh mr = boxMesh(Box3{{0.25, 0.5, 0.5}, {3.5, 3.5, 3.5}});
  return w.addLevel(a, MeshView::of(ma), 0.0f, error) && w.addLevel(a, MeshView::of(ma), 0.01f, error) &&
         w.addLevel(b, MeshView::of(mb), 0.0f, error) && w.addLevel(b, MeshView::of(mb), 0.02f, error) &&
         w.addLevel(root, MeshView::of(mr), 0.5f, error) && w.finish(error);
}

SplitScene splitByOctant(const Mesh& mesh, std::size_t coarse_triangles) {
  SplitScene s;
  s.whole = mesh;
  const Box3 box = bounds(mesh);
  const glm::dvec3 c = box.center();
  std::vector<Mesh> oct(8);
  std::vector<std::vector<std::uint32_t>> remap(8, std::vector<std::uint32_t>(mesh.vertexCount(), ~0u));
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    const std::uint32_t* tri = &mesh.indices[3 * t];
    const glm::dvec3 centroid = (mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]]) / 3.0;
    const int o = (centroid.x >= c.x ? 1 : 0) | (centroid.y >= c.y ? 2 : 0) | (centroid.z >= c.z ? 4 : 0);
    Mesh& m = oct[o];
    for (int k = 0; k < 3; ++k) {
      std::uint32_t& r = remap[o][tri[k]];
      if (r == ~0u) {
        r = static_cast<std::uint32_t>(m.positions.size());
        m.positions.push_back(mesh.positions[tri[k]]);
        if (mesh.hasNormals()) m.normals.push_back(mesh.normals[tri[k]]);
        if (mesh.hasColors()) m.colors.push_back(mesh.colors[tri[k]]);
      }
      m.indices.push_back(r);
    }
  }
  for (Mesh& m : oct) {
    if (!m.indices.empty()) s.children.push_back(std::move(m));
  }
  // Coarse root level: float positions relative to the centre for the simplifier.
  std::vector<float> xyz(mesh.vertexCount() * 3);
  for (std::size_t i = 0; i < mesh.vertexCount(); ++i) {
    for (int a = 0; a < 3; ++a) xyz[3 * i + a] = static_cast<float>(mesh.positions[i][a] - c[a]);
  }
  std::vector<std::uint32_t> idx(mesh.indices.size());
  float rel_error = 0.0f;
  idx.resize(meshopt_simplify(idx.data(), mesh.indices.data(), mesh.indices.size(), xyz.data(), mesh.vertexCount(), 12,
                              coarse_triangles * 3, 1.0f, 0, &rel_error));
  s.coarse = mesh;
  s.coarse.indices = idx;
  s.coarse_error_m = rel_error * meshopt_simplifyScale(xyz.data(), mesh.vertexCount(), 12);
  return s;
}

bool writeSplitScene(const std::string& dir, const SplitScene& scene, const WriterOptions& options,
                     std::string& error) {
  DatasetWriter w;
  if (!w.open(dir, options, error)) return false;
  const NodeId root = w.addNode(kNoNode, bounds(scene.whole));
  for (const Mesh& m : scene.children) {
    const NodeId n = w.addNode(root, bounds(m));
    if (!w.addLevel(n, MeshView::of(m), 0.0f, error)) return false;
  }
  if (!w.addLevel(root, MeshView::of(scene.coarse), scene.coarse_error_m, error)) return false;
  return w.finish(error);
}

std::vector<std::uint8_t> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeBytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace tessera::dataset::test
