// The builder end to end on small generated inputs, read back with the
// untrusted DatasetReader; builds cancelled on the way; and real
// tessera-build runs: one stopped by SIGINT, one whose peak RSS is read
// from the child's rusage.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "common/dataset/dataset_reader.h"
#include "preprocess/builder/dataset_builder.h"
#include "preprocess/builder/mesh_triangle_source.h"
#include "preprocess/plant_generator.h"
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

// Corner-set equality within `tol` per axis (the codec may rotate corners).
bool sameTriangle(const Tri& a, const Tri& b, double tol) {
  const auto near = [&](const glm::dvec3& p, const glm::dvec3& q) {
    return std::abs(p.x - q.x) <= tol && std::abs(p.y - q.y) <= tol && std::abs(p.z - q.z) <= tol;
  };
  for (const glm::dvec3& p : a) {
    if (!near(p, b[0]) && !near(p, b[1]) && !near(p, b[2])) return false;
  }
  for (const glm::dvec3& p : b) {
    if (!near(p, a[0]) && !near(p, a[1]) && !near(p, a[2])) return false;
  }
  return true;
}

glm::dvec3 centroid(const Tri& t) { return (t[0] + t[1] + t[2]) / 3.0; }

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

TEST(Builder, EveryInputTriangleIsInTheFinestLevelsAndBoxesHoldTheirGeometry) {
  TempDir dir;
  const Mesh mesh = smallPlant();
  std::vector<Tri> input;
  for (std::size_t t = 0; t < mesh.triangleCount(); ++t) {
    input.push_back({mesh.positions[mesh.indices[3 * t]], mesh.positions[mesh.indices[3 * t + 1]],
                     mesh.positions[mesh.indices[3 * t + 2]]});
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
  std::vector<Tri> finest;
  double tol = 0;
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
      for (const glm::vec3& p : g.positions) {
        const glm::dvec3 w = r.origin + glm::dvec3(p);
        for (int a = 0; a < 3; ++a) {
          EXPECT_GE(w[a], r.box.min[a] - q) << "node " << n << " level " << l;
          EXPECT_LE(w[a], r.box.max[a] + q) << "node " << n << " level " << l;
        }
      }
      if (l == 0 && r.child_count == 0) {
        tol = std::max(tol, q);
        for (std::size_t t = 0; t < g.triangleCount(); ++t) {
          Tri tri;
          for (int c = 0; c < 3; ++c) tri[c] = r.origin + glm::dvec3(g.positions[g.indices[3 * t + c]]);
          finest.push_back(tri);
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
  ASSERT_EQ(finest.size(), input.size());
  // Match as a multiset: both sorted by centroid x, candidates within the tolerance.
  const auto by_x = [](const Tri& a, const Tri& b) { return centroid(a).x < centroid(b).x; };
  std::sort(input.begin(), input.end(), by_x);
  std::sort(finest.begin(), finest.end(), by_x);
  std::vector<bool> used(finest.size(), false);
  std::size_t missing = 0;
  std::size_t lo = 0;
  for (const Tri& t : input) {
    const double cx = centroid(t).x;
    while (lo < finest.size() && centroid(finest[lo]).x < cx - 2 * tol) ++lo;
    bool found = false;
    for (std::size_t i = lo; i < finest.size() && centroid(finest[i]).x <= cx + 2 * tol; ++i) {
      if (!used[i] && sameTriangle(t, finest[i], tol)) {
        used[i] = found = true;
        break;
      }
    }
    if (!found) ++missing;
  }
  EXPECT_EQ(missing, 0u) << "tolerance " << tol << " m";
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
  const std::string cmd = std::string(TESSERA_BUILD_TOOL) + " plant:lots -o " + (dir.path / "d.tess").string() +
                          " > " + (dir.path.parent_path() / "tessera_bad_input.log").string() + " 2>&1";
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
                                  "--threads", "2"};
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
  const std::uint64_t record_bytes = 36;  // corners only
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
