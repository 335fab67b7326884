// tessera-build: input meshes or generated scenes -> a dataset directory
// (docs/dataset_format.md), out of core, with levels of detail. Prints a
// progress bar on a terminal (plain lines otherwise) and a summary.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "dataset/dataset_format.h"
#include "dataset/dataset_reader.h"
#include "input/hdf5_point_source.h"
#include "input/point_generators.h"
#include "input/point_source.h"
#include "points/point_builder.h"

namespace {

using namespace tessera;

// Ctrl-C or SIGTERM during a build: the handler only sets the flag the
// builder polls (a lock-free atomic store is async-signal-safe); the build
// then fails as any failure does, removing its spill files and publishing
// nothing. The handler resets itself, so a second signal kills at once.
std::atomic<bool> interrupted{false};
volatile std::sig_atomic_t interrupt_signal = 0;
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void onInterrupt(int sig) {
  interrupt_signal = sig;
  interrupted.store(true, std::memory_order_relaxed);
}

void catchInterrupts() {
  struct sigaction action {};
  action.sa_handler = onInterrupt;
  action.sa_flags = SA_RESETHAND | SA_RESTART;  // system calls go on; the builder polls the flag
  sigemptyset(&action.sa_mask);
  for (int sig : {SIGINT, SIGTERM}) sigaction(sig, &action, nullptr);
}

// The inputs one after another, opened when reached (so only one generated
// scene is in memory at a time). Attributes are those of the first input;
// a later input with others is refused.
class ConcatSource : public TriangleSource {
 public:
  ConcatSource(std::vector<std::string> specs, VertexStoreOptions vertex_store, NormalOptions normals)
      : specs_(std::move(specs)), vertex_store_(std::move(vertex_store)), normal_options_(std::move(normals)) {
    open(0);
    normals_ = current_->hasNormals(), colors_ = current_->hasColors();
    noteNormals();
    description_ = current_->description();
    for (std::size_t i = 1; i < specs_.size(); ++i) description_ += " + " + specs_[i];
  }
  bool next(TriangleBatch& out, std::size_t max_triangles) override {
    for (;;) {
      if (current_->next(out, max_triangles)) return true;
      accumulate();
      if (++index_ >= specs_.size()) return false;
      current_.reset();  // one input's vertex store at a time
      open(index_);
      if (current_->hasNormals() != normals_ || current_->hasColors() != colors_) {
        throw InputError(specs_[index_] + ": has " + attributes(*current_) + " but " + specs_[0] + " has " +
                         attributes(normals_, colors_) + "; all inputs of one dataset must agree");
      }
      noteNormals();
    }
  }
  bool hasNormals() const override { return normals_; }
  bool hasColors() const override { return colors_; }
  std::uint64_t progressDone() const override { return index_ < specs_.size() ? current_->progressDone() : 0; }
  std::uint64_t progressTotal() const override { return index_ < specs_.size() ? current_->progressTotal() : 0; }
  const ReadReport& report() const override { return report_; }
  std::string description() const override { return description_; }
  const char* progressUnit() const override { return index_ < specs_.size() ? current_->progressUnit() : "tri"; }
  std::string normalsNote() const override { return normals_note_; }
  bool normalsComputed() const override { return computed_; }
  std::size_t inputIndex() const { return index_; }
  // Wall seconds spent opening the inputs: their headers, and the normal
  // pass of those without normals.
  double openSeconds() const { return open_seconds_; }
  std::size_t inputCount() const { return specs_.size(); }

