// Writer -> reader round trips: a small hand-made dataset and the plant split
// into a root and 8 octant children. Decoded positions stay within the
// quantization bound, triangles and attributes survive, output is
// deterministic, and publishing is atomic.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <unistd.h>
#include <glm/geometric.hpp>

#include "input/plant_generator.h"
#include "tests/dataset/dataset_test_util.h"

namespace tessera::dataset {
namespace {
namespace fs = std::filesystem;
using test::ScratchDir;

const test::SplitScene& plantScene() {
  static const test::SplitScene scene = [] {
    PlantOptions po;
    po.target_triangles = 50'000;
    return test::splitByOctant(generatePlant(po), 5'000);
  }();
  return scene;
}

// Per-axis bound: half a quantization step, plus float rounding of the
// origin-relative value.
glm::dvec3 quantizationBound(const Box3& box, const glm::dvec3& origin) {
  const glm::dvec3 e = box.max - box.min;
  const double far =
      std::max({std::abs(box.min.x - origin.x), std::abs(box.max.x - origin.x), std::abs(box.min.y - origin.y),
                std::abs(box.max.y - origin.y), std::abs(box.min.z - origin.z), std::abs(box.max.z - origin.z)});
  return e / 65535.0 / 2.0 + glm::dvec3(far * 1.2e-7 + 1e-12);
}

using QuantizedTriangle = std::array<std::uint16_t, 9>;

std::vector<glm::dvec3> worldPositions(const NodeGeometry& g, const glm::dvec3& origin) {
  std::vector<glm::dvec3> w(g.positions.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = glm::dvec3(g.positions[i]) + origin;
  return w;
}

// Each triangle's corner normals, keyed by its quantized corners rotated
// (winding kept) so that the smallest comes first, sorted by that key: the same
// list for any vertex or triangle order. `normal(v)` is vertex v's normal.
template <typename NormalOf>
std::vector<std::pair<QuantizedTriangle, std::array<glm::vec3, 3>>> cornerNormals(
    const std::vector<glm::dvec3>& world, const std::vector<std::uint32_t>& indices, const Box3& box,
    NormalOf&& normal) {
  std::vector<std::pair<QuantizedTriangle, std::array<glm::vec3, 3>>> out;
  for (std::size_t t = 0; t + 2 < indices.size(); t += 3) {
    std::array<std::array<std::uint16_t, 3>, 3> c;
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) c[k][a] = quantizeCoordinate(world[indices[t + k]][a], box.min[a], box.max[a]);
    }
    const int first = static_cast<int>(std::min_element(c.begin(), c.end()) - c.begin());
    QuantizedTriangle q;
    std::array<glm::vec3, 3> n;
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) q[3 * k + a] = c[(first + k) % 3][a];
      n[k] = normal(indices[t + (first + k) % 3]);
    }
    out.push_back({q, n});
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return out;
}

// Triangles as quantized corner coordinates, each rotated (winding kept) so
// the smallest corner comes first, sorted: equal for any vertex or triangle
// order. The keys of cornerNormals.
std::vector<QuantizedTriangle> canonicalTriangles(const std::vector<glm::dvec3>& world,
                                                  const std::vector<std::uint32_t>& indices, const Box3& box) {
  std::vector<QuantizedTriangle> out;
  for (const auto& [key, normals] : cornerNormals(world, indices, box, [](std::uint32_t) { return glm::vec3(0.0f); })) {
    out.push_back(key);
  }
  return out;
}

// Decoded level `g` of a node (`origin`, `box`) against the mesh it was
// written from: one normal per vertex, and at every corner of every
// triangle the decoded normal within `max_deg` of the source's (a dot
// product, so a normal on another axis or flipped fails). Returns the
// number of corners compared.
std::size_t expectNormalsOfTheirCorners(const NodeGeometry& g, const glm::dvec3& origin, const Box3& box,
                                        const Mesh& source, double max_deg, const std::string& what) {
  EXPECT_EQ(g.normals.size(), g.vertexCount()) << what << ": the decoded level has a normal per vertex";
  if (g.normals.size() != g.vertexCount()) return 0;
  const auto decoded = cornerNormals(worldPositions(g, origin), g.indices, box, [&](std::uint32_t v) {
    return glm::normalize(unpackNormal2101010(g.normals[v]));
  });
  const auto expected = cornerNormals(source.positions, source.indices, box,
                                      [&](std::uint32_t v) { return glm::normalize(source.normals[v]); });
  EXPECT_EQ(decoded.size(), expected.size()) << what;
  if (decoded.size() != expected.size()) return 0;
  const double min_dot = std::cos(max_deg * 3.14159265358979 / 180.0);
  std::size_t corners = 0, off = 0;
  double worst = 1.0;
  for (std::size_t t = 0; t < decoded.size(); ++t) {
    EXPECT_EQ(decoded[t].first, expected[t].first) << what << ": triangle " << t;
    for (int k = 0; k < 3; ++k, ++corners) {
      const double dot = glm::dot(decoded[t].second[k], expected[t].second[k]);
      worst = std::min(worst, dot);
      off += dot < min_dot;
    }
  }
  EXPECT_EQ(off, 0u) << what << ": corners whose normal is more than " << max_deg
                     << " degrees from the source's; worst dot " << worst;
  return corners;
}

TEST(DatasetRoundTrip, SmallHandMadeDataset) {
  ScratchDir scratch;
  const std::string dir = scratch / "small.tess";
  WriterOptions options;
  options.has_colors = true;
  std::string error;
  ASSERT_TRUE(test::writeSmallDataset(dir, options, error)) << error;
  EXPECT_TRUE(fs::exists(dir + "/dataset.json"));
  EXPECT_TRUE(fs::exists(dir + "/packs/pack_0000.tsp"));

  DatasetReader reader;
  ASSERT_TRUE(reader.open(dir, error)) << error;
  const Hierarchy& h = reader.hierarchy();
  ASSERT_EQ(h.nodes.size(), 3u);
  EXPECT_TRUE(h.hasNormals());
  EXPECT_TRUE(h.hasColors());
  EXPECT_EQ(h.total_triangles, 24u);
  EXPECT_EQ(h.nodes[0].first_child, 1u);
  EXPECT_EQ(h.nodes[0].child_count, 2);
  EXPECT_EQ(h.nodes[1].depth, 1);
  EXPECT_EQ(h.nodes[1].visibility[3], 30);
  EXPECT_EQ(h.nodes[2].cone_cos, 0.5f);
  EXPECT_EQ(h.nodes[1].level_count, 2);
  EXPECT_EQ(h.nodes[2].levels[1].error_m, 0.02f);
  EXPECT_EQ(h.nodes[1].origin, glm::dvec3(1, 2, 2));

  NodeGeometry g;
  ASSERT_TRUE(reader.loadLevel(2, 0, g, error)) << error;
  EXPECT_EQ(g.triangleCount(), 12u);
  EXPECT_EQ(g.vertexCount(), 24u);
  ASSERT_EQ(g.colors.size(), 24u);
  EXPECT_EQ(g.colors[0].r, 10);
  EXPECT_EQ(g.colors[0].b, 30);
  const Mesh expected = test::boxMesh(Box3{{2.5, 1, 1}, {3.5, 3, 3}});
  EXPECT_EQ(canonicalTriangles(worldPositions(g, h.nodes[2].origin), g.indices, h.nodes[2].box),
            canonicalTriangles(expected.positions, expected.indices, h.nodes[2].box));
  // The box's face normals, corner by corner: 8-bit octahedral, then 10-bit
  // GL packing, is exact for the axes to well under a degree.
  EXPECT_EQ(expectNormalsOfTheirCorners(g, h.nodes[2].origin, h.nodes[2].box, expected, 1.0, "node 2"), 36u);
}

TEST(DatasetRoundTrip, PlantInPreservedOrderStaysWithinTheQuantizationBound) {
  const test::SplitScene& scene = plantScene();
  ScratchDir scratch;
  const std::string dir = scratch / "plant.tess";
  WriterOptions options;
  options.has_colors = true;
  options.optimize_order = false;  // vertex i decodes to vertex i
  std::string error;
  ASSERT_TRUE(test::writeSplitScene(dir, scene, options, error)) << error;
  DatasetReader reader;
  ASSERT_TRUE(reader.open(dir, error)) << error;
  const Hierarchy& h = reader.hierarchy();
  ASSERT_EQ(h.nodes.size(), 1 + scene.children.size());
  EXPECT_EQ(h.total_triangles, scene.whole.triangleCount());
  for (std::size_t c = 0; c < scene.children.size(); ++c) {
    const Mesh& in = scene.children[c];
    const NodeRecord& n = h.nodes[1 + c];
    NodeGeometry g;
    ASSERT_TRUE(reader.loadLevel(static_cast<std::uint32_t>(1 + c), 0, g, error)) << error;
    ASSERT_EQ(g.vertexCount(), in.vertexCount());
    ASSERT_EQ(g.normals.size(), in.vertexCount()) << "child " << c;
    ASSERT_EQ(g.colors.size(), in.vertexCount()) << "child " << c;
    // Same triangles in the same order; the index codec may rotate a
    // triangle's corners, keeping its winding.
    ASSERT_EQ(g.indices.size(), in.indices.size());
    for (std::size_t t = 0; t < in.indices.size(); t += 3) {
      const std::uint32_t* a = &g.indices[t];
      const std::uint32_t* b = &in.indices[t];
      const bool same = (a[0] == b[0] && a[1] == b[1] && a[2] == b[2]) ||
                        (a[0] == b[1] && a[1] == b[2] && a[2] == b[0]) ||
                        (a[0] == b[2] && a[1] == b[0] && a[2] == b[1]);
      ASSERT_TRUE(same) << "child " << c << " triangle " << t / 3;
    }
    const glm::dvec3 bound = quantizationBound(n.box, n.origin);
    double worst_dot = 1.0;
    for (std::size_t i = 0; i < in.vertexCount(); ++i) {
      const glm::dvec3 d = glm::abs(glm::dvec3(g.positions[i]) + n.origin - in.positions[i]);
      ASSERT_LE(d.x, bound.x) << "child " << c << " vertex " << i;
      ASSERT_LE(d.y, bound.y) << "child " << c << " vertex " << i;
      ASSERT_LE(d.z, bound.z) << "child " << c << " vertex " << i;
      ASSERT_EQ(g.colors[i].r, in.colors[i].r);
      ASSERT_EQ(g.colors[i].a, in.colors[i].a);
      worst_dot = std::min<double>(worst_dot, glm::dot(glm::normalize(unpackNormal2101010(g.normals[i])),
                                                       glm::normalize(in.normals[i])));
    }
    // 8-bit octahedral normals, then 10-bit GL packing: under 2 degrees.
    EXPECT_GT(worst_dot, std::cos(2.0 * 3.14159265 / 180.0)) << "child " << c;
  }
}

TEST(DatasetRoundTrip, PlantOptimizedKeepsEveryTriangle) {
  const test::SplitScene& scene = plantScene();
  for (bool compress : {false, true}) {
    ScratchDir scratch;
    const std::string dir = scratch / "plant.tess";
    WriterOptions options;
    options.compress = compress;
    options.normal_bits = compress ? 16 : 8;
    std::string error;
    ASSERT_TRUE(test::writeSplitScene(dir, scene, options, error)) << error;
    DatasetReader reader;
    ASSERT_TRUE(reader.open(dir, error)) << error;
    const Hierarchy& h = reader.hierarchy();
    EXPECT_FALSE(h.hasColors());
    NodeGeometry g;
    ASSERT_TRUE(reader.loadLevel(0, 0, g, error)) << error;
    EXPECT_EQ(g.triangleCount(), scene.coarse.triangleCount());
    EXPECT_GT(h.nodes[0].levels[0].error_m, 0.0f);
    for (std::size_t c = 0; c < scene.children.size(); ++c) {
      const NodeRecord& n = h.nodes[1 + c];
      ASSERT_TRUE(reader.loadLevel(static_cast<std::uint32_t>(1 + c), 0, g, error)) << error;
      EXPECT_TRUE(g.colors.empty());
      EXPECT_EQ(canonicalTriangles(worldPositions(g, n.origin), g.indices, n.box),
                canonicalTriangles(scene.children[c].positions, scene.children[c].indices, n.box))
          << "child " << c << (compress ? " compressed" : "");
      // Reordered vertices keep their normals: 8-bit octahedral under 2
      // degrees, 16-bit under 0.5 (then 10-bit GL packing, about 0.2).
      expectNormalsOfTheirCorners(g, n.origin, n.box, scene.children[c], compress ? 0.5 : 2.0,
                                  "child " + std::to_string(c) + (compress ? " compressed" : ""));
    }
  }
}

TEST(DatasetRoundTrip, SameCallsGiveByteIdenticalFiles) {
  const test::SplitScene& scene = plantScene();
  ScratchDir scratch;
  WriterOptions options;
  options.has_colors = true;
  options.pack_limit_bytes = 64 * 1024;  // several packs
  options.build_options = {{"input", "plant"}, {"triangles", 50000}};
  std::string error;
  ASSERT_TRUE(test::writeSplitScene(scratch / "a.tess", scene, options, error)) << error;
  ASSERT_TRUE(test::writeSplitScene(scratch / "b.tess", scene, options, error)) << error;
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(scratch / "a.tess")) {
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), scratch / "a.tess").string());
  }
  std::sort(files.begin(), files.end());
  EXPECT_GE(files.size(), 4u);  // hierarchy, manifest, >= 2 packs
  for (const std::string& f : files) {
    EXPECT_EQ(test::readFile(scratch / ("a.tess/" + f)), test::readFile(scratch / ("b.tess/" + f))) << f;
  }
  DatasetReader reader;
  ASSERT_TRUE(reader.open(scratch / "b.tess", error)) << error;
  EXPECT_GE(reader.hierarchy().pack_bytes.size(), 2u);
}

