// stats.csv: one line per tile per drawn frame, appended as rows arrive, each
// row flushed whole so that a reader (or a test watching a running client)
// sees complete lines only, and a killed client leaves the rows it had.
// Columns (header line first):
//   tile,column,row,frame,seq,triangles,chunks_drawn,chunks_total,sync_ms,
//   cull_ms,draw_ms,readback_ms,barrier_ms,frame_ms,received_s, the
//   out-of-core figures (StatsCsvWriter::header()), then camera_age_ms and
//   stale_ms (StatsRow), refine (refineName()) and lod_px
// Times in milliseconds with 3 decimals; received_s in seconds since playback
// start with 6 decimals. Not thread-safe.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "client/stats.h"

namespace tessera::client {

// The refine column: "moving" (drawn for a camera that moved), "exact" (the
// same, and its image exact), "refining" (drawn at rest, not yet exact),
// "rest-exact" (drawn at rest, exact).
const char* refineName(std::uint32_t refine);

class StatsCsvWriter {
 public:
  StatsCsvWriter() = default;
  ~StatsCsvWriter();
  StatsCsvWriter(const StatsCsvWriter&) = delete;
  StatsCsvWriter& operator=(const StatsCsvWriter&) = delete;

  // Creates (truncates) `path` and writes the header. Returns false and sets
  // `error` (naming the file and the system's reason) on failure.
  bool open(const std::string& path, std::string& error);
  bool isOpen() const { return file_ != nullptr; }
  void write(const StatsRow& row);
  // Closes the file. Returns false and sets `error` when any write failed.
  bool close(std::string& error);
  // Closes and removes the file (a run that never started leaves none).
  void discard();

  static const char* header();

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
  std::vector<char> buffer_;
  bool failed_ = false;
};

}  // namespace tessera::client
