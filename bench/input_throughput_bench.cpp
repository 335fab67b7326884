// tessera-bench-input: throughput figures of the inputs, printed and never
// asserted (a GoogleTest program for the input tests' generated files; not
// among the tests):
// - OBJ and binary PLY sources on generated grids of a few million vertices,
//   vertices in memory against vertices spilled through a small cache, in
//   one run (best of two, alternating, against the machine's noise);
// - the isosurface generator alone at 1, 10 and 50 M triangles.
// Set TESSERA_BENCH_SCALE (default 1) to scale the sizes.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <time.h>

#include <gtest/gtest.h>

#include "input/isosurface_generator.h"
#include "input/sources.h"
#include "tests/input/mesh_generators.h"
#include "tests/input/test_files.h"

namespace tessera {
namespace {

double benchScale() {
  const char* s = std::getenv("TESSERA_BENCH_SCALE");
  const double v = s != nullptr ? std::atof(s) : 1.0;
  return v > 0.0 ? v : 1.0;
}

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// CPU time of the calling thread: less disturbed than wall time when other
// processes share the cores.
double threadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Run {
  double seconds = 1e300;
  double cpu_seconds = 0.0;  // of the same run (user + system: pread and pwrite included)
  std::uint64_t triangles = 0;
  VertexSpillStats stats;
};

// Drains the file once; keeps the faster of `best` and this run.
void drainFile(const std::string& path, const VertexStoreOptions& options, Run& best) {
  VertexStoreOptions o = options;
  VertexSpillStats stats;
  o.stats = &stats;
  const double cpu = threadCpuSeconds();
  const auto start = std::chrono::steady_clock::now();
  auto source = openTriangleSource(path, o);
  TriangleBatch batch;
  std::uint64_t triangles = 0;
  while (source->next(batch, 65536)) triangles += batch.triangleCount();
  const double s = secondsSince(start);
  if (s < best.seconds) {
    best.seconds = s;
    best.cpu_seconds = threadCpuSeconds() - cpu;
    best.triangles = triangles;
    best.stats = stats;
  }
}

void compare(const std::string& label, const std::string& path, std::uint64_t vertices, std::size_t vertex_bytes,
             const std::vector<std::uint64_t>& cache_bytes, const std::string& spill_dir,
             std::size_t block_bytes = VertexStoreOptions::kDefaultBlockBytes) {
  const double file_mb = static_cast<double>(std::filesystem::file_size(path)) / 1e6;
  VertexStoreOptions memory;
  memory.memory_bytes = std::uint64_t{4} << 30;
  Run in_memory;
  std::vector<Run> spilled(cache_bytes.size());
  for (int round = 0; round < 2; ++round) {
    drainFile(path, memory, in_memory);
    for (std::size_t c = 0; c < cache_bytes.size(); ++c) {
      VertexStoreOptions o;
      o.memory_bytes = cache_bytes[c];
      o.spill_dir = spill_dir;
      o.block_bytes = block_bytes;
      drainFile(path, o, spilled[c]);
    }
  }
  std::printf("%s: %.2f M vertices (%.0f MB of vertex records), %.2f M triangles, file %.0f MB\n", label.c_str(),
              static_cast<double>(vertices) * 1e-6, static_cast<double>(vertices * vertex_bytes) / 1e6,
              static_cast<double>(in_memory.triangles) * 1e-6, file_mb);
  std::printf("  in memory          %6.2f s (cpu %6.2f)  %6.2f M triangles/s  %6.0f MB/s\n", in_memory.seconds,
              in_memory.cpu_seconds, static_cast<double>(in_memory.triangles) / in_memory.seconds * 1e-6,
              file_mb / in_memory.seconds);
  for (std::size_t c = 0; c < cache_bytes.size(); ++c) {
    const Run& r = spilled[c];
    const double lookups = static_cast<double>(std::max<std::uint64_t>(r.stats.block_lookups, 1));
    std::printf(
        "  spilled, %5.1f MiB %6.2f s (cpu %6.2f)  %6.2f M triangles/s  %6.0f MB/s  x%.2f of in memory "
        "(cpu x%.2f); %zu KiB blocks, %.0f MB spilled, %llu block reads (%.2f%% of block lookups)\n",
        static_cast<double>(cache_bytes[c]) / 1048576.0, r.seconds, r.cpu_seconds,
        static_cast<double>(r.triangles) / r.seconds * 1e-6, file_mb / r.seconds, in_memory.seconds / r.seconds,
        in_memory.cpu_seconds / r.cpu_seconds, block_bytes >> 10, static_cast<double>(r.stats.bytes_spilled) / 1e6,
        static_cast<unsigned long long>(r.stats.block_reads),
        100.0 * static_cast<double>(r.stats.block_reads) / lookups);
    EXPECT_EQ(r.triangles, in_memory.triangles);
    EXPECT_TRUE(r.stats.spilled());
  }
}

TEST(InputThroughput, VertexSpill) {
  test::TempDir dir;
  const double scale = benchScale();
  const std::vector<std::uint64_t> caches = {std::uint64_t{16} << 20, std::uint64_t{1} << 20};
  {
    const test::GridMesh g{static_cast<int>(2000 * std::sqrt(scale)), false};
    const std::string path = dir.path("grid.ply");
    test::writeGridPly(path, g);
    const std::uint64_t n = static_cast<std::uint64_t>(g.side) * g.side;
    compare("binary PLY (float xyz, normals, colours), faces in row order", path, n, 40, caches, dir.path("spill"));
  }
  {
    const test::GridMesh g{static_cast<int>(1400 * std::sqrt(scale)), false};
    const std::string path = dir.path("grid.obj");
    test::writeGridObj(path, g);
    const std::uint64_t n = static_cast<std::uint64_t>(g.side) * g.side;
    compare("OBJ (v and vn per vertex), faces in row order", path, n, 36, caches, dir.path("spill"));
  }
  {
    // The worst case: faces in random order over a vertex file 5x the cache.
    const test::GridMesh g{static_cast<int>(1000 * std::sqrt(scale)), true};
    const std::string path = dir.path("shuffled.ply");
    test::writeGridPly(path, g);
    const std::uint64_t n = static_cast<std::uint64_t>(g.side) * g.side;
    compare("binary PLY, faces in random order", path, n, 40, {std::uint64_t{8} << 20}, dir.path("spill"));
    compare("binary PLY, faces in random order", path, n, 40, {std::uint64_t{8} << 20}, dir.path("spill"), 4096);
    compare("binary PLY, faces in random order", path, n, 40, {std::uint64_t{8} << 20}, dir.path("spill"), 65536);
  }
}

TEST(InputThroughput, Isosurface) {
  const double scale = benchScale();
  for (double millions : {1.0, 10.0, 50.0}) {
    IsosurfaceOptions options;
    options.target_triangles = static_cast<std::uint64_t>(millions * scale * 1e6);
    double cpu = threadCpuSeconds();
    auto start = std::chrono::steady_clock::now();
    auto source = isosurfaceSource(options);  // plans
    const double plan_s = secondsSince(start), plan_cpu = threadCpuSeconds() - cpu;
    const IsosurfacePlan plan = planIsosurface(options);
    cpu = threadCpuSeconds();
    start = std::chrono::steady_clock::now();
    TriangleBatch batch;
    std::uint64_t triangles = 0;
    while (source->next(batch, 65536)) triangles += batch.triangleCount();
    const double s = secondsSince(start), gen_cpu = threadCpuSeconds() - cpu;
    const double t = static_cast<double>(triangles);
    std::printf(
        "isosurface target %5.1f M: %llu triangles (%+.2f%%), grid %d^3, period %.2f m; "
        "plan %.2f s (cpu %.2f), generation %.2f s (cpu %.2f): %.2f M triangles/s "
        "(cpu: %.2f, with the plan %.2f), %.1f MB working memory\n",
        static_cast<double>(options.target_triangles) * 1e-6, static_cast<unsigned long long>(triangles),
        100.0 * (t / static_cast<double>(options.target_triangles) - 1.0), plan.cells, plan.period_m, plan_s, plan_cpu,
        s, gen_cpu, t / s * 1e-6, t / gen_cpu * 1e-6, t / (gen_cpu + plan_cpu) * 1e-6,
        static_cast<double>(plan.working_bytes) / 1e6);
  }
}

}  // namespace
}  // namespace tessera
