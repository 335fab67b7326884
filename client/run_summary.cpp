// Formatting of the end-of-run summary (text and JSON) and the atomic file
// write used for it. Cost: linear in the number of output files.
#include "client/run_summary.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "client/closed_file.h"

namespace tessera::client {

namespace {

std::string fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string tileName(const RunSummary& s, int tile) {
  if (tile >= 0 && static_cast<std::size_t>(tile) < s.tile_names.size()) return s.tile_names[tile];
  return std::to_string(tile);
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
  if (!s.rests.empty() || f.rest_frames > 0) {
    text << "  at rest                " << f.rest_frames << " frames drawn again, finer\n";
  }
  for (const RestOutcome& r : s.rests) {
    text << "  rest after frame " << r.frame << "   ";
    if (r.exact_after_s) {
      text << "the exact image " << fixed(*r.exact_after_s, 2) << " s after its camera\n";
    } else {
      text << "no exact image within " << fixed(s.rest_s, 1) << " s (--rest-s)\n";
    }
  }
  text << "  frame time             median " << fixed(f.frame_ms_median, 2) << " ms, p95 " << fixed(f.frame_ms_p95, 2)
       << " ms (slowest tile of each frame)\n";
  text << "  barrier wait           median " << fixed(f.barrier_ms_median, 3) << " ms (all tiles, all frames)\n";
  text << "  tile skew              " << f.tile_skew << " frames where tiles drew different cameras";
  if (!f.skewed_frames.empty()) {
    text << " (frames";
    for (std::uint64_t frame : f.skewed_frames) text << ' ' << frame;
    if (f.tile_skew > f.skewed_frames.size()) text << " ...";
    text << ')';
  }
  text << '\n';
  text << "  frames missing a tile  " << f.frames_missing_tile << '\n';
  if (!f.hold_back.empty()) {
    const TileHoldBack& top = f.hold_back.front();
    text << "  held the wall back     tile " << tileName(s, top.tile) << ": last at the barrier in " << top.frames_last
         << " frames, the others waited " << fixed(top.others_waited_ms, 1) << " ms more";
    if (f.hold_back.size() > 1) {
      const TileHoldBack& next = f.hold_back[1];
      text << " (next: tile " << next.tile << ", " << next.frames_last << " frames, " << fixed(next.others_waited_ms, 1)
           << " ms)";
    }
    text << '\n';
  }
  if (f.camera_age_ms_max > 0.0) {
    text << "  camera age at report   mean " << fixed(f.camera_age_ms_mean, 1) << " ms, max "
         << fixed(f.camera_age_ms_max, 1) << " ms (camera sent to its frame's stats received)\n";
  }
  const WallMonitor::Faults& faults = s.faults;
  if (faults.outages > 0 || faults.server_runs > 1) {
    text << "  tiles lost             " << faults.outages << " outage" << (faults.outages == 1 ? "" : "s") << ", "
         << fixed(faults.outage_s, 1) << " s with a tile missing, " << faults.server_runs << " server run"
         << (faults.server_runs == 1 ? "" : "s") << ":";
    for (const WallMonitor::TileFaults& t : faults.tiles) {
      text << " tile " << tileName(s, t.tile) << " left " << t.disconnects << "x, away " << fixed(t.missing_s, 1)
           << " s;";
    }
    text << '\n';
  }
  text << "  triangles per frame    median " << fixed(f.triangles_median, 0) << " (all tiles)\n";
  if (f.lod_px_max > 0.0) {
    text << "  LOD threshold          median " << fixed(f.lod_px_median, 2) << " px (" << fixed(f.lod_px_min, 2)
         << " .. " << fixed(f.lod_px_max, 2) << ")\n";
  }
  text << "  server CPU per frame   mean " << fixed(f.cpu_ms_mean, 2) << " ms per tile\n";
  if (f.bytes_demand + f.bytes_prefetch + f.resident_bytes_max > 0) {
    const double frames = f.frames_drawn > 0 ? static_cast<double>(f.frames_drawn) : 1.0;
    text << "  stall frames           " << f.stall_frames << " of " << f.frames_drawn << " ("
         << fixed(100.0 * static_cast<double>(f.stall_frames) / frames, 2)
         << "%: a node drawn coarser than wanted, or not at all)\n";
    text << "  late draws             " << f.late_draws
         << " (levels that arrived while their frame waited, drawn at its end)\n";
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
    text << (first ? "" : ", ") << s.mosaics.size() << " mosaic PNG" << (s.mosaics.size() == 1 ? "" : "s") << " ("
         << s.mosaics.front();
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
  nlohmann::json held_back = nlohmann::json::array();
  for (const TileHoldBack& h : f.hold_back) {
    held_back.push_back({{"tile", h.tile}, {"frames_last", h.frames_last}, {"others_waited_ms", h.others_waited_ms}});
  }
  nlohmann::json fault_tiles = nlohmann::json::array();
  for (const WallMonitor::TileFaults& t : s.faults.tiles) {
    fault_tiles.push_back({{"tile", t.tile}, {"disconnects", t.disconnects}, {"missing_s", t.missing_s}});
  }
  nlohmann::json rests = nlohmann::json::array();
  for (const RestOutcome& r : s.rests) {
    rests.push_back({{"frame", r.frame},
                     {"seq", r.seq},
                     {"exact_after_s", r.exact_after_s ? nlohmann::json(*r.exact_after_s) : nlohmann::json(nullptr)}});
  }
  return nlohmann::json{
      {"mode", s.mode},
      {"pace", s.pace},
      {"status", s.status},
      {"tiles", s.tiles},
      {"session", s.session},
      {"elapsed_s", s.elapsed_s},
      {"frames_drawn", f.frames_drawn},
      {"rest_frames", f.rest_frames},
      {"rests", rests},
      {"cameras_sent", s.cameras_sent},
      {"frame_ms_median", f.frame_ms_median},
      {"frame_ms_p95", f.frame_ms_p95},
      {"barrier_ms_median", f.barrier_ms_median},
      {"tile_skew", f.tile_skew},
      {"skewed_frames", f.skewed_frames},
      {"frames_missing_tile", f.frames_missing_tile},
      {"held_back", held_back},
      {"slowest_tile", f.hold_back.empty() ? -1 : f.hold_back.front().tile},
      {"camera_age_ms_max", f.camera_age_ms_max},
      {"camera_age_ms_mean", f.camera_age_ms_mean},
      {"faults",
       {{"outages", s.faults.outages},
        {"outage_s", s.faults.outage_s},
        {"server_runs", s.faults.server_runs},
        {"tiles", fault_tiles}}},
      {"triangles_median", f.triangles_median},
      {"lod_px_median", f.lod_px_median},
      {"lod_px_min", f.lod_px_min},
      {"lod_px_max", f.lod_px_max},
      {"cpu_ms_mean", f.cpu_ms_mean},
      {"stall_frames", f.stall_frames},
      {"late_draws", f.late_draws},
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
  if (!closeWrittenFile(file, !written, tmp, error)) {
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