TEST(DatasetWriterAtomicity, DestroyedBeforeFinishLeavesNoDataset) {
  ScratchDir scratch;
  const std::string dir = scratch / "partial.tess";
  std::string temp;
  {
    DatasetWriter w;
    std::string error;
    ASSERT_TRUE(w.open(dir, WriterOptions{}, error)) << error;
    temp = w.temporaryDir();
    EXPECT_EQ(temp, dir + ".partial-" + std::to_string(::getpid()));
    const NodeId root = w.addNode(kNoNode, Box3{{0, 0, 0}, {1, 1, 1}});
    const Mesh m = test::boxMesh(Box3{{0, 0, 0}, {1, 1, 1}});
    ASSERT_TRUE(w.addLevel(root, MeshView::of(m), 0.0f, error)) << error;
    EXPECT_TRUE(fs::exists(temp));
    EXPECT_FALSE(fs::exists(dir));
  }
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_FALSE(fs::exists(temp));
}

TEST(DatasetWriterAtomicity, AbortRemovesThePartialDirectory) {
  ScratchDir scratch;
  const std::string dir = scratch / "aborted.tess";
  DatasetWriter w;
  std::string error;
  ASSERT_TRUE(w.open(dir, WriterOptions{}, error)) << error;
  const std::string temp = w.temporaryDir();
  w.addNode(kNoNode, Box3{{0, 0, 0}, {1, 1, 1}});
  w.abort();
  EXPECT_FALSE(fs::exists(temp));
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_TRUE(fs::is_empty(scratch.path()));
}

