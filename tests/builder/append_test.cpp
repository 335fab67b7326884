// `tessera-build add` (appendToDataset): a dataset built in three sections
// (the second far outside the first, so the root grows; the third inside it,
// so leaves are merged) draws the same images as one built in one go, holds
// the same triangles, copies untouched nodes byte for byte, and a refused add
// leaves the dataset as it was.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "common/camera.h"
#include "dataset/dataset_reader.h"
#include "dataset/octree_cells.h"
#include "image_io/image_io.h"
#include "input/plant_generator.h"
#include "render/platform.h"
#include "render/scene_renderer.h"
#include "tests/common/test_dir.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
struct TempDir : test::TestDir {
  TempDir() : test::TestDir("tessera_append_test") {}
};

Mesh plant(std::uint64_t triangles, std::uint32_t seed, const glm::dvec3& offset) {
  PlantOptions po;
  po.target_triangles = triangles;
  po.seed = seed;
  Mesh m = generatePlant(po);
  for (glm::dvec3& p : m.positions) p += offset;
  return m;
}

void appendMesh(Mesh& to, const Mesh& from) {
  const auto base = static_cast<std::uint32_t>(to.positions.size());
  to.positions.insert(to.positions.end(), from.positions.begin(), from.positions.end());
  to.normals.insert(to.normals.end(), from.normals.begin(), from.normals.end());
  to.colors.insert(to.colors.end(), from.colors.begin(), from.colors.end());
  for (std::uint32_t i : from.indices) to.indices.push_back(base + i);
}

BuildOptions options(const fs::path& out) {
  BuildOptions o;
  o.output_dir = out.string();
  o.max_triangles_per_leaf = 2000;
  o.batch_triangles = 1500;
  o.memory_bytes = 512u << 20;
  return o;
}

// Every leaf's finest level as one world-space mesh.
Mesh finestMesh(const std::string& dir) {
  dataset::DatasetReader reader;
  std::string error;
  EXPECT_TRUE(reader.open(dir, error)) << error;
  Mesh out;
  const dataset::Hierarchy& h = reader.hierarchy();
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    const dataset::NodeRecord& r = h.nodes[n];
    if (r.child_count != 0) continue;
    dataset::NodeGeometry g;
    EXPECT_TRUE(reader.loadLevel(n, 0, g, error)) << error;
    Mesh m;
    for (const glm::vec3& p : g.positions) m.positions.push_back(r.origin + glm::dvec3(p));
    for (std::uint32_t packed : g.normals) m.normals.push_back(dataset::unpackNormal2101010(packed));
    m.colors = g.colors;
    m.indices = g.indices;
    appendMesh(out, m);
  }
  return out;
}

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Triangle centroids, sorted, to compare two datasets' finest levels.
std::vector<glm::dvec3> sortedCentroids(const Mesh& m) {
  std::vector<glm::dvec3> c;
  for (std::size_t t = 0; t < m.triangleCount(); ++t) {
    c.push_back(
        (m.positions[m.indices[3 * t]] + m.positions[m.indices[3 * t + 1]] + m.positions[m.indices[3 * t + 2]]) / 3.0);
  }
  std::sort(c.begin(), c.end(), [](const glm::dvec3& a, const glm::dvec3& b) {
    return a.x != b.x ? a.x < b.x : a.y != b.y ? a.y < b.y : a.z < b.z;
  });
  return c;
}

Frustum symmetricFrustum(const Camera& camera, double aspect) {
  Frustum f;
  f.near_m = camera.near_m;
  f.far_m = camera.far_m;
  f.top = camera.near_m * std::tan(camera.fov_y_rad * 0.5);
  f.bottom = -f.top;
  f.right = f.top * aspect;
  f.left = -f.right;
  return f;
}

class Append : public ::testing::Test {
 protected:
  // The three sections: a plant, a second plant 700 m away in x and 400 m in
  // y (outside the first root cell: the root grows), a third overlapping the
  // first, raised 0.5 m so the two ground planes do not z-fight.
  void SetUp() override {
    sections_ = {plant(12000, 3, {0, 0, 0}), plant(6000, 4, {700, 400, 0}), plant(6000, 5, {15, 10, 0.5})};
    for (const Mesh& m : sections_) appendMesh(whole_, m);
  }
  std::vector<Mesh> sections_;
  Mesh whole_;
};