 private:
  static std::string attributes(bool n, bool c) {
    return std::string(n ? "normals" : "no normals") + (c ? " and colours" : " and no colours");
  }
  static std::string attributes(const TriangleSource& s) { return attributes(s.hasNormals(), s.hasColors()); }
  void open(std::size_t i) {
    const auto t0 = std::chrono::steady_clock::now();
    current_ = builder::openBuilderInput(specs_[i], vertex_store_, normal_options_);
    open_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  // One note per input whose normals say something, named when there are several.
  void noteNormals() {
    computed_ = computed_ || current_->normalsComputed();
    const std::string note = current_->normalsNote();
    if (note.empty()) return;
    if (!normals_note_.empty()) normals_note_ += "; ";
    normals_note_ += specs_.size() > 1 ? specs_[index_] + ": " + note : note;
  }
  void accumulate() {
    const ReadReport& r = current_->report();
    report_.triangles += r.triangles;
    report_.polygons_split += r.polygons_split;
    report_.degenerate_dropped += r.degenerate_dropped;
    report_.bad_index_dropped += r.bad_index_dropped;
    report_.non_finite_dropped += r.non_finite_dropped;
  }
  std::vector<std::string> specs_;
  VertexStoreOptions vertex_store_;
  NormalOptions normal_options_;
  std::string normals_note_;
  bool computed_ = false;
  double open_seconds_ = 0.0;
  std::size_t index_ = 0;
  std::unique_ptr<TriangleSource> current_;
  bool normals_ = false, colors_ = false;
  std::string description_;
  ReadReport report_;
};

bool parseBytes(const std::string& text, std::uint64_t& out) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (...) {
    return false;
  }
  std::string unit = text.substr(used);
  if (!unit.empty() && (unit.back() == 'B' || unit.back() == 'b')) unit.pop_back();
  if (unit.size() == 2 && (unit[1] == 'i' || unit[1] == 'I')) unit.pop_back();
  double scale = 1;
  if (unit.empty()) scale = 1;
  else if (unit == "K" || unit == "k") scale = 1024.0;
  else if (unit == "M" || unit == "m") scale = 1024.0 * 1024;
  else if (unit == "G" || unit == "g") scale = 1024.0 * 1024 * 1024;
  else return false;
  if (!(v > 0) || !std::isfinite(v)) return false;
  out = static_cast<std::uint64_t>(v * scale);
  return true;
}

std::string human(double v) {
  char buf[32];
  if (v >= 1e9) std::snprintf(buf, sizeof buf, "%.2f G", v / 1e9);
  else if (v >= 1e6) std::snprintf(buf, sizeof buf, "%.2f M", v / 1e6);
  else if (v >= 1e3) std::snprintf(buf, sizeof buf, "%.1f k", v / 1e3);
  else std::snprintf(buf, sizeof buf, "%.0f ", v);
  return buf;
}

// Progress on stderr: a redrawn bar on a terminal, a line per 10% otherwise.
class Progress {
 public:
  Progress() : tty_(::isatty(STDERR_FILENO) == 1), last_call_(std::chrono::steady_clock::now()) {}
  // `unit` names what `done` counts ("B", "tri").
  void operator()(const char* phase, std::uint64_t done, std::uint64_t total, const char* unit) {
    const auto now = std::chrono::steady_clock::now();
    if (phase_ != phase) {
      finishLine();
      // A phase is first heard of after its first piece of work (a small
      // input: at its end), so it started at the previous call.
      phase_ = phase, start_ = last_call_, last_decile_ = -1;
    }
    last_call_ = now;
    const double seconds = std::chrono::duration<double>(now - start_).count();
    const double fraction = total > 0 ? std::min(1.0, static_cast<double>(done) / static_cast<double>(total)) : 0.0;
    const double rate = seconds > 0 ? static_cast<double>(done) / seconds : 0.0;
    const double left = fraction > 0 ? seconds * (1 - fraction) / fraction : 0.0;
    if (tty_) {
      if (now - last_draw_ < std::chrono::milliseconds(100) && done < total) return;
      last_draw_ = now;
      char bar[31];
      const int filled = static_cast<int>(fraction * 30);
      for (int i = 0; i < 30; ++i) bar[i] = i < filled ? '#' : '.';
      bar[30] = 0;
      std::fprintf(stderr, "\r%-5s [%s] %3.0f%%  %s%s/s  %.0f s left   ", phase, bar, fraction * 100,
                   human(rate).c_str(), unit, left);
      drawn_ = true;
    } else {
      const int decile = static_cast<int>(fraction * 10);
      if (decile == last_decile_) return;
      last_decile_ = decile;
      std::fprintf(stderr, "%s: %3d%%  %s%s/s  %.0f s left\n", phase, decile * 10, human(rate).c_str(), unit, left);
    }
  }
  void finishLine() {
    if (drawn_) std::fprintf(stderr, "\n");
    drawn_ = false;
  }

