// What a build may use (iWalk, 000 ch. 3.1: the octree built in small
// memory): the options checked, the worker count, and BuildOptions::memory_bytes
// shared out after a fixed reserve. Cost: arithmetic only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "builder/dataset_builder.h"

namespace tessera::builder {

struct BuildPlan {
  int threads = 0;                        // worker threads
  std::string memory_note;                // fewer workers than hardware threads, to fit the budget
  std::uint64_t scaled_bytes = 0;         // the budget less the reserve: what the shares below divide
  std::size_t batch_triangles = 0;        // read from the source or a spill file at once
  std::size_t spill_buffer_bytes = 0;     // one spill writer's buffer
  std::uint64_t segment_records = 0;      // records per spill file of the read
  std::uint64_t load_limit_bytes = 0;     // a cell larger than this is split on disk
  std::uint64_t loaded_budget_bytes = 0;  // loaded cells and waiting results together
};

// Checks max_triangles_per_leaf, max_cell_depth and threads, chooses the
// worker count (one per hardware thread for threads 0, fewer when they do
// not fit the budget: memory_note says so) and shares the budget out for
// spill records of `record_bytes`. False with `error` naming the option, its
// value and the valid range, or the floor the budget is under; `plan`'s
// threads and memory_note are set once the thread count is known.
bool planBuild(const BuildOptions& options, std::uint64_t record_bytes, BuildPlan& plan, std::string& error);

// Gives meshopt's per-worker scratch cache and glibc's heaps the room and
// thresholds of `plan`. Before the build starts any thread.
void applyPlan(const BuildPlan& plan);

}  // namespace tessera::builder
