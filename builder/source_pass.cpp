// The source pass (iWalk, 000 ch. 3.1, whose build also reads the input once,
// a section at a time): batches encoded into the root cell's spill files by up
// to two writer threads, the root box found on the way. Cost: one read of the
// input, one write of 36-60 bytes a triangle.
#include <algorithm>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "builder/builder.h"
#include "common/clock.h"

namespace tessera::builder {

bool Builder::readInput(TriangleSource& source, Cell& cell, std::string& error) {
  summary_.input = source.description();
  try {
    const auto t0 = std::chrono::steady_clock::now();
    if (!readSource(source, cell, error)) return false;
    summary_.read_seconds = msSince(t0) * 1e-3;
  } catch (const InputError& e) {
    error = e.what();
    return false;
  }
  summary_.read_report = source.report().summary();
  return true;
}

bool Builder::readSource(TriangleSource& source, Cell& root, std::string& error) {
  // The calling thread reads; up to two threads encode batches and write
  // each at its place in the spill files. On this machine the writes are
  // the read's bottleneck, not the sources: the 50M plant's read took 6.4 s
  // with one writer thread busy all along (60-70% of it in the kernel,
  // copying into new page cache pages) and the reading thread a fifth busy.
  const int writers = std::clamp(plan_.threads, 1, 2);
  constexpr std::size_t kInFlight = 3;  // batches queued or being written
  struct Queued {
    TriangleBatch batch;
    std::uint64_t first = 0;  // its first record's place in the stream
  };
  std::mutex m;
  std::condition_variable cv;
  std::deque<Queued> full;
  std::size_t writing = 0;
  std::vector<TriangleBatch> spare;
  bool done = false, write_failed = false;
  std::string write_error;
  SpillSegments segments(layout_.recordBytes(), plan_.segment_records, [this] { return newSpillPath(); });
  std::vector<CellStats> stats(static_cast<std::size_t>(writers));
  std::vector<std::uint64_t> bytes_written(static_cast<std::size_t>(writers), 0);
  std::vector<std::thread> threads;
  for (int w = 0; w < writers; ++w) {
    threads.emplace_back([&, w] {
      std::vector<std::uint8_t> bytes;
      std::string err;
      const std::size_t rb = layout_.recordBytes();
      CellStats& mine = stats[static_cast<std::size_t>(w)];
      for (;;) {
        Queued q;
        {
          std::unique_lock<std::mutex> lock(m);
          cv.wait(lock, [&] { return done || write_failed || !full.empty(); });
          if (write_failed || full.empty()) break;
          q = std::move(full.front());
          full.pop_front();
          ++writing;
        }
        const std::size_t n = q.batch.triangleCount();
        bytes.clear();
        encodeRecords(q.batch, layout_, bytes);
        for (std::size_t k = 0; k < n; ++k) {
          glm::dvec3 c;
          Box3 b;
          recordGeometry(bytes.data() + k * rb, layout_, c, b);
          mine.add(c, b);
        }
        const bool ok = segments.write(q.first, bytes.data(), n, err);
        {
          std::lock_guard<std::mutex> lock(m);
          --writing;
          bytes_written[static_cast<std::size_t>(w)] += bytes.size();
          spare.push_back(std::move(q.batch));
          if (!ok && !write_failed) write_failed = true, write_error = err;
        }
        cv.notify_all();
        if (!ok) break;
      }
    });
  }
  const auto finishWriter = [&] {
    {
      std::lock_guard<std::mutex> lock(m);
      done = true;
    }
    cv.notify_all();
    for (std::thread& t : threads) t.join();
  };
  std::uint64_t next_record = 0;
  bool have_origin = false;
  try {
    for (;;) {
      TriangleBatch batch;
      {
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return write_failed || full.size() + writing < kInFlight; });
        if (write_failed) break;
        if (!spare.empty()) {
          batch = std::move(spare.back());
          spare.pop_back();
        }
      }
      if (cancelled()) {
        finishWriter();
        error = kInterrupted;
        return false;
      }
      if (!source.next(batch, plan_.batch_triangles)) break;
      const std::size_t n = batch.triangleCount();
      if (batch.corners.size() != 3 * n || (layout_.normals && batch.normals.size() != 3 * n) ||
          (layout_.colors && batch.colors.size() != 3 * n)) {
        finishWriter();
        error = source.description() + ": a batch lacks the normals or colours the source announced";
        return false;
      }
      if (!have_origin && n > 0) {
        layout_.origin = batch.corners[0];  // read by the writer threads only after the push below
        have_origin = true;
      }
      {
        std::lock_guard<std::mutex> lock(m);
        full.push_back({std::move(batch), next_record});
      }
      next_record += n;
      cv.notify_all();
      report("read", source.progressDone(), source.progressTotal());
    }
  } catch (...) {
    finishWriter();
    throw;
  }
  finishWriter();
  if (write_failed) {
    error = write_error;
    return false;
  }
  if (!segments.close(root.segments, error)) return false;
  for (int w = 0; w < writers; ++w) {
    root.stats.add(stats[static_cast<std::size_t>(w)]);  // boxes and counts: the same in any order
    summary_.spill_bytes_written += bytes_written[static_cast<std::size_t>(w)];
  }
  summary_.triangles_in = root.stats.count;
  if (root.stats.count == 0) {
    error = source.description() + ": no usable triangles (" + source.report().summary() + ")";
    return false;
  }
  // The root cell is the cube around the data, so cells stay cubes.
  const glm::dvec3 size = root.stats.loose.size();
  const double half = 0.5 * std::max({size.x, size.y, size.z});
  const glm::dvec3 c = root.stats.loose.center();
  root.region.min = c - glm::dvec3(half);
  root.region.max = c + glm::dvec3(half);
  return true;
}

}  // namespace tessera::builder
