// stats.csv, appended row by row. The stdio buffer is larger than any row and
// flushed after each one, so the file only ever grows by whole lines.
// Cost: one formatted line and one write(2) per row.
#include "client/stats_csv.h"

#include <cerrno>
#include <cinttypes>
#include <cstring>

#include "client/closed_file.h"

namespace tessera::client {

namespace {
constexpr std::size_t kBufferBytes = 64 * 1024;
}

const char* refineName(std::uint32_t refine) {
  switch (refine & (proto::kRefineRest | proto::kRefineExact)) {
    case proto::kRefineRest:
      return "refining";
    case proto::kRefineRest | proto::kRefineExact:
      return "rest-exact";
    case proto::kRefineExact:
      return "exact";
    default:
      return "moving";
  }
}

const char* StatsCsvWriter::header() {
  return "tile,column,row,frame,seq,triangles,chunks_drawn,chunks_total,sync_ms,cull_ms,"
         "draw_ms,readback_ms,barrier_ms,frame_ms,received_s,nodes_visible,nodes_drawn,stalls,late_draws,"
         "cache_hits,cache_misses,bytes_demand,bytes_prefetch,resident_bytes,visibility_ms,fetch_wait_ms,cpu_ms,"
         "back_pixels,back_pass,camera_age_ms,stale_ms,refine,lod_px";
}

StatsCsvWriter::~StatsCsvWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

bool StatsCsvWriter::open(const std::string& path, std::string& error) {
  path_ = path;
  failed_ = false;
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    error = "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  buffer_.resize(kBufferBytes);
  std::setvbuf(file_, buffer_.data(), _IOFBF, buffer_.size());
  if (std::fprintf(file_, "%s\n", header()) < 0 || std::fflush(file_) != 0) failed_ = true;
  return true;
}

void StatsCsvWriter::write(const StatsRow& row) {
  if (file_ == nullptr) return;
  const proto::FrameStats& s = row.stats;
  const int written =
      std::fprintf(file_,
                   "%d,%d,%d,%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%" PRIu32 ",%" PRIu32
                   ",%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.6f,%" PRIu32 ",%" PRIu32 ",%" PRIu32 ",%" PRIu32 ",%" PRIu32
                   ",%" PRIu32 ",%" PRIu64 ",%" PRIu64 ",%" PRIu64 ",%.3f,%.3f,%.3f,%" PRId64 ",%" PRIu32
                   ",%.3f,%.3f,%s,%.4g\n",
                   row.tile, row.column, row.row, s.frame, s.seq, s.triangles, s.chunks_drawn, s.chunks_total,
                   static_cast<double>(s.sync_ms), static_cast<double>(s.cull_ms), static_cast<double>(s.draw_ms),
                   static_cast<double>(s.readback_ms), static_cast<double>(s.barrier_ms),
                   static_cast<double>(s.frame_ms), row.received_s, s.nodes_visible, s.nodes_drawn, s.stalls,
                   s.late_draws, s.cache_hits, s.cache_misses, s.bytes_demand, s.bytes_prefetch, s.resident_bytes,
                   static_cast<double>(s.visibility_ms), static_cast<double>(s.fetch_wait_ms),
                   static_cast<double>(s.cpu_ms), s.back_pixels, s.back_pass, row.camera_age_ms, row.stale_ms,
                   refineName(s.refine), static_cast<double>(s.lod_px));
  if (written < 0 || std::fflush(file_) != 0) failed_ = true;
}

void StatsCsvWriter::discard() {
  if (file_ == nullptr) return;
  std::fclose(file_);
  file_ = nullptr;
  std::remove(path_.c_str());
}

bool StatsCsvWriter::close(std::string& error) {
  if (file_ == nullptr) {
    error = "stats file " + path_ + " was never opened";
    return false;
  }
  return closeWrittenFile(file_, failed_, path_, error);
}

}  // namespace tessera::client