TEST(DatasetWriterAtomicity, RefusesAnExistingDirectoryUnlessOverwrite) {
  ScratchDir scratch;
  const std::string dir = scratch / "exists.tess";
  fs::create_directories(dir);
  DatasetWriter w;
  std::string error;
  EXPECT_FALSE(w.open(dir, WriterOptions{}, error));
  EXPECT_NE(error.find("already exists"), std::string::npos) << error;

  WriterOptions options;
  options.overwrite = true;
  test::writeBytes(dir + "/stale.txt", {1, 2, 3});
  ASSERT_TRUE(test::writeSmallDataset(dir, options, error)) << error;
  EXPECT_FALSE(fs::exists(dir + "/stale.txt"));
  DatasetReader reader;
  EXPECT_TRUE(reader.open(dir, error)) << error;
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(scratch.path())) ++entries;
  EXPECT_EQ(entries, 1u);  // the old dataset was swapped out and removed
}

TEST(DatasetWriterAtomicity, AFailedFinishPublishesNothing) {
  ScratchDir scratch;
  const std::string dir = scratch / "bad.tess";
  DatasetWriter w;
  std::string error;
  ASSERT_TRUE(w.open(dir, WriterOptions{}, error)) << error;
  const NodeId root = w.addNode(kNoNode, Box3{{0, 0, 0}, {1, 1, 1}});
  w.addNode(root, Box3{{0, 0, 0}, {3, 1, 1}});  // sticks out of its parent
  EXPECT_FALSE(w.finish(error));
  EXPECT_NE(error.find("outside parent"), std::string::npos) << error;
  w.abort();
  EXPECT_TRUE(fs::is_empty(scratch.path()));
}

