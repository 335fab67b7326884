// The builder end to end on small generated inputs, read back with the
// untrusted DatasetReader: positions, normals and colours of every triangle,
// and normals computed for mesh files without them; builds cancelled on the
// way; and real tessera-build runs: one stopped by SIGINT, one whose peak RSS
// is read from the child's rusage.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "dataset/dataset_reader.h"
#include "dataset/payload_codec.h"
#include "input/plant_generator.h"
#include "tests/common/test_dir.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
struct TempDir : test::TestDir {
  TempDir() : test::TestDir("tessera_builder_test") {}
};

Mesh smallPlant(std::uint64_t triangles = 30000) {
  PlantOptions po;
  po.target_triangles = triangles;
  po.seed = 3;
  return generatePlant(po);
}

BuildOptions smallOptions(const fs::path& out) {
  BuildOptions o;
  o.output_dir = out.string();
  o.max_triangles_per_leaf = 1500;
  o.batch_triangles = 1000;
  o.memory_bytes = 512u << 20;  // over the floor (BuildOptions::memory_bytes) for the threads used here
  o.threads = 2;                // not the host's count: the floor grows with it
  return o;
}

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Starts tessera-build with `args`, its output to `log` (/dev/null when
// empty); returns the child's pid, or -1 when fork fails.
pid_t startTool(const std::vector<std::string>& args, const std::string& log = {}) {
  // Everything allocated before the fork: the child only opens, dups and execs.
  std::vector<char*> argv{const_cast<char*>(TESSERA_BUILD_TOOL)};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const char* out = log.empty() ? "/dev/null" : log.c_str();
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  const int fd = ::open(out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ::dup2(fd, 1), ::dup2(fd, 2);
  ::execv(TESSERA_BUILD_TOOL, argv.data());
  ::_exit(127);
}

using Tri = std::array<glm::dvec3, 3>;

// Equality within `tol` per axis up to a rotation of the corners (the codec
// may rotate them), winding kept: a triangle and its back-to-back twin (the
// plant's thin walls have both) do not match.
bool sameTriangle(const Tri& a, const Tri& b, double tol) {
  const auto near = [&](const glm::dvec3& p, const glm::dvec3& q) {
    return std::abs(p.x - q.x) <= tol && std::abs(p.y - q.y) <= tol && std::abs(p.z - q.z) <= tol;
  };
  for (int r = 0; r < 3; ++r) {
    if (near(a[0], b[r]) && near(a[1], b[(r + 1) % 3]) && near(a[2], b[(r + 2) % 3])) return true;
  }
  return false;
}

glm::dvec3 centroid(const Tri& t) { return (t[0] + t[1] + t[2]) / 3.0; }

// A triangle with its corners' normals and colours (those it has).
struct Face {
  Tri p;
  std::array<glm::vec3, 3> n{};
  std::array<Rgba8, 3> c{};
};

// Attributes of the corners of `stored` that differ from those of the same
// corners (by position, within `tol`) of `input`: a normal more than
// `max_deg` off (a dot product: another axis or a flipped normal fails), a
// colour not equal. Adds to the counts.
void compareCorners(const Face& input, const Face& stored, double tol, double max_deg, bool colors,
                    std::size_t& normals_off, std::size_t& colors_off) {
  const double min_dot = std::cos(max_deg * 3.14159265358979 / 180.0);
  const auto near = [&](const glm::dvec3& a, const glm::dvec3& b) {
    return std::abs(a.x - b.x) <= tol && std::abs(a.y - b.y) <= tol && std::abs(a.z - b.z) <= tol;
  };
  for (int k = 0; k < 3; ++k) {
    int m = 0;
    while (m < 3 && !near(stored.p[m], input.p[k])) ++m;
    if (m == 3) {
      ++normals_off, ++colors_off;
      continue;
    }
    // A zero (missing) normal is off too: it would be NaN after normalize.
    const bool zero = glm::dot(stored.n[m], stored.n[m]) == 0.0f;
    normals_off += zero || !(glm::dot(glm::normalize(stored.n[m]), glm::normalize(input.n[k])) >= min_dot);
    const Rgba8 a = stored.c[m], b = input.c[k];
    colors_off += colors && (a.r != b.r || a.g != b.g || a.b != b.b || a.a != b.a);
  }
}

// The triangles of every leaf's level 0 of dataset `dir`, in world metres,
// with their decoded normals and colours; `tol` receives the largest
// quantization step of those leaves (plus float offsets).
std::vector<Face> finestFaces(const dataset::DatasetReader& reader, double& tol) {
  const dataset::Hierarchy& h = reader.hierarchy();
  std::vector<Face> faces;
  std::string error;
  tol = 0.0;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    const dataset::NodeRecord& r = h.nodes[n];
    if (r.child_count != 0 || r.level_count == 0) continue;
    const glm::dvec3 ext = r.box.max - r.box.min;
    tol = std::max(tol, std::max({ext.x, ext.y, ext.z}) / 65535.0 + 1e-5);
    dataset::NodeGeometry g;
    EXPECT_TRUE(reader.loadLevel(n, 0, g, error)) << error;
    for (std::size_t t = 0; t < g.triangleCount(); ++t) {
      Face f;
      for (int c = 0; c < 3; ++c) {
        const std::uint32_t v = g.indices[3 * t + c];
        f.p[c] = r.origin + glm::dvec3(g.positions[v]);
        if (v < g.normals.size()) f.n[c] = dataset::unpackNormal2101010(g.normals[v]);
        if (v < g.colors.size()) f.c[c] = g.colors[v];
      }
      faces.push_back(f);
    }
  }
  return faces;
}

// Every file of dataset `a` has the same bytes in `b`; returns the count.
std::size_t expectSameDataset(const fs::path& a, const fs::path& b) {
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    EXPECT_EQ(readFile(e.path()), readFile(b / rel)) << rel;
    ++files;
  }
  return files;
}

