// `tessera-build add` (appendToDataset): a dataset built in three sections
// (the second far outside the first, so the root grows; the third inside it,
// so leaves are merged) draws the same images as one built in one go, holds
// the same triangles, copies untouched nodes byte for byte, and a refused add
// leaves the dataset as it was. Through the tool on OBJ files, the root grows
// above and below on every axis, a kilometre and along a slab, each cell in
// its parent's; the cubes that guarantees are checked on random cells.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>

#include "builder/cell_cubes.h"
#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "builder/output_dir.h"
#include "builder/split_rules.h"
#include "common/camera.h"
#include "dataset/dataset_reader.h"
#include "dataset/octree_cells.h"
#include "image_io/image_io.h"
#include "input/plant_generator.h"
#include "render/platform.h"
#include "render/scene_renderer.h"
#include "tests/common/test_dir.h"
#include "tests/render/render_test_util.h"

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

// How many of `a`'s triangle centroids have no counterpart in `b` within
// `tol_m` on every axis (each of b's taken once).
std::size_t unmatchedCentroids(const Mesh& a, const Mesh& b, double tol_m) {
  const std::vector<glm::dvec3> ca = sortedCentroids(a), cb = sortedCentroids(b);
  // Sorted by x first; quantization can swap near neighbours, so match
  // each centroid against a window of the other list.
  std::vector<bool> used(cb.size(), false);
  std::size_t unmatched = 0, lo = 0;
  for (const glm::dvec3& p : ca) {
    while (lo < cb.size() && cb[lo].x < p.x - tol_m) ++lo;
    bool found = false;
    for (std::size_t j = lo; j < cb.size() && cb[j].x <= p.x + tol_m; ++j) {
      if (!used[j] && std::abs(cb[j].y - p.y) <= tol_m && std::abs(cb[j].z - p.z) <= tol_m) {
        used[j] = found = true;
        break;
      }
    }
    unmatched += found ? 0 : 1;
  }
  return unmatched;
}

