// The build's plan (build_plan.h): option ranges, workers that fit the
// budget, the budget's shares, and the heap settings that keep the peak
// resident size under it. Cost: arithmetic and two mallopt calls.
#include "builder/build_plan.h"

#include <malloc.h>

#include <algorithm>
#include <thread>

#include "builder/lod_simplifier.h"
#include "dataset/dataset_format.h"
#include "dataset/octree_cells.h"

namespace tessera::builder {
namespace {

// What a build holds whatever its input and budget: the program and its
// libraries, the GL context of the coefficients (llvmpipe: about 80 MiB
// resident), and per worker the largest leaf or HLOD gathering in flight
// (meshopt's simplifier included). Measured with the plant at 32768
// triangles per leaf; the rest of the budget is scaled.
constexpr std::uint64_t kProgramBytes = 24ull << 20, kGlContextBytes = 88ull << 20, kWorkerBytes = 72ull << 20;
constexpr std::uint64_t kMinScaledBytes = 48ull << 20;
std::uint64_t memoryReserveBytes(bool visibility, int threads) {
  return kProgramBytes + (visibility ? kGlContextBytes : 0) + static_cast<std::uint64_t>(threads) * kWorkerBytes;
}

}  // namespace

bool planBuild(const BuildOptions& options, std::uint64_t record_bytes, BuildPlan& plan, std::string& error) {
  if (options.max_triangles_per_leaf < 1 || options.max_triangles_per_leaf > dataset::kMaxLevelTriangles) {
    error = "max_triangles_per_leaf must be in 1 .. " + std::to_string(dataset::kMaxLevelTriangles) + ", not " +
            std::to_string(options.max_triangles_per_leaf);
    return false;
  }
  if (options.max_cell_depth < 0 || options.max_cell_depth > dataset::kMaxCellDepth) {
    error = "max_cell_depth must be in 0 .. " + std::to_string(dataset::kMaxCellDepth) + ", not " +
            std::to_string(options.max_cell_depth);
    return false;
  }
  if (options.threads < 0 || options.threads > 256) {
    error = "threads must be in 0 .. 256 (0: one per hardware thread), not " + std::to_string(options.threads);
    return false;
  }
  int threads =
      options.threads != 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // One worker per hardware thread unless that does not fit the budget:
  // then as many as fit, said in the summary. Threads asked for are kept.
  const int wanted_threads = threads;
  while (options.threads == 0 && threads > 1 &&
         options.memory_bytes < memoryReserveBytes(options.visibility, threads) + kMinScaledBytes) {
    --threads;
  }
  plan.threads = threads;
  if (threads != wanted_threads) {
    plan.memory_note =
        std::to_string(options.memory_bytes >> 20) + " MiB for the build fits " + std::to_string(threads) +
        " worker thread" + (threads == 1 ? "" : "s") + ", not one per hardware thread (" +
        std::to_string(wanted_threads) + "): " + std::to_string(threads) + " used; " +
        std::to_string((memoryReserveBytes(options.visibility, wanted_threads) + kMinScaledBytes) >> 20) +
        " MiB would give " + std::to_string(wanted_threads);
  }
  const std::uint64_t reserve = memoryReserveBytes(options.visibility, threads);
  if (options.memory_bytes < reserve + kMinScaledBytes) {
    error = "memory budget " + std::to_string(options.memory_bytes >> 20) + " MiB is under the floor of " +
            std::to_string((reserve + kMinScaledBytes) >> 20) + " MiB for " + std::to_string(threads) +
            (threads == 1 ? " worker thread" : " worker threads") +
            (options.visibility ? " with visibility coefficients" : "") +
            " (the GL context, the program and each worker's leaf take that much whatever the input); give more, or "
            "fewer threads" +
            (options.visibility ? ", or no visibility coefficients" : "");
    return false;
  }
  const std::uint64_t rb = record_bytes;
  const std::uint64_t m = options.memory_bytes - reserve;
  plan.scaled_bytes = m;
  // Of what the reserve leaves: a read batch (source batch in doubles +
  // records) is about a sixteenth, three in flight; spill writers' buffers a
  // sixty-fourth for 8 of them; loaded cells and waiting results 45% (a
  // cell's records at most a tenth, charged with its split's refs and
  // second buffer: loadCost in memory_split.h).
  plan.batch_triangles = options.batch_triangles != 0
                             ? static_cast<std::size_t>(options.batch_triangles)
                             : static_cast<std::size_t>(std::clamp<std::uint64_t>(m / 16 / (120 + rb), 1024, 1u << 17));
  plan.spill_buffer_bytes = static_cast<std::size_t>(std::clamp<std::uint64_t>(m / 64 / 8, 64u << 10, 1u << 20));
  plan.segment_records =
      options.segment_triangles != 0
          ? options.segment_triangles
          : std::max<std::uint64_t>({plan.batch_triangles, options.max_triangles_per_leaf, 1u << 16});
  plan.load_limit_bytes = std::max<std::uint64_t>(m / 10, options.max_triangles_per_leaf * rb);
  plan.loaded_budget_bytes = m * 45 / 100;
  return true;
}

void applyPlan(const BuildPlan& plan) {
  const std::uint64_t m = plan.scaled_bytes;
  // meshopt's scratch kept per worker between its calls (useMeshoptScratchCache):
  // an eighth of what the reserve leaves, of the third that the shares above
  // leave unassigned, at most 64 MiB a worker (an HLOD gathering of 250k
  // vertices needs about that much).
  useMeshoptScratchCache(static_cast<std::size_t>(std::min<std::uint64_t>(m / 8 / plan.threads, 64ull << 20)));
#ifdef __GLIBC__
  // glibc's heaps, set before the build starts any thread. A block over the
  // mmap threshold is mapped when allocated and unmapped when freed, so the
  // next cell or leaf faults its pages in again (a 10M plant at --memory 1G
  // took 655k page faults and 10 s of system time); below it, freed blocks
  // are reused. Every thread allocates from two shared arenas rather than
  // glibc's own per-thread ones, where blocks freed by one worker were not
  // reused by the next and piled up (peak RSS 20-40% over the budget before
  // the threshold was held at 1 MiB). Both thresholds scale with what the
  // reserve leaves: mmap at a sixteenth (1 to 64 MiB), free memory at a
  // heap's top handed back above a quarter (1 to 256 MiB). Measured on that
  // build with 64 and 256 MiB (the values at the default 2G): 134k faults,
  // 4.4 s of system time, CPU 48.5 s against 59.6 s, peak RSS 537 against
  // 548 MiB; a 5M plant at --memory 232M with one thread peaks at 218 MiB.
  ::mallopt(M_ARENA_MAX, 2);
  ::mallopt(M_MMAP_THRESHOLD, static_cast<int>(std::clamp<std::uint64_t>(m / 16, 1ull << 20, 64ull << 20)));
  ::mallopt(M_TRIM_THRESHOLD, static_cast<int>(std::clamp<std::uint64_t>(m / 4, 1ull << 20, 256ull << 20)));
#endif
}

}  // namespace tessera::builder