// Every input triangle is in level 0 of exactly one leaf, with its corners'
// normals (8-bit octahedral: within 2 degrees) and colours (exact), and
// every level's vertices lie in their node's box.
TEST(Builder, EveryInputTriangleIsInTheFinestLevelsWithItsNormalsAndColours) {
  TempDir dir;
  const Mesh mesh = smallPlant();
  ASSERT_TRUE(mesh.hasNormals() && mesh.hasColors());
  std::vector<Face> input;
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    Face f;
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t v = mesh.indices[3 * t + c];
      f.p[c] = mesh.positions[v];
      f.n[c] = mesh.normals[v];
      f.c[c] = mesh.colors[v];
    }
    input.push_back(f);
  }
  MeshTriangleSource source(mesh, "small plant");
  BuildSummary s;
  std::string error;
  ASSERT_TRUE(buildDataset(source, smallOptions(dir.path / "d.tess"), s, error)) << error;
  EXPECT_EQ(s.triangles_in, input.size());
  EXPECT_EQ(s.triangles_finest, input.size());
  EXPECT_GT(s.leaves, 8u);
  EXPECT_EQ(s.depth_cap_hits, 0u);

  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open((dir.path / "d.tess").string(), error)) << error;  // validates monotonic errors too
  const dataset::Hierarchy& h = reader.hierarchy();
  EXPECT_EQ(h.total_triangles, input.size());
  EXPECT_TRUE(h.hasNormals());
  EXPECT_TRUE(h.hasColors());
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    const dataset::NodeRecord& r = h.nodes[n];
    const glm::dvec3 ext = r.box.max - r.box.min;
    const double q = std::max({ext.x, ext.y, ext.z}) / 65535.0 + 1e-5;  // quantization + float offsets
    if (r.child_count == 0) {
      EXPECT_GE(r.level_count, 1u) << "leaf " << n;
    }
    for (std::uint32_t l = 0; l < r.level_count; ++l) {
      if (l > 0) {
        EXPECT_GE(r.levels[l].error_m, r.levels[l - 1].error_m);
      }
      dataset::NodeGeometry g;
      ASSERT_TRUE(reader.loadLevel(n, l, g, error)) << error;
      EXPECT_EQ(g.normals.size(), g.vertexCount()) << "node " << n << " level " << l;
      EXPECT_EQ(g.colors.size(), g.vertexCount()) << "node " << n << " level " << l;
      for (const glm::vec3& p : g.positions) {
        const glm::dvec3 w = r.origin + glm::dvec3(p);
        for (int a = 0; a < 3; ++a) {
          EXPECT_GE(w[a], r.box.min[a] - q) << "node " << n << " level " << l;
          EXPECT_LE(w[a], r.box.max[a] + q) << "node " << n << " level " << l;
        }
      }
    }
    if (r.parent != dataset::kNoParent && r.level_count > 0) {
      const dataset::NodeRecord& p = h.nodes[r.parent];
      if (p.level_count > 0) {
        EXPECT_LE(r.levels[r.level_count - 1].error_m, p.levels[p.level_count - 1].error_m);
      }
    }
  }
  double tol = 0;
  std::vector<Face> finest = finestFaces(reader, tol);
  ASSERT_EQ(finest.size(), input.size());
  // Match as a multiset: both sorted by centroid x, candidates within the tolerance.
  const auto by_x = [](const Face& a, const Face& b) { return centroid(a.p).x < centroid(b.p).x; };
  std::sort(input.begin(), input.end(), by_x);
  std::sort(finest.begin(), finest.end(), by_x);
  std::vector<bool> used(finest.size(), false);
  std::size_t missing = 0, normals_off = 0, colors_off = 0;
  std::size_t lo = 0;
  for (const Face& t : input) {
    const double cx = centroid(t.p).x;
    while (lo < finest.size() && centroid(finest[lo].p).x < cx - 2 * tol) ++lo;
    bool found = false;
    for (std::size_t i = lo; i < finest.size() && centroid(finest[i].p).x <= cx + 2 * tol; ++i) {
      if (!used[i] && sameTriangle(t.p, finest[i].p, tol)) {
        used[i] = found = true;
        compareCorners(t, finest[i], tol, 2.0, true, normals_off, colors_off);
        break;
      }
    }
    if (!found) ++missing;
  }
  EXPECT_EQ(missing, 0u) << "tolerance " << tol << " m";
  EXPECT_EQ(normals_off, 0u) << "corners whose stored normal is more than 2 degrees from the input's";
  EXPECT_EQ(colors_off, 0u) << "corners whose stored colour is not the input's";
}

