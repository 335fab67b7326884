// One pass over spill files (spill_file.h), the out-of-core step of iWalk's
// build (000 ch. 3.1): every record handed on in file order with its centroid
// and box, files deleted once read when asked. Cost: one sequential read.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "builder/dataset_builder.h"
#include "builder/spill_file.h"

namespace tessera::builder {

// Deletes a spill file whose records are now elsewhere (errors ignored: the
// spill directory goes with everything in it at the end). Removed as soon
// as it is read, not after the pass: its page cache pages go back to the
// kernel while the pass is still writing, and the writes take them again
// at once. On this machine a page the kernel has had free for a few
// seconds is handed back to the hypervisor (free page reporting), and
// writing into a fresh one costs about 1 ms a MiB more: 3000 MiB written
// with dd took 3.5 s into new pages, 0.36 s right after deleting a file
// of that size.
inline void removeSpillFile(const std::string& path) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
}

// What forEachRecord does with a file it has read to the end.
enum class AfterRead { kKeep, kRemove };

// Hands every record of the spill files paths[first, last) to
// fn(record, file index, centroid, box), in order, `batch` records read at
// a time. False with `error` set when a file cannot be read, when fn
// returns false (having set `error`), or when *cancel (if given) is true
// before a batch (error kInterrupted). kRemove deletes each file once read:
// a pass that copies records into new files then writes into the page
// cache pages the old ones just gave back, which this machine's hypervisor
// maps again only slowly once they have been free a while (see
// removeSpillFile).
template <class Fn>
bool forEachRecord(const std::vector<std::string>& paths, std::size_t first, std::size_t last,
                   const SpillLayout& layout, std::size_t batch, const std::atomic<bool>* cancel, std::string& error,
                   AfterRead after, Fn&& fn) {
  const std::size_t rb = layout.recordBytes();
  std::vector<std::uint8_t> bytes;
  for (std::size_t s = first; s < last; ++s) {
    SpillReader in;
    if (!in.open(paths[s], rb, error)) return false;
    for (;;) {
      if (cancel && cancel->load(std::memory_order_relaxed)) {
        error = kInterrupted;
        return false;
      }
      const long long got = in.read(bytes, batch, error);
      if (got < 0) return false;
      if (got == 0) break;
      for (long long t = 0; t < got; ++t) {
        const std::uint8_t* rec = bytes.data() + static_cast<std::size_t>(t) * rb;
        glm::dvec3 c;
        Box3 b;
        recordGeometry(rec, layout, c, b);
        if (!fn(rec, s, c, b)) return false;
      }
    }
    if (after == AfterRead::kRemove) removeSpillFile(paths[s]);
  }
  return true;
}

}  // namespace tessera::builder