TEST_F(Append, ThreeSectionsEqualOneBuildInTrianglesAndImages) {
  TempDir dir;
  const std::string one = (dir.path / "one.tess").string(), grown = (dir.path / "grown.tess").string();
  std::string error;
  BuildSummary s;
  {
    MeshTriangleSource source(whole_, "whole");
    ASSERT_TRUE(buildDataset(source, options(one), s, error)) << error;
  }
  {
    MeshTriangleSource source(sections_[0], "section 1");
    ASSERT_TRUE(buildDataset(source, options(grown), s, error)) << error;
  }
  {
    MeshTriangleSource source(sections_[1], "section 2");
    ASSERT_TRUE(appendToDataset(grown, source, options(grown), s, error)) << error;
    EXPECT_TRUE(s.appended);
    EXPECT_GE(s.root_growth, 1);
    EXPECT_EQ(s.triangles_existing, sections_[0].triangleCount());
    EXPECT_GT(s.nodes_copied, 0u) << "the first section lies in one octant of the grown root, untouched";
    EXPECT_EQ(s.leaves_merged, 0u);
  }
  {
    MeshTriangleSource source(sections_[2], "section 3");
    ASSERT_TRUE(appendToDataset(grown, source, options(grown), s, error)) << error;
    EXPECT_EQ(s.root_growth, 0);
    EXPECT_GT(s.leaves_merged, 0u);
    EXPECT_GT(s.nodes_copied, 0u) << "the second section's nodes are not touched by the third";
  }
  dataset::DatasetReader a, b;
  ASSERT_TRUE(a.open(one, error)) << error;  // validates boxes, monotonic errors, checksums of ranges
  ASSERT_TRUE(b.open(grown, error)) << error;
  EXPECT_EQ(a.hierarchy().total_triangles, whole_.triangleCount());
  EXPECT_EQ(b.hierarchy().total_triangles, whole_.triangleCount());
  for (const dataset::NodeRecord& r : b.hierarchy().nodes) {  // the inner nodes add rebuilt bound their children
    if (r.parent == dataset::kNoParent || r.level_count == 0) continue;
    const dataset::NodeRecord& p = b.hierarchy().nodes[r.parent];
    if (p.level_count > 0) {
      EXPECT_LE(r.levels[r.level_count - 1].error_m, p.levels[p.level_count - 1].error_m);
    }
  }
  dataset::OctreeCells cells;
  EXPECT_TRUE(dataset::readOctreeCells(grown, b.hierarchy(), cells, error)) << error;

  // The same triangles: centroids agree within the quantization of both
  // builds (16 bits of a leaf box, twice for re-encoded leaves).
  const Mesh ma = finestMesh(one), mb = finestMesh(grown);
  const std::vector<glm::dvec3> ca = sortedCentroids(ma), cb = sortedCentroids(mb);
  ASSERT_EQ(ca.size(), cb.size());
  std::vector<glm::dvec3> unmatched;
  {
    // Sorted by x first; quantization can swap near neighbours, so match
    // each centroid against a window of the other list.
    std::vector<bool> used(cb.size(), false);
    const double tol = 0.02;  // m; leaf boxes here are under 60 m: 60 / 65535 x 3 corners is ~3 mm
    std::size_t lo = 0;
    for (const glm::dvec3& p : ca) {
      while (lo < cb.size() && cb[lo].x < p.x - tol) ++lo;
      bool found = false;
      for (std::size_t j = lo; j < cb.size() && cb[j].x <= p.x + tol; ++j) {
        if (!used[j] && std::abs(cb[j].y - p.y) <= tol && std::abs(cb[j].z - p.z) <= tol) {
          used[j] = found = true;
          break;
        }
      }
      if (!found) unmatched.push_back(p);
    }
  }
  EXPECT_TRUE(unmatched.empty()) << unmatched.size() << " triangles of the one-shot build have no counterpart";

  // The same images, from inside the first plant and from far above both.
  auto platform = makeHeadlessPlatform();
  if (!platform->init(1, 1, error)) GTEST_SKIP() << "no headless OpenGL 4.5 core context (" << error << ")";
  const int w = 320, h = 240;
  SceneRenderer ra, rb;
  ASSERT_TRUE(ra.init(w, h, error)) << error;
  ASSERT_TRUE(rb.init(w, h, error)) << error;
  ra.setMesh(ma);
  rb.setMesh(mb);
  const Camera views[] = {lookAt({-30, -40, 12}, {20, 10, 5}, {0, 0, 1}, 0.9),
                          lookAt({350, -600, 500}, {350, 200, 0}, {0, 0, 1}, 0.9)};
  for (const Camera& camera : views) {
    ra.draw(camera, symmetricFrustum(camera, double(w) / h));
    rb.draw(camera, symmetricFrustum(camera, double(w) / h));
    const RgbImage ia = ra.readback(), ib = rb.readback();
    ImageDifference d;
    ASSERT_TRUE(compareImages(ia, ib, 0.05, d, error)) << error;
    std::printf("one build vs three sections: %lld of %lld pixels differ by more than 0.05, PSNR %.1f dB\n",
                d.pixels_over, d.pixels_total, d.psnr_db);
    // Both are quantized to their own leaf boxes: a few edge pixels may move
    // (measured: 6 of 76800 inside the plant, 0 from above; allowed 0.1%).
    EXPECT_LE(d.pixels_over, d.pixels_total / 1000) << "PSNR " << d.psnr_db << " dB";
    EXPECT_GT(d.psnr_db, 30.0);
  }
}