// Mesh files without normals, read by the builder's file sources (what
// tessera-build reads), are stored with normals computed from their
// geometry: a box of 8 shared corners keeps its faces flat (its edges are
// 90 degrees, beyond any crease angle), so every corner of a face has that
// face's normal; a sphere of 12 rings of 24 quads (15 degrees between
// neighbouring faces) is smooth, so every vertex has its outward radial
// direction to within 5 degrees (area-weighted normals are up to 2.6
// degrees off it, angle-weighted 0.6, 8-bit octahedral storage adds under
// 2; a face's own normal is up to 10.5 degrees off, so faceted normals
// fail). The sphere is an ascii PLY with vertex colours, which are kept.
// Small leaves, so that the sphere's vertices on leaf borders count too.
TEST(Builder, MeshFilesWithoutNormalsAreStoredWithNormalsFromTheirGeometry) {
  TempDir dir;
  const std::string box = (dir.path / "box.obj").string();
  {
    std::ofstream f(box);
    f << "v 1 2 3\nv 3 2 3\nv 3 5 3\nv 1 5 3\nv 1 2 4\nv 3 2 4\nv 3 5 4\nv 1 5 4\n"
         "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 3 4 8 7\nf 2 3 7 6\nf 1 5 8 4\n";
  }
  const glm::dvec3 center{-4.0, 6.0, 1.5};
  const double radius = 2.0;
  const int rings = 12, around = 24;
  std::vector<glm::dvec3> sphere_positions;
  std::vector<Rgba8> sphere_colors;
  const std::string sphere = (dir.path / "sphere.ply").string();
  {
    sphere_positions.push_back(center + glm::dvec3(0, 0, -radius));
    for (int k = 1; k < rings; ++k) {
      const double lat = -3.14159265358979 / 2 + 3.14159265358979 * k / rings;
      for (int i = 0; i < around; ++i) {
        const double lon = 2 * 3.14159265358979 * i / around;
        sphere_positions.push_back(
            center + radius * glm::dvec3(std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)));
      }
    }
    sphere_positions.push_back(center + glm::dvec3(0, 0, radius));
    for (std::size_t v = 0; v < sphere_positions.size(); ++v) {
      sphere_colors.push_back({static_cast<std::uint8_t>(v % 256), static_cast<std::uint8_t>(255 - v % 256),
                               static_cast<std::uint8_t>(7 * v % 256), 255});
    }
    std::vector<std::array<int, 3>> faces;
    const int top = static_cast<int>(sphere_positions.size()) - 1;
    const auto ring = [&](int k, int i) { return 1 + (k - 1) * around + (i % around); };  // k in 1..rings-1
    for (int i = 0; i < around; ++i) {
      faces.push_back({0, ring(1, i + 1), ring(1, i)});
      faces.push_back({top, ring(rings - 1, i), ring(rings - 1, i + 1)});
      for (int k = 1; k + 1 < rings; ++k) {
        faces.push_back({ring(k, i), ring(k, i + 1), ring(k + 1, i + 1)});
        faces.push_back({ring(k, i), ring(k + 1, i + 1), ring(k + 1, i)});
      }
    }
    std::ofstream f(sphere);
    f << "ply\nformat ascii 1.0\nelement vertex " << sphere_positions.size()
      << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\n"
         "property uchar blue\nelement face "
      << faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    f.precision(17);
    for (std::size_t v = 0; v < sphere_positions.size(); ++v) {
      const glm::dvec3& p = sphere_positions[v];
      f << p.x << " " << p.y << " " << p.z << " " << int(sphere_colors[v].r) << " " << int(sphere_colors[v].g) << " "
        << int(sphere_colors[v].b) << "\n";
    }
    for (const auto& t : faces) f << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }

  const double min_dot_box = std::cos(2.0 * 3.14159265358979 / 180.0);
  const double min_dot_sphere = std::cos(5.0 * 3.14159265358979 / 180.0);
  for (const std::string& path : {box, sphere}) {
    SCOPED_TRACE(path);
    const bool is_box = path == box;
    const fs::path out = dir.path / (is_box ? "box.tess" : "sphere.tess");
    std::unique_ptr<TriangleSource> source = openBuilderInput(path);
    BuildOptions o = smallOptions(out);
    o.max_triangles_per_leaf = 64;
    o.visibility = false;
    BuildSummary s;
    std::string error;
    ASSERT_TRUE(buildDataset(*source, o, s, error)) << error;
    dataset::DatasetReader reader;
    ASSERT_TRUE(reader.open(out.string(), error)) << error;
    EXPECT_TRUE(reader.hierarchy().hasNormals()) << "no normals stored: the dataset draws unlit";
    EXPECT_EQ(reader.hierarchy().hasColors(), !is_box);
    double tol = 0;
    const std::vector<Face> faces = finestFaces(reader, tol);
    EXPECT_EQ(faces.size(), is_box ? 12u : 2u * around * (rings - 1));
    if (!is_box) {
      EXPECT_GT(s.leaves, 4u);
    }
    std::size_t normals_off = 0, colors_off = 0, unmatched = 0;
    double worst = 1.0;
    for (const Face& f : faces) {
      for (int c = 0; c < 3; ++c) {
        glm::dvec3 expected;
        if (is_box) {                    // the face the triangle lies in: the axis on which its corners agree
          const glm::dvec3 hi{3, 5, 4};  // the box spans (1, 2, 3) to hi
          for (int a = 0; a < 3; ++a) {
            if (std::abs(f.p[0][a] - f.p[1][a]) <= tol && std::abs(f.p[0][a] - f.p[2][a]) <= tol) {
              expected = glm::dvec3(0.0);
              expected[a] = std::abs(f.p[0][a] - hi[a]) <= tol ? 1.0 : -1.0;
            }
          }
        } else {
          expected = glm::normalize(f.p[c] - center);
          std::size_t nearest = 0;
          for (std::size_t v = 1; v < sphere_positions.size(); ++v) {
            if (glm::length(sphere_positions[v] - f.p[c]) < glm::length(sphere_positions[nearest] - f.p[c]))
              nearest = v;
          }
          if (glm::length(sphere_positions[nearest] - f.p[c]) > 2 * tol) {
            ++unmatched;
          } else {
            const Rgba8 want = sphere_colors[nearest], got = f.c[c];
            colors_off += want.r != got.r || want.g != got.g || want.b != got.b;
          }
        }
        const glm::vec3 n = f.n[c];
        const double dot = glm::dot(n, n) > 0.0f ? glm::dot(glm::dvec3(glm::normalize(n)), expected) : -2.0;
        worst = std::min(worst, dot);
        normals_off += dot < (is_box ? min_dot_box : min_dot_sphere);
      }
    }
    EXPECT_EQ(normals_off, 0u) << "of " << 3 * faces.size() << " corners have a normal more than " << (is_box ? 2 : 5)
                               << " degrees from the " << (is_box ? "face's" : "radial direction") << "; worst dot "
                               << worst;
    EXPECT_EQ(unmatched, 0u);
    EXPECT_EQ(colors_off, 0u);
  }
}