 private:
  bool tty_;
  bool drawn_ = false;
  std::string phase_;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_, last_draw_, last_call_;
};

// OBJ and PLY inputs keep their vertices in a store of at most an eighth of
// the budget (spilled beyond it, input/vertex_store.h), and their normal
// pass (when they have no normals) as much again; the builder gets the rest.
VertexStoreOptions vertexStoreFor(const std::vector<std::string>& inputs, const std::string& dir,
                                  std::uint64_t memory_bytes) {
  VertexStoreOptions v;
  bool files = false;
  for (const std::string& in : inputs) files = files || (in.rfind("plant:", 0) != 0 && in.rfind("iso:", 0) != 0);
  if (!files) {
    v.memory_bytes = 0;  // generators only: no vertex store, the builder gets the whole budget
    return v;
  }
  // A store never needs more than 40 bytes a vertex, and a file holds at
  // least 6 bytes a vertex ("v 0 0 0\n"; binary PLY 12): a small input does
  // not take its eighth from the builder.
  std::uint64_t file_bytes = 0;
  for (const std::string& in : inputs) {
    std::error_code ec;
    const std::uintmax_t size = std::filesystem::file_size(in, ec);
    if (!ec) file_bytes += size;
  }
  v.memory_bytes = std::min(std::max<std::uint64_t>(file_bytes * 8, std::uint64_t{1} << 20), memory_bytes / 8);
  std::string clean = dir;
  while (clean.size() > 1 && clean.back() == '/') clean.pop_back();
  v.spill_dir = clean + ".vertices-" + std::to_string(::getpid());
  return v;
}

// What this process left beside `dir` after a failure: its temporary names
// (DIR.partial-PID, DIR.spill-PID, DIR.vertices-PID, ...) that could not be
// removed, e.g. on a file system that turned read-only, and a --spill-dir.
std::vector<std::string> leftovers(const std::string& dir, const std::string& spill_dir) {
  namespace fs = std::filesystem;
  std::string clean = dir;
  while (clean.size() > 1 && clean.back() == '/') clean.pop_back();
  const fs::path path(clean);
  const std::string prefix = path.filename().string() + ".";
  const std::string suffix = "-" + std::to_string(::getpid());
  std::vector<std::string> found;
  std::error_code ec;
  for (fs::directory_iterator it(path.has_parent_path() ? path.parent_path() : fs::path("."), ec), end;
       !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() > prefix.size() + suffix.size() && name.compare(0, prefix.size(), prefix) == 0 &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      found.push_back(it->path().string());
    }
  }
  if (!spill_dir.empty() && fs::exists(spill_dir, ec)) found.push_back(spill_dir);
  return found;
}