TEST(DatasetWriter, RefusesGeometryOutsideTheNodeBoxAndBadIndices) {
  ScratchDir scratch;
  DatasetWriter w;
  std::string error;
  ASSERT_TRUE(w.open(scratch / "x.tess", WriterOptions{}, error)) << error;
  const NodeId root = w.addNode(kNoNode, Box3{{0, 0, 0}, {1, 1, 1}});
  Mesh m = test::boxMesh(Box3{{0, 0, 0}, {2, 1, 1}});
  EXPECT_FALSE(w.addLevel(root, MeshView::of(m), 0.0f, error));
  EXPECT_NE(error.find("outside the node box"), std::string::npos) << error;
  m = test::boxMesh(Box3{{0, 0, 0}, {1, 1, 1}});
  m.indices[5] = 99;
  EXPECT_FALSE(w.addLevel(root, MeshView::of(m), 0.0f, error));
  EXPECT_NE(error.find("vertex count is 24"), std::string::npos) << error;
  m = test::boxMesh(Box3{{0, 0, 0}, {1, 1, 1}});
  m.normals.clear();
  EXPECT_FALSE(w.addLevel(root, MeshView::of(m), 0.0f, error));
  EXPECT_NE(error.find("has none"), std::string::npos) << error;
  // A geometry error leaves the writer usable.
  m = test::boxMesh(Box3{{0, 0, 0}, {1, 1, 1}});
  EXPECT_TRUE(w.addLevel(root, MeshView::of(m), 0.1f, error)) << error;
  EXPECT_FALSE(w.addLevel(root, MeshView::of(m), 0.05f, error));  // errors must not decrease
  EXPECT_TRUE(w.finish(error)) << error;
}