TEST(Builder, InnerNodesCarryCoarserHlodLevels) {
  TempDir dir;
  MeshTriangleSource source(smallPlant(), "small plant");
  BuildSummary s;
  std::string error;
  ASSERT_TRUE(buildDataset(source, smallOptions(dir.path / "d.tess"), s, error)) << error;
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open((dir.path / "d.tess").string(), error)) << error;
  const dataset::NodeRecord& root = reader.hierarchy().nodes[0];
  ASSERT_GT(root.child_count, 0u);
  ASSERT_GE(root.level_count, 1u);
  EXPECT_LE(root.levels[0].triangle_count, smallOptions("").max_triangles_per_leaf);
  EXPECT_GT(root.levels[0].error_m, 0.f);
  EXPECT_GT(s.triangles_stored, s.triangles_finest);
}

TEST(Builder, TwoBuildsAreByteIdentical) {
  TempDir dir;
  std::string error;
  for (const char* name : {"a.tess", "b.tess"}) {
    MeshTriangleSource source(smallPlant(), "small plant");
    BuildSummary s;
    ASSERT_TRUE(buildDataset(source, smallOptions(dir.path / name), s, error)) << error;
  }
  EXPECT_GE(expectSameDataset(dir.path / "a.tess", dir.path / "b.tess"), 3u);
}