// The summary after a build or an add.
void printSummary(const std::string& dir, const builder::BuildOptions& options, const builder::BuildSummary& s,
                  double open_seconds) {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  const double peak_mib = static_cast<double>(ru.ru_maxrss) / 1024.0;
  const double cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  const double tin = static_cast<double>(s.triangles_in);
  std::printf("dataset          %s\n", dir.c_str());
  std::printf("input            %s\n", s.input.c_str());
  std::printf("read             %s\n", s.read_report.c_str());
  if (!s.normals_note.empty()) std::printf("normals          %s\n", s.normals_note.c_str());
  if (!s.memory_note.empty()) std::printf("memory           %s\n", s.memory_note.c_str());
  std::printf("triangles in     %llu\n", static_cast<unsigned long long>(s.triangles_in));
  if (s.appended) {
    std::printf(
        "added to         %llu triangles already there; root cell grown %d times; %llu nodes copied "
        "unchanged, %llu leaves merged with new data, %llu shrunk subtrees rebuilt\n",
        static_cast<unsigned long long>(s.triangles_existing), s.root_growth,
        static_cast<unsigned long long>(s.nodes_copied), static_cast<unsigned long long>(s.leaves_merged),
        static_cast<unsigned long long>(s.subtrees_rebuilt));
  }
  std::printf(
      "triangles out    %llu in the finest levels (replication 1.00: triangles go whole to one leaf), "
      "%llu in all levels\n",
      static_cast<unsigned long long>(s.triangles_finest), static_cast<unsigned long long>(s.triangles_stored));
  std::printf("nodes            %llu (%llu leaves, largest %llu triangles), depth %d\n",
              static_cast<unsigned long long>(s.nodes), static_cast<unsigned long long>(s.leaves),
              static_cast<unsigned long long>(s.largest_leaf), s.max_depth);
  std::printf("depth-cap hits   %llu%s\n", static_cast<unsigned long long>(s.depth_cap_hits),
              s.depth_cap_hits ? " (clusters that no split separates, kept whole as one leaf each)" : "");
  std::printf("on disk          %.1f MiB, %.2f bytes per finest triangle\n",
              static_cast<double>(s.dataset_bytes) / (1 << 20),
              static_cast<double>(s.dataset_bytes) /
                  static_cast<double>(std::max<std::uint64_t>(s.triangles_finest, 1)));
  std::printf("spill traffic    %.1f MiB written\n", static_cast<double>(s.spill_bytes_written) / (1 << 20));
  std::printf("time             %.2f s, %s triangles/s (input triangles, end to end), %d worker thread%s\n", s.seconds,
              human(tin / s.seconds).c_str(), s.threads, s.threads == 1 ? "" : "s");
  std::printf("cpu              %.2f s user+sys, all threads (%.2f us per input triangle)\n", cpu_s, 1e6 * cpu_s / tin);
  std::printf(
      "time by phase    open and normal pass %.2f s, read %.2f s, disk splits %.2f s (wall); CPU: in-memory "
      "splits %.2f s, leaves %.2f s, HLOD %.2f s (of these two, measuring level errors %.2f s), payload encoding "
      "%.2f s\n",
      open_seconds, s.read_seconds, s.split_seconds, s.partition_cpu_seconds, s.leaf_cpu_seconds, s.hlod_cpu_seconds,
      s.level_error_cpu_seconds, s.encode_cpu_seconds);
  std::printf("peak memory      %.1f MiB resident (getrusage ru_maxrss), budget %.0f MiB\n", peak_mib,
              static_cast<double>(options.memory_bytes) / (1 << 20));
  if (!options.visibility) {
    std::printf("not computed     visibility coefficients (all 255), normal cones (cos -1): --no-visibility\n");
  } else if (!s.visibility_note.empty()) {
    std::printf("visibility       %s; normal cones of the leaves computed\n", s.visibility_note.c_str());
  } else {
    std::printf(
        "visibility       %llu leaves measured (20 directions at 64x64, %llu proxy triangles drawn per "
        "direction) and their normal cones, %.2f s CPU of the GL thread (%.2f s per 1000 leaves)\n",
        static_cast<unsigned long long>(s.visibility_leaves), static_cast<unsigned long long>(s.visibility_triangles),
        s.visibility_seconds,
        s.visibility_leaves ? 1000.0 * s.visibility_seconds / static_cast<double>(s.visibility_leaves) : 0.0);
  }
}

// Streams `inputs` into a new dataset at `dir` (or, with `add`, into the
// existing one), with the progress bar and the summary. Returns the exit status.
int run(const char* tool, const std::vector<std::string>& inputs, const std::string& dir,
        const builder::BuildOptions& options, NormalOptions normals, bool add) {
  const VertexStoreOptions vertex_store = vertexStoreFor(inputs, dir, options.memory_bytes);
  builder::BuildOptions for_builder = options;
  normals.memory_bytes = vertex_store.memory_bytes;
  for_builder.memory_bytes -= vertex_store.memory_bytes + normals.memory_bytes;
  for_builder.cancel = &interrupted;
  catchInterrupts();
  Progress progress;
  normals.progress = [&](std::uint64_t done, std::uint64_t total) { progress("normals", done, total, "B"); };
  std::unique_ptr<ConcatSource> source;
  try {
    source = std::make_unique<ConcatSource>(inputs, vertex_store, normals);
  } catch (const InputError& e) {
    progress.finishLine();
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return 1;
  }
  // Computed normals are computed again on every coarse level (the inputs
  // opened so far tell; an add keeps the levels' own).
  if (!add && source->normalsComputed()) for_builder.level_normals_crease_deg = normals.crease_angle_deg;
  builder::BuildSummary s;
  std::string error;
  const builder::ProgressFn report = [&](const char* phase, std::uint64_t done, std::uint64_t total) {
    progress(phase, done, total, std::string_view(phase) == "read" ? source->progressUnit() : "tri");
  };
  const bool ok = add ? builder::appendToDataset(dir, *source, for_builder, s, error, report)
                      : builder::buildDataset(*source, for_builder, s, error, report);
  progress.finishLine();
  if (!ok) {
    if (error == builder::kInterrupted) error += interrupt_signal == SIGTERM ? " by SIGTERM" : " by SIGINT";
    std::fprintf(stderr, add ? "%s: %s\n%s was left as it was\n" : "%s: %s\nno dataset was published at %s\n", tool,
                 error.c_str(), dir.c_str());
    // A file system that is full or turned read-only may also refuse the
    // clean-up: say what is left, so that nobody takes it for a dataset.
    for (const std::string& left : leftovers(dir, options.spill_dir)) {
      std::fprintf(stderr, "%s: could not remove %s (incomplete, not a dataset): remove it by hand\n", tool,
                   left.c_str());
    }
    if (interrupted.load()) return 128 + static_cast<int>(interrupt_signal);  // the shell's convention
    return 1;
  }
  s.normals_note = source->normalsNote();
  printSummary(dir, options, s, source->openSeconds());
  return 0;
}

