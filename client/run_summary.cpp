// Formatting of the end-of-run summary (text and JSON) and the atomic file
// write used for it. Cost: linear in the number of output files.
#include "client/run_summary.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace tessera::client {

namespace {

std::string fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

}  // namespace

std::string summaryText(const RunSummary& s) {
  const StatsFigures& f = s.figures;
  std::ostringstream text;
  text << "tessera-client summary (" << s.mode;
  if (!s.pace.empty()) text << ", " << s.pace;
  text << ", " << s.tiles << " tiles): " << s.status << '\n';
  text << "  frames drawn           " << f.frames_drawn << '\n';
  text << "  cameras sent           " << s.cameras_sent << '\n';
  text << "  frame time             median " << fixed(f.frame_ms_median, 2) << " ms, p95 "
       << fixed(f.frame_ms_p95, 2) << " ms (slowest tile of each frame)\n";
  text << "  barrier wait           median " << fixed(f.barrier_ms_median, 3)
       << " ms (all tiles, all frames)\n";
  text << "  tile skew              " << f.tile_skew
       << " frames where tiles drew different cameras";
  if (!f.skewed_frames.empty()) {
    text << " (frames";
    for (std::uint64_t frame : f.skewed_frames) text << ' ' << frame;
    if (f.tile_skew > f.skewed_frames.size()) text << " ...";
    text << ')';
  }
  text << '\n';
  text << "  frames missing a tile  " << f.frames_missing_tile << '\n';
  text << "  triangles per frame    median " << fixed(f.triangles_median, 0) << " (all tiles)\n";
  text << "  server CPU per frame   mean " << fixed(f.cpu_ms_mean, 2) << " ms per tile\n";
  if (f.bytes_demand + f.bytes_prefetch + f.resident_bytes_max > 0) {
    const double frames = f.frames_drawn > 0 ? static_cast<double>(f.frames_drawn) : 1.0;
    text << "  stall frames           " << f.stall_frames << " of " << f.frames_drawn << " ("
         << fixed(100.0 * static_cast<double>(f.stall_frames) / frames, 2)
         << "%: a node drawn coarser than wanted, or not at all)\n";
    text << "  read from disk         " << fixed(static_cast<double>(f.bytes_demand) / (1 << 20), 1)
         << " MiB on demand, " << fixed(static_cast<double>(f.bytes_prefetch) / (1 << 20), 1)
         << " MiB by prefetching; largest cache " << fixed(static_cast<double>(f.resident_bytes_max) / (1 << 20), 1)
         << " MiB\n";
  }
  text << "  thumbnails received    " << s.thumbnails_received << '\n';
  text << "  stats rows             " << f.rows << '\n';
  text << "  elapsed                " << fixed(s.elapsed_s, 2) << " s\n";
  text << "  output files           ";
  bool first = true;
  for (const std::string& file : s.output_files) {
    bool is_mosaic = false;
    for (const std::string& mosaic : s.mosaics) is_mosaic = is_mosaic || mosaic == file;
    if (is_mosaic) continue;
    text << (first ? "" : ", ") << file;
    first = false;
  }
  if (!s.mosaics.empty()) {
    text << (first ? "" : ", ") << s.mosaics.size() << " mosaic PNG"
         << (s.mosaics.size() == 1 ? "" : "s") << " (" << s.mosaics.front();
    if (s.mosaics.size() > 1) text << " .. " << s.mosaics.back();
    text << ')';
    first = false;
  }
  if (first) text << "none";
  text << '\n';
  return text.str();
}

nlohmann::json summaryJson(const RunSummary& s) {
  const StatsFigures& f = s.figures;
  return nlohmann::json{
      {"mode", s.mode},
      {"pace", s.pace},
      {"status", s.status},
      {"tiles", s.tiles},
      {"session", s.session},
      {"elapsed_s", s.elapsed_s},
      {"frames_drawn", f.frames_drawn},
      {"cameras_sent", s.cameras_sent},
      {"frame_ms_median", f.frame_ms_median},
      {"frame_ms_p95", f.frame_ms_p95},
      {"barrier_ms_median", f.barrier_ms_median},
      {"tile_skew", f.tile_skew},
      {"skewed_frames", f.skewed_frames},
      {"frames_missing_tile", f.frames_missing_tile},
      {"triangles_median", f.triangles_median},
      {"cpu_ms_mean", f.cpu_ms_mean},
      {"stall_frames", f.stall_frames},
      {"bytes_demand", f.bytes_demand},
      {"bytes_prefetch", f.bytes_prefetch},
      {"resident_bytes_max", f.resident_bytes_max},
      {"thumbnails_received", s.thumbnails_received},
      {"stats_rows", f.rows},
      {"mosaics", s.mosaics},
      {"output_files", s.output_files},
  };
}

bool writeFileAtomically(const std::string& path, const std::string& text, std::string& error) {
  const std::string tmp = path + ".tmp";
  std::FILE* file = std::fopen(tmp.c_str(), "w");
  if (file == nullptr) {
    error = "cannot create " + tmp + ": " + std::strerror(errno);
    return false;
  }
  const bool written = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  const bool closed = std::fclose(file) == 0;
  if (!written || !closed) {
    error = "cannot write " + tmp + ": " + std::strerror(errno);
    std::remove(tmp.c_str());
    return false;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    error = "cannot rename " + tmp + " to " + path + ": " + std::strerror(errno);
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

}  // namespace tessera::client