// Draws `a` and `b` from each of `views` at 320x240 and expects the same
// images: both are quantized to their own leaf boxes, so a few edge pixels
// may move (allowed: 0.1% over 0.05, PSNR over 30 dB). False, with `why`,
// when there is no headless OpenGL 4.5 core context (nothing drawn).
bool expectSameImages(const Mesh& a, const Mesh& b, const std::vector<Camera>& views, const char* what,
                      std::string& why) {
  auto platform = makeHeadlessPlatform();
  if (!platform->init(1, 1, why)) {
    why = "no headless OpenGL 4.5 core context (" + why + ")";
    return false;
  }
  const int w = 320, h = 240;
  SceneRenderer ra, rb;
  std::string error;
  EXPECT_TRUE(ra.init(w, h, error) && rb.init(w, h, error)) << error;
  ra.setMesh(a);
  rb.setMesh(b);
  for (const Camera& camera : views) {
    ra.draw(camera, test::symmetricFrustum(camera, double(w) / h));
    rb.draw(camera, test::symmetricFrustum(camera, double(w) / h));
    const RgbImage ia = ra.readback(), ib = rb.readback();
    std::size_t drawn = 0;  // pixels unlike the top left one: the view shows something
    for (std::size_t p = 3; p < ia.pixels.size(); p += 3) {
      drawn += !std::equal(ia.pixels.begin() + p, ia.pixels.begin() + p + 3, ia.pixels.begin());
    }
    EXPECT_GT(drawn, ia.pixels.size() / 3 / 400) << what << ": a view of almost nothing";
    ImageDifference d;
    EXPECT_TRUE(compareImages(ia, ib, 0.05, d, error)) << error;
    std::printf("%s: %lld of %lld pixels differ by more than 0.05, PSNR %.1f dB\n", what, d.pixels_over, d.pixels_total,
                d.psnr_db);
    EXPECT_LE(d.pixels_over, d.pixels_total / 1000) << what << ": PSNR " << d.psnr_db << " dB";
    EXPECT_GT(d.psnr_db, 30.0) << what;
  }
  return true;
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
  // builds (16 bits of a leaf box, twice for re-encoded leaves; leaf boxes
  // here are under 60 m: 60 / 65535 x 3 corners is ~3 mm).
  const Mesh ma = finestMesh(one), mb = finestMesh(grown);
  ASSERT_EQ(ma.triangleCount(), mb.triangleCount());
  EXPECT_EQ(unmatchedCentroids(ma, mb, 0.02), 0u) << "triangles of the one-shot build without a counterpart";

  // The same images, from inside the first plant and from far above both
  // (measured: 6 of 76800 pixels differ inside the plant, 0 from above).
  const std::vector<Camera> views = {lookAt({-30, -40, 12}, {20, 10, 5}, {0, 0, 1}, 0.9),
                                     lookAt({350, -600, 500}, {350, 200, 0}, {0, 0, 1}, 0.9)};
  if (!expectSameImages(ma, mb, views, "one build vs three sections", error)) GTEST_SKIP() << error;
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

// ---- Mesh files through the tool: `tessera-build A.obj -o D` then
// `tessera-build add D B.obj`, against `tessera-build A.obj B.obj -o E`.
// The root of D grows towards B, each new root made from the one below it;
// a root grown by doubling in floating point and halved back down missed the
// old root by rounding, and cells.tsc (checked exactly) refused it.

// An ellipsoid of `radii` around `centre`, `rings` x `segments` quads of two
// triangles, its radius rippled by a few percent so that triangles differ.
Mesh ellipsoid(const glm::dvec3& centre, const glm::dvec3& radii, int rings, int segments) {
  Mesh m;
  const double pi = std::acos(-1.0);
  for (int i = 0; i <= rings; ++i) {
    const double theta = pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2.0 * pi * j / segments;
      const double ripple = 1.0 + 0.03 * std::sin(5.0 * theta) * std::cos(7.0 * phi);
      m.positions.push_back(
          centre + radii * ripple *
                       glm::dvec3(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)));
    }
  }
  const auto at = [&](int i, int j) { return static_cast<std::uint32_t>(i * segments + j % segments); };
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      if (i > 0) m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
      if (i + 1 < rings) m.indices.insert(m.indices.end(), {at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
    }
  }
  return m;
}

// `m` as an OBJ file of positions (9 significant digits) and faces.
void writeObj(const Mesh& m, const fs::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr) << path;
  for (const glm::dvec3& p : m.positions) std::fprintf(f, "v %.9g %.9g %.9g\n", p.x, p.y, p.z);
  for (std::size_t t = 0; t < m.triangleCount(); ++t) {
    std::fprintf(f, "f %u %u %u\n", m.indices[3 * t] + 1, m.indices[3 * t + 1] + 1, m.indices[3 * t + 2] + 1);
  }
  ASSERT_EQ(std::fclose(f), 0) << path;
}