// An HDF5 file by its extension, or by its signature when named otherwise.
bool isHdf5Input(const std::string& input) {
  const std::string ext = std::filesystem::path(input).extension().string();
  for (const char* e : {".hdf5", ".h5", ".hdf", ".HDF5", ".H5", ".HDF"}) {
    if (ext == e) return true;
  }
  return isHdf5File(input);
}

// Whether `input` is a point cloud: a point generator, an HDF5 file (by its
// name or its signature: the HDF5 reader names what is wrong with it), or a
// PLY file whose header has no faces. A PLY file that does not open is left
// to the mesh path, which names it.
bool isPointInput(const std::string& input) {
  if (input.rfind("points:", 0) == 0) return true;
  if (isHdf5Input(input)) return true;
  const std::string ext = std::filesystem::path(input).extension().string();
  if (ext != ".ply" && ext != ".PLY") return false;
  try {
    return isPointCloudPly(input);
  } catch (const InputError&) {
    return false;
  }
}

std::unique_ptr<PointSource> openPointInput(const std::string& input, const std::string& scalar,
                                            const std::vector<std::string>& hdf5_groups) {
  if (auto generated = openPointGenerator(input)) return generated;
  if (isHdf5Input(input)) return openHdf5PointSource(input, Hdf5PointOptions{hdf5_groups, scalar});
  return openPlyPointSource(input, scalar);
}

void printPointSummary(const std::string& dir, const points::PointBuildOptions& options,
                       const points::PointBuildSummary& s, bool splats_asked) {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  const double peak_mib = static_cast<double>(ru.ru_maxrss) / 1024.0;
  const double cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  const double n = static_cast<double>(std::max<std::uint64_t>(s.points_read, 1));
  std::printf("dataset          %s (points)\n", dir.c_str());
  std::printf("input            %s\n", s.input.c_str());
  std::printf("points in        %llu", static_cast<unsigned long long>(s.points_read));
  if (s.non_finite_dropped) {
    std::printf(" (%llu with a NaN or infinite coordinate dropped)",
                static_cast<unsigned long long>(s.non_finite_dropped));
  }
  std::printf("\npoints out       %llu in the finest levels", static_cast<unsigned long long>(s.points_stored));
  if (s.merged_at_cap) {
    std::printf(", %llu merged into representatives at the depth cap (coincident points)",
                static_cast<unsigned long long>(s.merged_at_cap));
  }
  std::printf("\nsplats           %s (%s)\n",
              s.scattered ? "scattered: additive splats (or blended, --splats blended)" : "surface: opaque discs",
              splats_asked  ? "--splats"
              : s.scattered ? "from the input: it has no normals, so not samples of a surface"
                            : "from the input: it has normals, so samples of a surface");
  std::printf("radii            %s\n",
              s.radii_estimated
                  ? ("estimated from the neighbours for " + std::to_string(s.radii_estimated) + " points").c_str()
                  : "the input's");
  if (!s.scalar_name.empty()) std::printf("scalar           %s\n", s.scalar_name.c_str());
  std::printf("nodes            %llu (%llu leaves of at most %u points), %llu levels, depth %d\n",
              static_cast<unsigned long long>(s.nodes), static_cast<unsigned long long>(s.leaves), options.leaf_points,
              static_cast<unsigned long long>(s.levels), s.depth);
  std::printf("on disk          %.1f MiB of payloads, %.2f bytes per input point\n",
              static_cast<double>(s.payload_bytes) / (1 << 20), static_cast<double>(s.payload_bytes) / n);
  std::printf("spill traffic    %.1f MiB written (%llu cells split on disk, %llu built in memory)\n",
              static_cast<double>(s.spill_bytes_written) / (1 << 20), static_cast<unsigned long long>(s.disk_splits),
              static_cast<unsigned long long>(s.cells_in_memory));
  std::printf("time             %.2f s, %s points/s end to end (read %.2f s, build %.2f s), %d thread%s\n", s.seconds,
              human(n / s.seconds).c_str(), s.read_seconds, s.build_seconds, s.threads, s.threads == 1 ? "" : "s");
  std::printf("cpu              %.2f s user+sys (%.2f us per input point)\n", cpu_s, 1e6 * cpu_s / n);
  std::printf("peak memory      %.1f MiB resident (getrusage ru_maxrss), budget %.0f MiB\n", peak_mib,
              static_cast<double>(options.memory_bytes) / (1 << 20));
}