TEST(Builder, CoincidentClusterStopsAtTheDepthCap) {
  TempDir dir;
  Mesh mesh;
  mesh.positions = {{1, 2, 3}, {1.5, 2, 3}, {1, 2.5, 3}};
  for (int i = 0; i < 1000; ++i) mesh.indices.insert(mesh.indices.end(), {0u, 1u, 2u});
  // And a few triangles elsewhere, so the root must split.
  for (int i = 0; i < 20; ++i) {
    const auto b = static_cast<std::uint32_t>(mesh.positions.size());
    const double x = 10.0 + i;
    mesh.positions.insert(mesh.positions.end(), {{x, 0, 0}, {x + 0.5, 0, 0}, {x, 0.5, 0}});
    mesh.indices.insert(mesh.indices.end(), {b, b + 1, b + 2});
  }
  MeshTriangleSource source(mesh, "cluster");
  BuildOptions o = smallOptions(dir.path / "d.tess");
  o.max_triangles_per_leaf = 100;
  BuildSummary s;
  std::string error;
  ASSERT_TRUE(buildDataset(source, o, s, error)) << error;
  EXPECT_EQ(s.depth_cap_hits, 1u);
  EXPECT_EQ(s.largest_leaf, 1000u);
  EXPECT_EQ(s.triangles_finest, 1020u);
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open((dir.path / "d.tess").string(), error)) << error;
  EXPECT_EQ(reader.hierarchy().total_triangles, 1020u);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"d.tess"});
}

// Throws after handing out two batches.
class FailingSource : public MeshTriangleSource {
 public:
  using MeshTriangleSource::MeshTriangleSource;
  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    if (++calls_ > 2) throw InputError("broken.ply: byte 12345: unexpected end of file");
    return MeshTriangleSource::next(out, max_triangles);
  }

 private:
  int calls_ = 0;
};