// tessera-build `args`, its output (stdout and stderr) in `output`; its exit status.
int runTool(const std::string& args, const fs::path& log, std::string& output) {
  const int status =
      std::system((std::string(TESSERA_BUILD_TOOL) + " " + args + " > " + log.string() + " 2>&1").c_str());
  output = readFile(log);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A view of the sphere around `centre` of `radius` metres from its -y side, above.
Camera viewOf(const glm::dvec3& centre, double radius) {
  return lookAt(centre + radius * glm::dvec3(1.3, -2.6, 1.4), centre, {0, 0, 1}, 0.9);
}

// What an add case expects of the grown root: on each axis whether it grew
// below the old root (its min lower) or only above it (the same min), and
// at least how many steps it took.
struct Growth {
  glm::bvec3 below;
  int min_steps = 1;
};

// Builds `a` into D with `args`, adds `b` to D and builds `a` and `b` into E
// at once with `args`; D must have grown as `growth` says, have a valid
// cells.tsc, hold E's triangles and draw E's images from `views`.
void expectAddEqualsOneBuild(const fs::path& dir, const std::string& a, const std::string& b, const std::string& args,
                             const Growth& growth, const std::vector<Camera>& views) {
  const std::string grown = (dir / "grown.tess").string(), one = (dir / "one.tess").string();
  std::string out, error;
  ASSERT_EQ(runTool(a + " -o " + grown + " " + args, dir / "build.log", out), 0) << out;
  dataset::DatasetReader before;
  dataset::OctreeCells old_cells;
  ASSERT_TRUE(before.open(grown, error) && dataset::readOctreeCells(grown, before.hierarchy(), old_cells, error))
      << error;
  before.close();
  ASSERT_EQ(runTool("add " + grown + " " + b + " --threads 1", dir / "add.log", out), 0) << out;
  int steps = -1;
  const std::size_t at = out.find("root cell grown ");
  if (at != std::string::npos) steps = std::atoi(out.c_str() + at + 16);
  EXPECT_GE(steps, growth.min_steps) << out;
  std::printf("the root grew %d times\n", steps);
  ASSERT_EQ(runTool(a + " " + b + " -o " + one + " " + args, dir / "one.log", out), 0) << out;

  dataset::DatasetReader d, e;
  ASSERT_TRUE(d.open(grown, error)) << error;
  ASSERT_TRUE(e.open(one, error)) << error;
  dataset::OctreeCells cells;
  ASSERT_TRUE(dataset::readOctreeCells(grown, d.hierarchy(), cells, error)) << error;  // each cell in its parent's
  const dataset::OctreeCell &root = cells.cells[0], &old_root = old_cells.cells[0];
  for (int axis = 0; axis < 3; ++axis) {
    if (growth.below[axis]) {
      EXPECT_LT(root.min[axis], old_root.min[axis]) << "axis " << axis << ": the root grew below the old one";
    } else {
      EXPECT_EQ(root.min[axis], old_root.min[axis]) << "axis " << axis << ": the root grew above the old one only";
    }
  }
  EXPECT_EQ(root.size_m, std::ldexp(old_root.size_m, steps)) << "each step doubles the root exactly";
  EXPECT_EQ(d.hierarchy().total_triangles, e.hierarchy().total_triangles);

  // The same triangles: leaf boxes here are under 3 m, 3 / 65535 x 3 corners is 0.14 mm.
  const Mesh md = finestMesh(grown), me = finestMesh(one);
  ASSERT_EQ(md.triangleCount(), me.triangleCount());
  EXPECT_EQ(unmatchedCentroids(me, md, 1e-3), 0u) << "triangles of the one-shot build without a counterpart";
  if (!expectSameImages(me, md, views, "one build vs build + add", error)) GTEST_SKIP() << error;
}

class AppendMeshFiles : public ::testing::Test {
 protected:
  // The first section: an ellipsoid off the origin, its box not a cube and
  // none of its extents a power of two.
  void SetUp() override { a_ = write("a.obj", a_mesh_); }
  std::string write(const std::string& name, const Mesh& m) {
    const fs::path path = dir_.path / name;
    writeObj(m, path);
    return path.string();
  }
  // The second section, an ellipsoid at `centre`, added to the first.
  void expectAdd(const glm::dvec3& centre, const glm::dvec3& radii, const Growth& growth) {
    const std::string b = write("b.obj", ellipsoid(centre, radii, 20, 40));
    const double r = std::max({radii.x, radii.y, radii.z});
    // Views of each section, and of both where they are near enough to see.
    std::vector<Camera> views = {viewOf(centre_a_, 0.45), viewOf(centre, r)};
    const double apart_m = glm::length(centre - centre_a_);
    if (apart_m < 10.0) views.push_back(viewOf(0.5 * (centre_a_ + centre), 0.5 * apart_m + r));
    expectAddEqualsOneBuild(dir_.path, a_, b, "--max-triangles-per-leaf 256 --no-visibility --threads 1", growth,
                            views);
  }
  const glm::dvec3 centre_a_{0.137, -0.094, 0.061};
  const Mesh a_mesh_ = ellipsoid(centre_a_, {0.43, 0.31, 0.27}, 24, 48);
  TempDir dir_;
  std::string a_;
};

TEST_F(AppendMeshFiles, RootGrowsAboveOnEveryAxis) {
  expectAdd({3.7, 2.9, 1.3}, {0.29, 0.37, 0.21}, {{false, false, false}});
}

TEST_F(AppendMeshFiles, RootGrowsBelowOnEveryAxis) {
  expectAdd({-1.53, -2.17, -0.91}, {0.33, 0.23, 0.41}, {{true, true, true}});
}

TEST_F(AppendMeshFiles, RootGrowsAboveAndBelow) {
  expectAdd({2.3, -0.5, 3.1}, {0.31, 0.27, 0.19}, {{false, true, false}});
}

TEST_F(AppendMeshFiles, RootGrowsBelowAndAbove) {
  expectAdd({-0.83, 1.41, -1.13}, {0.21, 0.34, 0.26}, {{true, false, true}});
}

TEST_F(AppendMeshFiles, RootGrowsToASourceAKilometreAway) {
  // 1000 m in x, 700 m in -y, 300 m in z: eleven doublings of a 0.86 m root at least.
  expectAdd({1000.3, -700.7, 300.9}, {0.37, 0.29, 0.33}, {{false, true, false}, 11});
}

TEST_F(AppendMeshFiles, RootGrowsToAFlatLongSource) {
  // A slab 4.6 m long, 0.26 m wide and 8 cm thin, on the -x side, below.
  expectAdd({-3.1, 0.7, -0.45}, {2.3, 0.13, 0.041}, {{true, false, true}});
}

TEST_F(AppendMeshFiles, AOneShotBuildKeepsEveryCellInItsParent) {
  // Not an add: two ellipsoids 5 m apart in one build. Octants taken from
  // the root by midpoints can round out of their parent's cube (one of these
  // did, by a step of the last bit); the cube written is fitted back in.
  const Mesh b_mesh = ellipsoid({3.7, 2.9, 1.3}, {0.37, 0.29, 0.33}, 20, 40);
  const std::string b = write("b.obj", b_mesh);
  const std::string one = (dir_.path / "one.tess").string();
  std::string out, error;
  ASSERT_EQ(runTool(a_ + " " + b + " -o " + one + " --max-triangles-per-leaf 256 --no-visibility --threads 1",
                    dir_.path / "one.log", out),
            0)
      << out;
  dataset::DatasetReader reader;
  dataset::OctreeCells cells;
  ASSERT_TRUE(reader.open(one, error)) << error;
  EXPECT_TRUE(dataset::readOctreeCells(one, reader.hierarchy(), cells, error)) << error;
  EXPECT_EQ(reader.hierarchy().total_triangles, a_mesh_.triangleCount() + b_mesh.triangleCount());
}

// The models of ../shared: the add that showed the bug (the bunny, then spot
// beside it, the root growing four times).
TEST(AppendSharedModels, BunnyThenSpotEqualsBothAtOnce) {
  const fs::path models = TESSERA_MODELS_DIR;
  const fs::path bunny = models / "stanford-bunny.obj", spot = models / "spot.obj";
  if (!fs::exists(bunny) || !fs::exists(spot)) {
    GTEST_SKIP() << "no " << bunny << " or " << spot << " (../shared/data/models is absent): shared-model add skipped";
  }
  TempDir dir;
  expectAddEqualsOneBuild(dir.path, bunny.string(), spot.string(), "--max-triangles-per-leaf 4096 --threads 1",
                          {{true, true, true}, 4}, {viewOf({-0.02, 0.11, 0.0}, 0.1), viewOf({0.0, 0.11, 0.19}, 1.0)});
}

// ---- The cubes themselves, on random cells from millimetres to
// kilometres, checked by cells.tsc's own decoder.

// Whether cells.tsc holding `parent` and `child` (its only child) decodes.
bool decodesAsParentAndChild(const dataset::OctreeCell& parent, const dataset::OctreeCell& child, std::string& error) {
  dataset::Hierarchy h;
  h.nodes.resize(2);
  h.nodes[1].parent = 0;
  dataset::OctreeCells cells;
  cells.cells = {parent, child};
  const std::vector<std::uint8_t> bytes = dataset::encodeOctreeCells(cells);
  dataset::OctreeCells out;
  return dataset::decodeOctreeCells(bytes.data(), bytes.size(), "cells.tsc", h, out, error);
}

// A cube 1 mm to 10 km wide (log-uniform), its min up to 0.03 to 100 times
// that from the origin on each axis, every coordinate with random low bits.
dataset::OctreeCell randomCell(std::mt19937_64& rng, int depth) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  dataset::OctreeCell c;
  c.size_m = std::pow(10.0, 0.5 + 3.5 * u(rng)) * (1.0 + 0.5 * u(rng));
  const double reach_m = c.size_m * std::pow(10.0, 0.25 + 1.75 * u(rng));
  for (int a = 0; a < 3; ++a) c.min[a] = reach_m * u(rng);
  c.cell_depth = static_cast<std::uint8_t>(depth);
  return c;
}