int runPoints(const char* tool, const std::string& input, points::PointBuildOptions options, const std::string& scalar,
              const std::vector<std::string>& hdf5_groups, bool splats_asked) {
  options.cancel = &interrupted;
  catchInterrupts();
  Progress progress;
  std::unique_ptr<PointSource> source;
  try {
    source = openPointInput(input, scalar, hdf5_groups);
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
    return 1;
  }
  points::PointBuildSummary s;
  std::string error;
  const points::PointProgressFn report = [&](const char* phase, std::uint64_t done, std::uint64_t total) {
    progress(phase, done, total, "pt");
  };
  const bool ok = points::buildPointDataset(*source, options, s, report, error);
  progress.finishLine();
  if (!ok) {
    if (error == "interrupted") error += interrupt_signal == SIGTERM ? " by SIGTERM" : " by SIGINT";
    std::fprintf(stderr, "%s: %s\nno dataset was published at %s\n", tool, error.c_str(), options.output_dir.c_str());
    for (const std::string& left : leftovers(options.output_dir, options.spill_dir)) {
      std::fprintf(stderr, "%s: could not remove %s (incomplete, not a dataset): remove it by hand\n", tool,
                   left.c_str());
    }
    if (interrupted.load()) return 128 + static_cast<int>(interrupt_signal);
    return 1;
  }
  printPointSummary(options.output_dir, options, s, splats_asked);
  return 0;
}

