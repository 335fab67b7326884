#include "tests/ooc/ooc_test_util.h"

#include <cmath>
#include <fstream>

#include "common/crease_normals.h"
#include "dataset/dataset_writer.h"

namespace tessera::ooc::test {
namespace {

// A k x k grid over the box's xy extent, rippling in z inside the box.
Mesh gridMesh(const Box3& box, int k) {
  Mesh m;
  const glm::dvec3 lo = box.min, size = box.size();
  for (int j = 0; j <= k; ++j) {
    for (int i = 0; i <= k; ++i) {
      const double u = double(i) / k, v = double(j) / k;
      const double z = 0.5 + 0.3 * std::sin(6.0 * u) * std::cos(5.0 * v);
      m.positions.push_back({lo.x + u * size.x, lo.y + v * size.y, lo.z + z * size.z});
    }
  }
  const auto at = [k](int i, int j) { return static_cast<std::uint32_t>(j * (k + 1) + i); };
  for (int j = 0; j < k; ++j) {
    for (int i = 0; i < k; ++i) {
      for (std::uint32_t idx : {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)}) {
        m.indices.push_back(idx);
      }
    }
  }
  applyCreaseNormals(m);
  return m;
}

Box3 octant(const Box3& b, int o) {
  const glm::dvec3 c = b.center();
  Box3 r;
  r.min = {(o & 1) ? c.x : b.min.x, (o & 2) ? c.y : b.min.y, (o & 4) ? c.z : b.min.z};
  r.max = {(o & 1) ? b.max.x : c.x, (o & 2) ? b.max.y : c.y, (o & 4) ? b.max.z : c.z};
  return r;
}

Box3 shrunk(const Box3& b, double f) {
  const glm::dvec3 c = b.center(), h = b.size() * (0.5 * f);
  return Box3{c - h, c + h};
}

bool addNodeLevels(dataset::DatasetWriter& w, dataset::NodeId n, const Box3& box, int serial, float coarse_error_m,
                   std::string& error) {
  const Mesh fine = gridMesh(shrunk(box, 0.9), 4 + 4 * (serial % 5));
  const Mesh coarse = dataset::test::boxMesh(shrunk(box, 0.9));
  return w.addLevel(n, dataset::MeshView::of(fine), 0.0f, error) &&
         w.addLevel(n, dataset::MeshView::of(coarse), coarse_error_m, error);
}

}  // namespace

bool writeOctreeDataset(const std::string& dir, int depth, std::string& error) {
  dataset::DatasetWriter w;
  dataset::WriterOptions options;
  if (!w.open(dir, options, error)) return false;
  const Box3 root_box{{0, 0, 0}, {16, 16, 16}};
  const dataset::NodeId root = w.addNode(dataset::kNoNode, root_box);
  int serial = 0;
  for (int a = 0; a < 8; ++a) {
    const Box3 box_a = octant(root_box, a);
    const dataset::NodeId na = w.addNode(root, box_a);
    if (!addNodeLevels(w, na, box_a, serial++, 0.5f, error)) return false;
    if (depth < 2) continue;
    for (int b = 0; b < 8; ++b) {
      const Box3 box_b = octant(box_a, b);
      const dataset::NodeId nb = w.addNode(na, box_b);
      if (!addNodeLevels(w, nb, box_b, serial++, 0.25f, error)) return false;
    }
  }
  const Mesh root_mesh = dataset::test::boxMesh(shrunk(root_box, 0.9));
  if (!w.addLevel(root, dataset::MeshView::of(root_mesh), 1.0f, error)) return false;
  return w.finish(error);
}

std::vector<LevelKey> allLevels(const dataset::Hierarchy& h) {
  std::vector<LevelKey> keys;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    for (std::uint32_t l = 0; l < h.nodes[n].level_count; ++l) keys.push_back({n, l});
  }
  return keys;
}

std::vector<LevelKey> boxLevels(const dataset::Hierarchy& h) {
  std::vector<LevelKey> keys;
  for (std::uint32_t n = 1; n < h.nodes.size(); ++n) {
    if (h.nodes[n].level_count == 2) keys.push_back({n, 1});
  }
  return keys;
}

void corruptPayload(const std::string& dataset_dir, const dataset::Hierarchy& h, LevelKey key) {
  const dataset::LevelRecord& l = h.nodes[key.node].levels[key.level];
  const std::string path = dataset_dir + "/" + dataset::packFileName(l.pack);
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  const auto at = static_cast<std::streamoff>(l.offset + l.length / 2);
  char c = 0;
  f.seekg(at);
  f.read(&c, 1);
  c = static_cast<char>(c ^ 0x5a);
  f.seekp(at);
  f.write(&c, 1);
}

bool OpenDataset::create(int depth, std::string& error) {
  dir = scratch / "set.tess";
  return writeOctreeDataset(dir, depth, error) && reader.open(dir, error);
}

}  // namespace tessera::ooc::test