// octEncode's rounding against std::lround: one float in 97 of
// [-2^15, 2^15] (every exponent, all sorts of low bits), the four floats
// on each side of every half integer there, and the extremes.
TEST(PayloadCodec, RoundHalfAwayIsStdLround) {
  std::size_t checked = 0, wrong = 0;
  float first_wrong = 0.0f;
  const auto check = [&](float x) {
    if (roundHalfAway(x) != static_cast<std::int32_t>(std::lround(x)) && wrong++ == 0) first_wrong = x;
    ++checked;
  };
  for (std::uint32_t bits = 0; bits <= 0x47000000u; bits += 97) {  // 0x47000000 is 2^15
    float x;
    std::memcpy(&x, &bits, sizeof x);
    check(x);
    check(-x);
  }
  for (int k = -32768; k < 32768; ++k) {
    float lo = static_cast<float>(k) + 0.5f, hi = lo;
    for (int step = 0; step < 5; ++step) {
      check(lo), check(hi);
      lo = std::nextafter(lo, -1e9f), hi = std::nextafter(hi, 1e9f);
    }
  }
  for (const float x : {0.0f, -0.0f, 0.49999997f, -0.49999997f, 127.0f, -127.0f, 32767.0f, -32767.0f}) check(x);
  EXPECT_EQ(wrong, 0u) << "first at x = " << first_wrong;
  EXPECT_GT(checked, 20000000u);
}

}  // namespace
}  // namespace tessera::dataset