int buildMain(int argc, char** argv) {
  CLI::App app{
      "tessera-build: turns meshes or generated scenes into a Tessera dataset directory (docs/dataset_format.md):\n"
      "an octree whose leaves hold at most --max-triangles-per-leaf triangles, each node with levels of detail\n"
      "about a quarter of the previous and inner nodes with coarse versions of their subtree (HLOD). Out of core:\n"
      "triangles are streamed into spill files beside the output (DIR.spill-PID, removed afterwards), so memory is\n"
      "set by --memory, not by the input. The dataset appears under DIR only when complete; Ctrl-C stops the\n"
      "build and removes what it wrote (exit status 130).\n"
      "Grow a dataset later with: tessera-build add DIR INPUT... (tessera-build add --help)"};
  std::vector<std::string> inputs;
  tessera::builder::BuildOptions options;
  std::string memory = "2G", lod = "meshopt";
  int threads = 0;
  app.add_option("INPUT", inputs,
                 "mesh files (.obj, .ply, .stl; streamed), plant:TRIANGLES[:SEED] for the generated plant "
                 "(e.g. plant:2000000:1) or iso:TRIANGLES[:SEED] for the generated isosurface; several inputs "
                 "go into one dataset. Or one point cloud: a .ply without faces, an HDF5 n-body snapshot (.hdf5, "
                 ".h5, .hdf: the groups PartType0..PartType5), points:clustered:N[:SEED] (n-body-like particles) "
                 "or points:scanned:N[:SEED] (a scan of the plant), which makes a point dataset "
                 "(docs/point-clouds.md)")
      ->required();
  app.add_option("-o,--output", options.output_dir, "dataset directory to create")->required();
  app.add_option("--memory", memory, "memory budget, e.g. 512M, 2G (sets batch and buffer sizes)")
      ->capture_default_str();
  const auto triangles_per_leaf = app.add_option("--max-triangles-per-leaf", options.max_triangles_per_leaf,
                                                 "a cell with more triangles is split into octants")
                                      ->capture_default_str();
  std::uint64_t vertices_per_leaf = 0;
  app.add_option("--max-vertices-per-leaf", vertices_per_leaf,
                 "the same bound counted as iWalk counts it, in vertices of the triangle soup (3 a triangle): "
                 "N sets --max-triangles-per-leaf to N / 3. Welding shares corners: a closed mesh has about half "
                 "as many vertices as triangles, so such a leaf keeps about N / 6 (more along its border)")
      ->check(CLI::Range(std::uint64_t{3}, std::uint64_t{3} * tessera::dataset::kMaxLevelTriangles))
      ->excludes(triangles_per_leaf);
  app.add_option("--max-depth", options.max_cell_depth,
                 "octree subdivisions before a cluster that no split separates is kept as one leaf")
      ->capture_default_str();
  app.add_option("--batch-triangles", options.batch_triangles,
                 "triangles read at once from the input or a spill file (0: from --memory)")
      ->capture_default_str();
  app.add_option("--threads", threads,
                 "worker threads for splits, leaves and HLOD (0: one per hardware thread); the dataset is the same "
                 "for every value")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  app.add_option("--lod", lod,
                 "levels of detail: meshopt (quadric edge collapse), cluster (vertex clustering on grids over the "
                 "node box, iWalk ch. 3.3: faster) or none; both methods give inner nodes coarse versions of their "
                 "subtree (HLOD)")
      ->check(CLI::IsMember({"meshopt", "cluster", "none"}))
      ->capture_default_str();
  app.add_option("--spill-dir", options.spill_dir,
                 "directory for the spill files, a new path: created, then removed with everything in it (default "
                 "DIR.spill-PID)");
  bool no_zstd = false;
  bool no_visibility = false;
  app.add_flag("--no-visibility", no_visibility,
               "skip the visibility coefficients (all 255) and normal cones (cos -1) of the leaves: faster");
  app.add_flag("--no-zstd", no_zstd, "store payloads without zstd");
  app.add_flag("--overwrite", options.overwrite, "replace an existing dataset at DIR (atomically)");
  NormalOptions normals;
  std::string normals_mode = "auto";
  app.add_option("--normals", normals_mode,
                 "auto: a mesh file's own normals, computed where it has none (by the rule of --crease-angle, "
                 "the same as tessera-server --mesh draws with, at the cost of one more pass over the file); "
                 "none: store no normals (smaller; drawn unlit)")
      ->check(CLI::IsMember({"auto", "none"}))
      ->capture_default_str();
  app.add_option("--crease-angle", normals.crease_angle_deg,
                 "computed normals are area- and angle-weighted vertex normals, split where faces meet at more "
                 "than this angle in degrees: a box stays faceted, a scan smooth (180: all smooth, 0: all flat)")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  tessera::points::PointBuildOptions point_options;
  std::string splats = "auto", scalar;
  app.add_option("--leaf-points", point_options.leaf_points,
                 "point clouds: a cell with more points is split into octants")
      ->check(CLI::Range(64u, tessera::dataset::kMaxLevelVertices / 4))
      ->capture_default_str();
  const auto splats_option =
      app.add_option("--splats", splats,
                     "point clouds: surface (opaque discs; clusters keep the discs' area), scattered (blended "
                     "back to front; clusters keep the flux, seed 003 eq. 2) or auto (surface when the input "
                     "has normals)")
          ->check(CLI::IsMember({"auto", "surface", "scattered"}))
          ->capture_default_str();
  app.add_option("--scalar", scalar,
                 "point clouds: the PLY vertex property, or the HDF5 dataset of each group, that holds the "
                 "scalar (default, PLY: intensity, scalar, value, density, temperature or scalar_*; HDF5: Density, "
                 "Masses, InternalEnergy or Potential; the first there)");
  std::vector<std::string> hdf5_groups;
  app.add_option("--hdf5-groups", hdf5_groups,
                 "HDF5 snapshots: the root groups to read, comma-separated, e.g. PartType1,PartType4 (default: "
                 "those of PartType0..PartType5 the file has); the scalar is the --scalar dataset, else the "
                 "first of Density, Masses, InternalEnergy, Potential, and every group read must have the same")
      ->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  if (normals_mode == "none") normals.mode = NormalOptions::Mode::kNone;

  if (!parseBytes(memory, options.memory_bytes)) {
    std::fprintf(stderr, "tessera-build: --memory %s: expected a positive size such as 512M, 2G or 1073741824\n",
                 memory.c_str());
    return 2;
  }
  options.lod = lod == "none"      ? tessera::builder::LodMethod::kNone
                : lod == "cluster" ? tessera::builder::LodMethod::kCluster
                                   : tessera::builder::LodMethod::kMeshopt;
  if (vertices_per_leaf != 0) options.max_triangles_per_leaf = vertices_per_leaf / 3;
  options.compress = !no_zstd;
  options.visibility = !no_visibility;
  options.threads = threads;

  std::size_t point_inputs = 0;
  for (const std::string& in : inputs) point_inputs += isPointInput(in);
  if (point_inputs > 0) {
    if (inputs.size() > 1) {
      std::fprintf(stderr,
                   "tessera-build: a point dataset is built from one point cloud, and meshes and points do not "
                   "mix in one dataset; got %zu inputs (%zu point clouds)\n",
                   inputs.size(), point_inputs);
      return 2;
    }
    point_options.output_dir = options.output_dir;
    point_options.memory_bytes = options.memory_bytes;
    point_options.overwrite = options.overwrite;
    point_options.spill_dir = options.spill_dir;
    point_options.compress = !no_zstd;
    point_options.threads = threads;
    point_options.splats = splats == "surface"     ? tessera::points::SplatKind::kSurface
                           : splats == "scattered" ? tessera::points::SplatKind::kScattered
                                                   : tessera::points::SplatKind::kAuto;
    return runPoints("tessera-build", inputs[0], point_options, scalar, hdf5_groups,
                     splats_option->count() > 0 && splats != "auto");
  }
  return run("tessera-build", inputs, options.output_dir, options, normals, false);
}