TEST_F(Append, UntouchedNodesKeepTheirPayloadBytes) {
  TempDir dir;
  const std::string grown = (dir.path / "d.tess").string();
  std::string error;
  BuildSummary s;
  {
    MeshTriangleSource source(sections_[0], "section 1");
    ASSERT_TRUE(buildDataset(source, options(grown), s, error)) << error;
  }
  const std::string pack_before = readFile(fs::path(grown) / "packs" / "pack_0000.tsp");
  dataset::DatasetReader before;
  ASSERT_TRUE(before.open(grown, error)) << error;
  std::vector<std::vector<std::uint8_t>> leaf_bytes;
  for (std::uint32_t n = 0; n < before.hierarchy().nodes.size(); ++n) {
    if (before.hierarchy().nodes[n].child_count != 0) continue;
    leaf_bytes.emplace_back();
    ASSERT_TRUE(before.readLevel(n, 0, leaf_bytes.back(), error)) << error;
  }
  before.close();
  {
    MeshTriangleSource source(sections_[1], "section 2");
    ASSERT_TRUE(appendToDataset(grown, source, options(grown), s, error)) << error;
  }
  dataset::DatasetReader after;
  ASSERT_TRUE(after.open(grown, error)) << error;
  std::size_t found = 0;
  for (std::uint32_t n = 0; n < after.hierarchy().nodes.size(); ++n) {
    if (after.hierarchy().nodes[n].child_count != 0) continue;
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(after.readLevel(n, 0, bytes, error)) << error;
    found += std::count(leaf_bytes.begin(), leaf_bytes.end(), bytes) > 0;
  }
  EXPECT_EQ(found, leaf_bytes.size()) << "every leaf of the first section is copied as it was";
}

TEST_F(Append, ARefusedAddLeavesTheDatasetAsItWas) {
  TempDir dir;
  const std::string grown = (dir.path / "d.tess").string();
  std::string error;
  BuildSummary s;
  {
    MeshTriangleSource source(sections_[0], "section 1");
    ASSERT_TRUE(buildDataset(source, options(grown), s, error)) << error;
  }
  const std::string hierarchy = readFile(fs::path(grown) / "hierarchy.tsh");
  Mesh bare = sections_[1];
  bare.normals.clear();
  bare.colors.clear();
  {
    MeshTriangleSource source(bare, "bare section");
    EXPECT_FALSE(appendToDataset(grown, source, options(grown), s, error));
    EXPECT_NE(error.find("no normals"), std::string::npos) << error;
  }
  EXPECT_EQ(readFile(fs::path(grown) / "hierarchy.tsh"), hierarchy);

  fs::remove(fs::path(grown) / dataset::kCellsFileName);
  {
    MeshTriangleSource source(sections_[1], "section 2");
    EXPECT_FALSE(appendToDataset(grown, source, options(grown), s, error));
    EXPECT_NE(error.find("cells.tsc"), std::string::npos) << error;
  }
  EXPECT_EQ(readFile(fs::path(grown) / "hierarchy.tsh"), hierarchy);
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path)) ++entries;
  EXPECT_EQ(entries, 1u) << "no temporary or spill directory is left beside the dataset";
}

}  // namespace
}  // namespace tessera::builder