TEST(Builder, AFailingInputLeavesNoDatasetAndNoTemporaryFiles) {
  TempDir dir;
  FailingSource source(smallPlant(10000), "broken");
  BuildSummary s;
  std::string error;
  EXPECT_FALSE(buildDataset(source, smallOptions(dir.path / "d.tess"), s, error));
  EXPECT_NE(error.find("broken.ply: byte 12345"), std::string::npos) << error;
  EXPECT_TRUE(dir.entries().empty()) << dir.entries().front();
}

// Cancelled before the read, and from the progress callback at the first
// leaf written (tasks of cells, leaves and HLOD in flight on both workers:
// a task still running when the build failed once submitted its parent to
// a pool being destroyed). Either way: kInterrupted and nothing left.
TEST(Builder, ACancelledBuildStopsAndLeavesNothing) {
  TempDir dir;
  const Mesh plant = smallPlant(60000);
  const auto cancelledBuild = [&](std::atomic<bool>& cancel, const ProgressFn& progress) {
    MeshTriangleSource source(plant, "plant");
    BuildOptions o = smallOptions(dir.path / "d.tess");
    o.cancel = &cancel;
    BuildSummary s;
    std::string error;
    EXPECT_FALSE(buildDataset(source, o, s, error, progress));
    EXPECT_EQ(error, kInterrupted);
    EXPECT_TRUE(dir.entries().empty()) << dir.entries().front();
  };
  std::atomic<bool> before{true};
  cancelledBuild(before, {});
  for (int run = 0; run < 5; ++run) {
    std::atomic<bool> during{false};
    bool building = false;
    cancelledBuild(during, [&](const char* phase, std::uint64_t done, std::uint64_t) {
      if (std::string(phase) == "build" && done > 0) building = true, during = true;
    });
    EXPECT_TRUE(building);
  }
}

// The tool on SIGINT: exit status 130 (128 + the signal), a message, and
// neither the dataset nor its spill files left.
TEST(Builder, TheToolStopsOnSigintAndLeavesNothing) {
  TempDir dir;
  const std::string out = (dir.path / "s.tess").string();
  const fs::path log = dir.path.parent_path() / "tessera_sigint.log";
  const pid_t pid = startTool({"plant:3000000:1", "-o", out, "--memory", "512M", "--threads", "2"}, log.string());
  ASSERT_GE(pid, 0);
  // Signal once the build has started writing spill files.
  const auto spilling = [&] {
    for (const auto& e : fs::directory_iterator(dir.path)) {
      if (e.path().filename().string().find(".spill-") != std::string::npos && !fs::is_empty(e.path())) return true;
    }
    return false;
  };
  int status = 0;
  bool exited_early = false;
  for (int i = 0; i < 3000 && !spilling(); ++i) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      exited_early = true;
      break;
    }
    ::usleep(10000);
  }
  ASSERT_FALSE(exited_early) << "the build ended before it could be interrupted";
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const std::string said = readFile(log);
  fs::remove(log);
  ASSERT_TRUE(WIFEXITED(status)) << said;
  EXPECT_EQ(WEXITSTATUS(status), 128 + SIGINT) << said;
  EXPECT_NE(said.find("interrupted by SIGINT"), std::string::npos) << said;
  EXPECT_TRUE(dir.entries().empty()) << dir.entries().front();
}

TEST(Builder, AnExistingOutputIsRefusedAndKept) {
  TempDir dir;
  fs::create_directories(dir.path / "d.tess");
  MeshTriangleSource source(smallPlant(5000), "plant");
  BuildSummary s;
  std::string error;
  EXPECT_FALSE(buildDataset(source, smallOptions(dir.path / "d.tess"), s, error));
  EXPECT_NE(error.find("already exists"), std::string::npos) << error;
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"d.tess"});
}

TEST(Builder, TheToolRefusesABadInputAndWritesNothing) {
  TempDir dir;
  const std::string cmd = std::string(TESSERA_BUILD_TOOL) + " plant:lots -o " + (dir.path / "d.tess").string() + " > " +
                          (dir.path.parent_path() / "tessera_bad_input.log").string() + " 2>&1";
  EXPECT_NE(std::system(cmd.c_str()), 0);
  EXPECT_TRUE(dir.entries().empty());
  fs::remove(dir.path.parent_path() / "tessera_bad_input.log");
}