// tessera-build add DIR INPUT...: grows an existing dataset (appendToDataset).
int addMain(int argc, char** argv) {
  CLI::App
      app{"tessera-build add: grows the dataset DIR with more triangles, as a section (iWalk ch. 3.1): the root cell\n"
          "doubles towards new data outside it, new triangles are routed down the octree, only the leaves they reach\n"
          "are re-read and rebuilt, and every other node is copied unchanged. The build parameters are those DIR was\n"
          "built with (its cells.tsc). DIR is replaced atomically; on any failure it stays as it was.",
          "tessera-build add"};
  std::string dir, memory = "2G";
  std::vector<std::string> inputs;
  tessera::builder::BuildOptions options;
  app.add_option("DIR", dir, "dataset directory made by tessera-build")->required();
  app.add_option("INPUT", inputs, "mesh files, plant:TRIANGLES[:SEED] or iso:TRIANGLES[:SEED], as for a build")
      ->required();
  app.add_option("--memory", memory, "memory budget, e.g. 512M, 2G")->capture_default_str();
  app.add_option("--batch-triangles", options.batch_triangles,
                 "triangles read at once from the input or a spill file (0: from --memory)")
      ->capture_default_str();
  app.add_option("--threads", options.threads, "worker threads (0: one per hardware thread)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  app.add_option("--spill-dir", options.spill_dir,
                 "directory for the spill files, a new path: created, then removed with everything in it (default "
                 "DIR.spill-PID)");
  CLI11_PARSE(app, argc, argv);
  if (!parseBytes(memory, options.memory_bytes)) {
    std::fprintf(stderr, "tessera-build add: --memory %s: expected a positive size such as 512M, 2G or 1073741824\n",
                 memory.c_str());
    return 2;
  }
  // New triangles get normals as the dataset's have them: computed by the
  // rule at its default angle, or none in a dataset built without.
  NormalOptions normals;
  {
    dataset::DatasetReader existing;
    std::string ignored;  // a DIR that does not open is reported by the add itself
    if (existing.open(dir, ignored) && !existing.hierarchy().hasNormals()) normals.mode = NormalOptions::Mode::kNone;
  }
  return run("tessera-build add", inputs, dir, options, normals, true);
}

}  // namespace

int main(int argc, char** argv) {
  // A file-size limit (ulimit -f) would kill the build with SIGXFSZ and no
  // message; ignored, the write fails with EFBIG and the error names the file.
  std::signal(SIGXFSZ, SIG_IGN);
  // The coverage pass draws 64x64 views, one leaf at a time: llvmpipe's
  // rasterizer threads cost more in handing each small scene over than they
  // save (the 10M plant: 1.4 s less CPU drawn on the GL thread itself; the
  // 1M plant's dataset came out the same with 0 and 2 threads). Set before
  // any thread starts; a user's value stands.
  ::setenv("LP_NUM_THREADS", "0", 0);
  if (argc > 1 && std::string(argv[1]) == "add") return addMain(argc - 1, argv + 1);
  return buildMain(argc, argv);
}