TEST(AppendCellCubes, AGrownCellHoldsTheOneBelowOnEveryRandomCell) {
  std::mt19937_64 rng(7);
  int nearest_fails = 0;
  for (int i = 0; i < 20000; ++i) {
    const dataset::OctreeCell inner = randomCell(rng, 1);
    const int octant = i % 8;
    dataset::OctreeCell outer = grownCell(inner, octant);
    ASSERT_EQ(outer.size_m, 2.0 * inner.size_m);
    std::string error;
    ASSERT_TRUE(decodesAsParentAndChild(outer, inner, error)) << error << " (octant " << octant << ")";
    for (int a = 0; a < 3; ++a) {
      if (!((octant >> a) & 1)) {
        ASSERT_EQ(outer.min[a], inner.min[a]);
      }
      outer.min[a] = ((octant >> a) & 1) ? inner.min[a] - inner.size_m : inner.min[a];  // rounded to nearest
    }
    nearest_fails += !decodesAsParentAndChild(outer, inner, error);
  }
  // The cells are ones where rounding matters: the nearest min loses the inner cell.
  std::printf("rounded to nearest, %d of 20000 grown cells miss the one below\n", nearest_fails);
  EXPECT_GT(nearest_fails, 100);
}

TEST(AppendCellCubes, AFittedCellLiesInItsParentAndOnlyMovesWhereItStuckOut) {
  std::mt19937_64 rng(11);
  int moved = 0;
  for (int i = 0; i < 20000; ++i) {
    const dataset::OctreeCell parent = randomCell(rng, 3);
    // An octant a few levels down, taken from the parent's region by midpoints as a build does.
    Box3 region = parent.region();
    const int levels = 1 + i % 4;
    for (int l = 0; l < levels; ++l) region = octantRegion(region, static_cast<int>((i >> (2 * l)) % 8));
    const dataset::OctreeCell child = cellOf(region, 3 + levels);
    const dataset::OctreeCell fitted = fittedCell(child, parent);
    std::string error;
    ASSERT_TRUE(decodesAsParentAndChild(parent, fitted, error)) << error;
    EXPECT_EQ(fitted.size_m, child.size_m);
    EXPECT_EQ(fitted.cell_depth, child.cell_depth);
    if (decodesAsParentAndChild(parent, child, error)) {
      ASSERT_EQ(fitted.min, child.min) << "a cell inside its parent is kept as it is";
    } else {
      ++moved;
      for (int a = 0; a < 3; ++a) {
        EXPECT_LE(fitted.min[a], child.min[a]);
        // By rounding only: a few steps of the last bit of its coordinates.
        const double scale_m = std::abs(child.min[a]) + parent.size_m;
        EXPECT_LE(child.min[a] - fitted.min[a], 16.0 * scale_m * std::numeric_limits<double>::epsilon());
      }
    }
  }
  std::printf("%d of 20000 octant cells stuck out of their parent and were moved\n", moved);
  EXPECT_GT(moved, 100);
}

}  // namespace
}  // namespace tessera::builder