// --max-vertices-per-leaf counts soup vertices, as iWalk's leaves do: 3000
// of them is --max-triangles-per-leaf 1000, byte for byte; the two options
// exclude each other, and under 3 vertices is refused.
TEST(Builder, TheToolTakesTheLeafBoundInVerticesToo) {
  TempDir dir;
  const auto build = [&](const std::vector<std::string>& bound, const std::string& name) {
    std::vector<std::string> args{"plant:20000:1", "-o", (dir.path / name).string(), "--memory", "512M",
                                  "--threads",     "2"};
    args.insert(args.end(), bound.begin(), bound.end());
    const pid_t pid = startTool(args);
    int status = 0;
    EXPECT_EQ(::waitpid(pid, &status, 0), pid);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  ASSERT_EQ(build({"--max-vertices-per-leaf", "3000"}, "v.tess"), 0);
  ASSERT_EQ(build({"--max-triangles-per-leaf", "1000"}, "t.tess"), 0);
  EXPECT_GT(expectSameDataset(dir.path / "v.tess", dir.path / "t.tess"), 3u);
  ASSERT_EQ(build({"--max-triangles-per-leaf", "3000"}, "t3.tess"), 0);
  EXPECT_NE(readFile(dir.path / "v.tess" / "hierarchy.tsh"), readFile(dir.path / "t3.tess" / "hierarchy.tsh"))
      << "the bound changed nothing: the comparison above would not see a wrong one";
  EXPECT_NE(build({"--max-vertices-per-leaf", "3000", "--max-triangles-per-leaf", "1000"}, "both.tess"), 0);
  EXPECT_NE(build({"--max-vertices-per-leaf", "2"}, "two.tess"), 0);
  EXPECT_FALSE(fs::exists(dir.path / "both.tess"));
  EXPECT_FALSE(fs::exists(dir.path / "two.tess"));
}

TEST(Builder, OneAndThreeThreadsGiveByteIdenticalDatasets) {
  TempDir dir;
  std::string error;
  for (int threads : {1, 3}) {
    MeshTriangleSource source(smallPlant(60000), "small plant");
    BuildOptions o = smallOptions(dir.path / ("t" + std::to_string(threads) + ".tess"));
    o.threads = threads;
    o.memory_bytes = 512u << 20;
    o.batch_triangles = 0;
    BuildSummary s;
    ASSERT_TRUE(buildDataset(source, o, s, error)) << error;
    EXPECT_EQ(s.threads, threads);
    EXPECT_GT(s.leaves, 16u);
  }
  EXPECT_GE(expectSameDataset(dir.path / "t1.tess", dir.path / "t3.tess"), 3u);
}

// Builds `mesh` at a budget whose loadable cell is far smaller than the
// input (disk splits over several segments) and at one that loads it whole,
// and expects the same bytes; returns the small budget's summary.
BuildSummary buildSplitOnDiskAndInMemory(const Mesh& mesh, const fs::path& dir, int threads) {
  BuildSummary on_disk, in_memory;
  std::string error;
  for (bool small : {true, false}) {
    MeshTriangleSource source(mesh, "mesh");
    BuildOptions o = smallOptions(dir / (small ? "disk.tess" : "memory.tess"));
    // 1 or 2 workers without coefficients: floors of 144 and 216 MiB.
    o.memory_bytes = (small ? (threads == 1 ? 152u : 224u) : 1024u) << 20;
    o.visibility = false;
    o.threads = threads;
    o.segment_triangles = 50000;  // several spill files to split in parallel
    o.batch_triangles = 0;
    EXPECT_TRUE(buildDataset(source, o, small ? on_disk : in_memory, error)) << error;
  }
  EXPECT_GT(on_disk.split_seconds, 0.0);
  EXPECT_EQ(on_disk.triangles_finest, on_disk.triangles_in);
  EXPECT_EQ(in_memory.triangles_in, on_disk.triangles_in);
  EXPECT_GE(expectSameDataset(dir / "memory.tess", dir / "disk.tess"), 3u);
  std::error_code ec;
  fs::remove_all(dir / "disk.tess", ec);
  fs::remove_all(dir / "memory.tess", ec);
  return on_disk;
}

TEST(Builder, CellsTooLargeToLoadAreSplitOnDiskWithTheSameResultEverywhere) {
  // The disk split plans several octree levels from a count and writes each
  // record once: the spill files hold the input twice (the read, the split),
  // and the tree is the one an in-memory split makes.
  TempDir dir;
  const Mesh plant = smallPlant(300000);  // 17 MiB of records against 5.6 MiB loadable
  for (int threads : {1, 2}) {
    const BuildSummary s = buildSplitOnDiskAndInMemory(plant, dir.path, threads);
    const std::uint64_t record_bytes = 36 + 12 + 12;  // corners, normals, colours (spill_file.h)
    EXPECT_EQ(s.spill_bytes_written, 2 * s.triangles_in * record_bytes) << threads << " threads";
  }
}

TEST(Builder, ADenseClusterFinerThanTheCountedLevelsIsSplitOnDiskAgain) {
  // 250000 triangles in a 1 cm cube at one corner of a 1 km box: the cell
  // holding them shrinks below the levels the first count covers, so it is
  // counted and split again, with the result of splitting it in memory.
  TempDir dir;
  Mesh mesh;
  const auto addTriangle = [&](const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
    const auto v = static_cast<std::uint32_t>(mesh.positions.size());
    mesh.positions.insert(mesh.positions.end(), {a, b, c});
    mesh.indices.insert(mesh.indices.end(), {v, v + 1, v + 2});
  };
  for (int i = 0; i < 250000; ++i) {
    const glm::dvec3 o(0.01 / 63 * (i % 63), 0.01 / 63 * (i / 63 % 63), 0.01 / 63 * (i / (63 * 63)));  // a grid
    addTriangle(o, o + glm::dvec3(1e-4, 0, 0), o + glm::dvec3(0, 1e-4, 0));
  }
  for (int i = 0; i < 200; ++i) {
    const glm::dvec3 o(1000.0 - i, 1000.0, 1000.0 - 3 * i);
    addTriangle(o, o + glm::dvec3(0.5, 0, 0), o + glm::dvec3(0, 0, 0.5));
  }
  const BuildSummary s = buildSplitOnDiskAndInMemory(mesh, dir.path, 2);
  const std::uint64_t record_bytes = 36;                                // corners only
  EXPECT_GT(s.spill_bytes_written, 2 * s.triangles_in * record_bytes);  // the cluster went through twice
  EXPECT_GT(s.leaves, 20u);
}

TEST(Builder, ABudgetUnderTheFloorIsRefusedWithTheFloor) {
  TempDir dir;
  MeshTriangleSource source(smallPlant(5000), "plant");
  BuildOptions o = smallOptions(dir.path / "d.tess");
  o.memory_bytes = 100u << 20;
  o.threads = 2;
  BuildSummary s;
  std::string error;
  EXPECT_FALSE(buildDataset(source, o, s, error));
  EXPECT_NE(error.find("under the floor of 304 MiB"), std::string::npos) << error;
  EXPECT_TRUE(dir.entries().empty());
}

// Peak RSS of the real tool, read from the child's rusage: a 5M-triangle
// plant (600 MB as a triangle soup in doubles, 300 MB of spill records) under
// --memory 232M, one worker and the visibility coefficients on (the floor for
// that is 232 MiB: see BuildOptions::memory_bytes).
TEST(Builder, PeakMemoryOfABuildSeveralTimesLargerThanTheBudgetStaysUnderIt) {
  TempDir dir;
  const std::string out = (dir.path / "p.tess").string();
  const pid_t pid = startTool({"plant:5000000:1", "-o", out, "--memory", "232M", "--threads", "1"});
  ASSERT_GE(pid, 0);
  int status = 0;
  rusage ru{};
  ASSERT_EQ(::wait4(pid, &status, 0, &ru), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  const double peak_mib = static_cast<double>(ru.ru_maxrss) / 1024.0;
  std::printf("peak RSS of the 5M-triangle plant build under --memory 232M: %.1f MiB\n", peak_mib);
  EXPECT_LT(peak_mib, 232.0);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"p.tess"});
}

}  // namespace
}  // namespace tessera::builder
