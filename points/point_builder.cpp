// The point-cloud builder (point_builder.h). One thread: the source pass,
// the disk partition and the in-memory builds run one after another.
#include "points/point_builder.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include <unistd.h>
#include <glm/geometric.hpp>

#include "builder/spill_file.h"
#include "common/morton.h"
#include "common/radix_sort.h"
#include "dataset/dataset_format.h"
#include "dataset/dataset_writer.h"
#include "dataset/payload_codec.h"
#include "points/pca_clusters.h"
#include "points/point_set.h"

namespace tessera::points {
namespace {

using dataset::kNoNode;
using dataset::NodeId;
using Clock = std::chrono::steady_clock;

// ---- Spill records ----------------------------------------------------------

constexpr std::size_t kRecordBytes = 48;
constexpr std::int16_t kNoNormal = -32768;
constexpr std::size_t kSpillBufferBytes = std::size_t{1} << 20;
constexpr std::size_t kReadRecords = 65536;
// Octree depth below the root, and the bits per axis of the Morton codes
// (relative to the root's cube, so a cell loaded at any depth orders its
// points as the whole set would).
constexpr int kMaxDepth = 21;
constexpr std::size_t kMinLevelPoints = 64;  // a chain stops at this size
constexpr std::size_t kRuns = 64;            // clusterPoints' first clusters: runs of the Morton order

// A record: f64 x3 position, f32 radius (0: to estimate), f32 scalar, s16 x2
// octahedral normal (kNoNormal: none), RGBA8, f32 weight, f32 extent
// (kInputWeight and 0 for an input point; a cell reduced at the depth cap
// keeps its representatives' flux and bounds).
// An input point's weight before its radius is known (kInputWeight):
// weightOf() sets it once the radii are there.
constexpr float kInputWeight = -1.0f;

void encodeRecord(const PointBatch& b, std::size_t i, std::uint8_t* out, float weight = kInputWeight,
                  float extent = 0.0f) {
  std::memcpy(out + 40, &weight, 4);
  std::memcpy(out + 44, &extent, 4);
  std::memcpy(out, &b.positions[i], 24);
  const float radius = b.radii.empty() ? 0.0f : b.radii[i];
  const float scalar = b.scalars.empty() ? 0.0f : b.scalars[i];
  std::memcpy(out + 24, &radius, 4);
  std::memcpy(out + 28, &scalar, 4);
  std::int16_t n[2] = {kNoNormal, kNoNormal};
  if (!b.normals.empty() && glm::dot(b.normals[i], b.normals[i]) > 0.5f) {
    std::int32_t x = 0, y = 0;
    dataset::octEncode(b.normals[i], 16, x, y);
    n[0] = static_cast<std::int16_t>(x), n[1] = static_cast<std::int16_t>(y);
  }
  std::memcpy(out + 32, n, 4);
  const Rgba8 c = b.colors.empty() ? Rgba8{} : b.colors[i];
  std::memcpy(out + 36, &c, 4);
}

struct Attributes {
  bool normals = false, colors = false, scalars = false;
};

void decodeRecord(const std::uint8_t* r, const Attributes& a, PointSet& out) {
  glm::dvec3 p;
  std::memcpy(&p, r, 24);
  float radius = 0.0f, scalar = 0.0f;
  std::memcpy(&radius, r + 24, 4);
  std::memcpy(&scalar, r + 28, 4);
  float weight = 1.0f, extent = 0.0f;
  std::memcpy(&weight, r + 40, 4);
  std::memcpy(&extent, r + 44, 4);
  out.positions.push_back(p);
  out.radii.push_back(radius);
  out.weights.push_back(weight);
  out.extents.push_back(extent);
  if (a.normals) {
    std::int16_t n[2];
    std::memcpy(n, r + 32, 4);
    out.normals.push_back(n[0] == kNoNormal ? glm::vec3(0.0f) : dataset::octDecode(n[0], n[1], 16));
  }
  if (a.colors) {
    Rgba8 c;
    std::memcpy(&c, r + 36, 4);
    out.colors.push_back(c);
  }
  if (a.scalars) out.scalars.push_back(scalar);
}

glm::dvec3 recordPosition(const std::uint8_t* r) {
  glm::dvec3 p;
  std::memcpy(&p, r, 24);
  return p;
}

// ---- Geometry helpers -------------------------------------------------------

Box3 emptyBox() {
  const double inf = std::numeric_limits<double>::infinity();
  return {glm::dvec3(inf), glm::dvec3(-inf)};
}

void grow(Box3& box, const glm::dvec3& p, double r) {
  box.min = glm::min(box.min, p - r);
  box.max = glm::max(box.max, p + r);
}

void grow(Box3& box, const Box3& other) {
  box.min = glm::min(box.min, other.min);
  box.max = glm::max(box.max, other.max);
}

// The cube of side equal to the box's largest extent, centred on it.
Box3 cubeAround(const Box3& box) {
  const glm::dvec3 c = box.center();
  const glm::dvec3 e = box.max - box.min;
  const double half = 0.5 * std::max({e.x, e.y, e.z});
  return {c - half, c + half};
}

Box3 octantOf(const Box3& cube, int k) {
  const glm::dvec3 c = cube.center();
  Box3 o = cube;
  for (int a = 0; a < 3; ++a) {
    if (k & (4 >> a)) {
      o.min[a] = c[a];
    } else {
      o.max[a] = c[a];
    }
  }
  return o;
}

float largestExtent(const PointSet& s) {
  float e = 0.0f;
  for (float x : s.extents) e = std::max(e, x);
  return e;
}

class PointBuilder {
 public:
  PointBuilder(const PointBuildOptions& options, PointBuildSummary& summary, const PointProgressFn& progress)
      : options_(options), summary_(summary), progress_(progress) {
    capacity_ = std::max<std::uint64_t>(options.memory_bytes / kBuildBytesPerPoint, 4ull * options.leaf_points);
    threads_ =
        options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    summary_.threads = threads_;
  }

  bool run(PointSource& source, std::string& error) {
    const auto start = Clock::now();
    summary_.input = source.description();
    attributes_ = {source.hasNormals(), source.hasColors(), source.hasScalars()};
    summary_.scattered =
        options_.splats == SplatKind::kAuto ? !source.surfaceSamples() : options_.splats == SplatKind::kScattered;
    summary_.scalar_name = source.scalarName();
    rule_ = summary_.scattered ? RadiusRule::kScattered : RadiusRule::kSurface;

    std::string spill_path = options_.spill_dir;
    if (spill_path.empty()) spill_path = options_.output_dir + ".spill-" + std::to_string(::getpid());
    if (!spill_.create(spill_path, options_.spill_dir.empty(), error)) return false;

    CellFile root;
    if (!readSource(source, root, error)) return false;
    summary_.read_seconds = std::chrono::duration<double>(Clock::now() - start).count();
    if (root.count == 0) {
      error = summary_.input + ": no points to build";
      return false;
    }

    dataset::WriterOptions wo;
    wo.points = true;
    wo.has_normals = attributes_.normals;
    wo.has_colors = attributes_.colors;
    wo.has_scalars = attributes_.scalars;
    wo.scattered = summary_.scattered;
    wo.scalar_name = summary_.scalar_name;
    wo.compress = options_.compress;
    wo.zstd_level = options_.zstd_level;
    wo.overwrite = options_.overwrite;
    wo.build_options = {{"reference_radius_m", reference_radius_},
                        {"leaf_points", options_.leaf_points},
                        {"memory_bytes", options_.memory_bytes},
                        {"splats", summary_.scattered ? "scattered" : "surface"},
                        {"input", summary_.input}};
    if (!writer_.open(options_.output_dir, wo, error)) return false;
    payload_options_ = writer_.pointPayloadOptions();

    const auto build_start = Clock::now();
    Gathered gathered;
    root_cube_ = cubeAround(root.bounds);
    if (!buildCell(root, root_cube_, 0, kNoNode, gathered, error)) {
      writer_.abort();
      return false;
    }
    if (!writer_.finish(error)) return false;
    summary_.build_seconds = std::chrono::duration<double>(Clock::now() - build_start).count();
    summary_.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    return true;
  }

 private:
  struct CellFile {
    std::string path;
    std::uint64_t count = 0;
    Box3 bounds = emptyBox();  // of the positions
  };
  // What a built node offers its parent: its box (with its subtree's) and
  // the level its parent gathers.
  struct Gathered {
    Box3 box = emptyBox();
    PointSet points;
    float finest_error = 0.0f;  // its level 0's
  };

  bool cancelled(std::string& error) const {
    if (options_.cancel && options_.cancel->load(std::memory_order_relaxed)) {
      error = "interrupted";
      return true;
    }
    return false;
  }
  void report(const char* phase, std::uint64_t done, std::uint64_t total) {
    if (progress_) progress_(phase, done, total);
  }
  // Scattered data: every input point carries the same light (n-body
  // particles of equal mass), so its splat's brightness per area, its
  // weight, is (r_ref / r)^2; r_ref is the input's median radius (to 1/16
  // of an octave), or half the mean spacing of points spread evenly over
  // the bounds when the input has no radii. Surfaces: 1 (opaque splats take
  // no light from it).
  static int radiusBin(float r) {
    return std::clamp(static_cast<int>(std::floor(std::log2(r) * 16.0)) + 2048, 0, 4095);
  }
  double referenceRadius(const CellFile& root) const {
    std::uint64_t total = 0;
    for (std::uint64_t c : radius_histogram_) total += c;
    if (total > 0) {
      std::uint64_t seen = 0;
      for (int b = 0; b < 4096; ++b) {
        seen += radius_histogram_[b];
        if (2 * seen >= total) return std::exp2((b - 2048 + 0.5) / 16.0);
      }
    }
    const glm::dvec3 e = root.bounds.max - root.bounds.min;
    const double side = std::max({e.x, e.y, e.z, 1e-30});
    return 0.5 * side / std::cbrt(static_cast<double>(std::max<std::uint64_t>(root.count, 1)));
  }
  void setInputWeights(PointSet& points) const {
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (points.weights[i] != kInputWeight) continue;
      const double r = points.radii[i];
      points.weights[i] =
          rule_ == RadiusRule::kScattered && r > 0.0
              ? static_cast<float>(std::clamp(reference_radius_ * reference_radius_ / (r * r), 1e-4, 1e4))
              : 1.0f;
    }
  }

  std::string newSpillPath() { return spill_.path() + "/p" + std::to_string(next_spill_++) + ".spill"; }

  // ---- pass 1: the source into one spill file ----
  bool readSource(PointSource& source, CellFile& root, std::string& error) {
    builder::SpillWriter out;
    root.path = newSpillPath();
    if (!out.open(root.path, kSpillBufferBytes, error)) return false;
    PointBatch batch;
    std::vector<std::uint8_t> records;
    const std::uint64_t expected = source.expectedPoints();
    try {
      while (source.next(batch, kReadRecords)) {
        if (cancelled(error)) return false;
        records.resize(batch.size() * kRecordBytes);
        for (std::size_t i = 0; i < batch.size(); ++i) {
          encodeRecord(batch, i, records.data() + i * kRecordBytes);
          grow(root.bounds, batch.positions[i], 0.0);
          if (!batch.radii.empty() && batch.radii[i] > 0.0f) ++radius_histogram_[radiusBin(batch.radii[i])];
        }
        if (!out.append(records.data(), records.size(), error)) return false;
        root.count += batch.size();
        report("reading", source.progressDone(), expected);
      }
    } catch (const InputError& e) {
      error = e.what();
      return false;
    }
    summary_.points_read = root.count;
    reference_radius_ = referenceRadius(root);
    summary_.non_finite_dropped = source.report().non_finite_dropped;
    summary_.spill_bytes_written += root.count * kRecordBytes;
    return out.close(error);
  }

  // ---- pass 2: cells on disk ----
  bool buildCell(CellFile file, const Box3& cube, int depth, NodeId parent, Gathered& out, std::string& error) {
    if (cancelled(error)) return false;
    if (file.count > capacity_ && depth >= kMaxDepth) {
      if (!reduceCell(file, error)) return false;
    }
    if (file.count <= capacity_) return buildLoaded(file, cube, depth, parent, out, error);

    // Too large to load: one pass into the eight octants' files.
    ++summary_.disk_splits;
    std::array<CellFile, 8> children;
    {
      std::array<builder::SpillWriter, 8> writers;
      for (int k = 0; k < 8; ++k) children[k].path = newSpillPath();
      builder::SpillReader in;
      if (!in.open(file.path, kRecordBytes, error)) return false;
      std::vector<std::uint8_t> chunk;
      for (;;) {
        const long long got = in.read(chunk, kReadRecords, error);
        if (got < 0) return false;
        if (got == 0) break;
        for (long long i = 0; i < got; ++i) {
          const std::uint8_t* r = chunk.data() + i * kRecordBytes;
          const glm::dvec3 p = recordPosition(r);
          // The octant by the point's Morton code, as a loaded cell parts it.
          const int k = static_cast<int>((mortonCode(root_cube_, p) >> (3 * (kMaxDepth - 1 - depth))) & 7u);
          if (!writers[k].isOpen() && !writers[k].open(children[k].path, kSpillBufferBytes, error)) return false;
          if (!writers[k].append(r, kRecordBytes, error)) return false;
          ++children[k].count;
          grow(children[k].bounds, p, 0.0);
        }
        if (cancelled(error)) return false;
      }
      for (auto& w : writers) {
        if (w.isOpen() && !w.close(error)) return false;
      }
    }
    summary_.spill_bytes_written += file.count * kRecordBytes;
    std::filesystem::remove(file.path);
    const NodeId id = writer_.addNode(parent, cube);
    countNode(depth);
    std::vector<Gathered> gathered;
    for (int k = 0; k < 8; ++k) {
      if (children[k].count == 0) continue;
      Gathered g;
      if (!buildCell(children[k], octantOf(cube, k), depth + 1, id, g, error)) return false;
      gathered.push_back(std::move(g));
    }
    return finishInner(id, gathered, out, error);
  }

  // A cell at the depth cap too large to load: each chunk that fits is
  // clustered to an eighth of its size, until the cell fits.
  bool reduceCell(CellFile& file, std::string& error) {
    while (file.count > capacity_) {
      CellFile reduced;
      reduced.path = newSpillPath();
      builder::SpillWriter out;
      if (!out.open(reduced.path, kSpillBufferBytes, error)) return false;
      builder::SpillReader in;
      if (!in.open(file.path, kRecordBytes, error)) return false;
      std::vector<std::uint8_t> chunk;
      for (;;) {
        const long long got = in.read(chunk, static_cast<std::size_t>(capacity_ / 2), error);
        if (got < 0) return false;
        if (got == 0) break;
        PointSet points = decodeChunk(chunk.data(), static_cast<std::size_t>(got));
        sortByMorton(points, cubeAround(boundsOf(points)), nullptr);
        estimateRadii(points);
        setInputWeights(points);
        const PointSet merged =
            clusterPoints(points, std::max<std::size_t>(points.size() / 8, 1), rule_, nullptr, nullptr, kRuns);
        summary_.merged_at_cap += points.size() - merged.size();
        std::vector<std::uint8_t> records(merged.size() * kRecordBytes);
        PointBatch batch = toBatch(merged);
        for (std::size_t i = 0; i < merged.size(); ++i) {
          encodeRecord(batch, i, records.data() + i * kRecordBytes, merged.weights[i], merged.extents[i]);
        }
        if (!out.append(records.data(), records.size(), error)) return false;
        reduced.count += merged.size();
        for (const glm::dvec3& p : merged.positions) grow(reduced.bounds, p, 0.0);
      }
      if (!out.close(error)) return false;
      summary_.spill_bytes_written += reduced.count * kRecordBytes;
      std::filesystem::remove(file.path);
      if (reduced.count >= file.count) {
        error = "internal: a cell at the depth cap did not shrink";
        return false;
      }
      file = reduced;
    }
    return true;
  }

  PointSet decodeChunk(const std::uint8_t* data, std::size_t count) const {
    PointSet points;
    points.reserve(count, attributes_.normals, attributes_.colors, attributes_.scalars);
    for (std::size_t i = 0; i < count; ++i) decodeRecord(data + i * kRecordBytes, attributes_, points);
    return points;
  }

  static Box3 boundsOf(const PointSet& s) {
    Box3 b = emptyBox();
    for (const glm::dvec3& p : s.positions) grow(b, p, 0.0);
    return b;
  }

  // Representatives back into records (weights and extents beside).
  PointBatch toBatch(const PointSet& s) const {
    PointBatch b;
    b.positions = s.positions;
    b.radii = s.radii;
    if (attributes_.normals) b.normals = s.normals;
    if (attributes_.colors) b.colors = s.colors;
    if (attributes_.scalars) b.scalars = s.scalars;
    return b;
  }

  // ---- pass 3: a cell in memory ----
  // The cell's subtree is computed first, in parallel (computeSubtree), then
  // written in one order (writeSubtree): the dataset's bytes do not depend
  // on the threads.
  bool buildLoaded(const CellFile& file, const Box3& cube, int depth, NodeId parent, Gathered& out,
                   std::string& error) {
    ++summary_.cells_in_memory;
    PointSet points;
    {
      builder::SpillReader in;
      if (!in.open(file.path, kRecordBytes, error)) return false;
      std::vector<std::uint8_t> all(file.count * kRecordBytes);
      if (file.count > 0 && in.read(all.data(), file.count, error) != static_cast<long long>(file.count)) {
        if (error.empty()) error = file.path + ": short spill file";
        return false;
      }
      points = decodeChunk(all.data(), file.count);
    }
    std::filesystem::remove(file.path);
    std::vector<std::uint64_t> codes;
    sortByMorton(points, root_cube_, &codes);
    estimateRadii(points);
    setInputWeights(points);
    Built root;
    computeSubtree(points, codes, 0, points.size(), cube, depth, root);
    points = PointSet{};
    if (cancelled(error)) return false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!task_error_.empty()) {
        error = task_error_;
        return false;
      }
    }
    if (!writeSubtree(root, depth, parent, error)) return false;
    out.box = root.box;
    out.points = std::move(root.gather);
    out.finest_error = root.errors.empty() ? 0.0f : root.errors.front();
    return true;
  }

  // Sorts `points` by the Morton code of their position in `cube` at `bits`
  // bits per axis; `codes` (when given) receives the sorted codes.
  // The Morton code of `p` in `cube` at kMaxDepth bits per axis.
  static std::uint64_t mortonCode(const Box3& cube, const glm::dvec3& p) {
    const double side = cube.max.x - cube.min.x;
    const double cells = static_cast<double>(std::uint64_t{1} << kMaxDepth);
    std::uint64_t q[3];
    for (int a = 0; a < 3; ++a) {
      const double t = side > 0.0 ? (p[a] - cube.min[a]) / side * cells : 0.0;
      q[a] = static_cast<std::uint64_t>(std::clamp(t, 0.0, cells - 1.0));
    }
    return mortonCode3(q[0], q[1], q[2]);
  }

  void sortByMorton(PointSet& points, const Box3& cube, std::vector<std::uint64_t>* codes) const {
    const std::size_t n = points.size();
    std::vector<std::pair<std::uint64_t, std::uint32_t>> order(n);
    for (std::size_t i = 0; i < n; ++i)
      order[i] = {mortonCode(cube, points.positions[i]), static_cast<std::uint32_t>(i)};
    std::sort(order.begin(), order.end());
    PointSet sorted;
    sorted.reserve(n, points.hasNormals(), points.hasColors(), points.hasScalars());
    for (const auto& [code, i] : order) sorted.append(points, i);
    points = std::move(sorted);
    if (codes) {
      codes->resize(n);
      for (std::size_t k = 0; k < n; ++k) (*codes)[k] = order[k].first;
    }
  }

  // Points without a radius (0) get 0.75 x the distance to their 4th
  // nearest neighbour among the points around them in three Morton orders:
  // 8 either side in the set's own (points sorted so), 4 either side in two
  // over grids shifted by a third and by two thirds of the bounds' cube
  // along every axis (shifted sorting: each order misses neighbours only
  // where its curve jumps, and the three jump in other places). One order
  // alone left the points where the curve passes a cell that clips a
  // surface by a corner without near neighbours in their window: on a
  // scanned pair of shells of 10M points, 1221 discs over 10 times the
  // median radius, the largest 126 times (the inner shell's size; 5 and 14
  // times with the three orders). Where the distance is 0 (coincident
  // points), the median of the others.
  void estimateRadii(PointSet& points) {
    const std::size_t n = points.size();
    std::vector<std::size_t> missing;
    for (std::size_t i = 0; i < n; ++i) {
      if (!(points.radii[i] > 0.0f)) missing.push_back(i);
    }
    if (missing.empty()) return;
    summary_.radii_estimated += missing.size();
    // The 4 nearest found so far of each point without a radius, nearest first.
    constexpr int kNearest = 4;
    constexpr std::size_t kWindow = 8, kShiftedWindow = 4;
    constexpr std::uint32_t kNone = ~std::uint32_t{0};
    struct Nearest {
      std::array<float, kNearest> distance;
      std::array<std::uint32_t, kNearest> point;
    };
    std::vector<std::uint32_t> slot(n, kNone);
    std::vector<Nearest> nearest(missing.size());
    for (std::size_t k = 0; k < missing.size(); ++k) {
      slot[missing[k]] = static_cast<std::uint32_t>(k);
      nearest[k].distance.fill(std::numeric_limits<float>::infinity());
      nearest[k].point.fill(kNone);
    }
    const auto offer = [&](std::size_t i, std::size_t j) {
      if (i == j || slot[i] == kNone) return;
      Nearest& near = nearest[slot[i]];
      const float d = static_cast<float>(glm::length(points.positions[j] - points.positions[i]));
      if (!(d < near.distance[kNearest - 1])) return;
      for (int k = 0; k < kNearest; ++k) {
        if (near.point[k] == j) return;  // found by another order already
      }
      int at = kNearest - 1;
      for (; at > 0 && near.distance[at - 1] > d; --at) {
        near.distance[at] = near.distance[at - 1];
        near.point[at] = near.point[at - 1];
      }
      near.distance[at] = d;
      near.point[at] = static_cast<std::uint32_t>(j);
    };
    // The points in `order`, each offered the `window` either side of it,
    // in runs on the build's threads (a point's entry is written only at its
    // own place in the order, so the runs share nothing they write).
    const auto scan = [&](const auto& order, std::size_t window) {
      const auto run = [&](std::size_t begin, std::size_t end) {
        for (std::size_t t = begin; t < end; ++t) {
          const std::size_t lo = t >= window ? t - window : 0, hi = std::min(n, t + window + 1);
          for (std::size_t u = lo; u < hi; ++u) offer(order(t), order(u));
        }
      };
      const std::size_t runs = n < 65536 ? 1 : static_cast<std::size_t>(threads_);
      std::vector<std::thread> helpers;
      for (std::size_t r = 1; r < runs; ++r) helpers.emplace_back(run, n * r / runs, n * (r + 1) / runs);
      run(0, n / runs);
      for (std::thread& helper : helpers) helper.join();
    };
    scan([](std::size_t t) { return t; }, kWindow);
    // The shifted orders: keys of a Morton code over the high bits and the
    // point's index below it (so ties keep the set's order), radix sorted.
    const int index_bits = bitsFor(n - 1), axis_bits = std::min(21, (64 - index_bits) / 3);
    const Box3 cube = cubeAround(boundsOf(points));
    const double side = cube.max.x - cube.min.x, cells = static_cast<double>(std::uint64_t{1} << axis_bits);
    std::vector<std::uint64_t> keys(n), scratch;
    for (const double shift : {1.0 / 3.0, 2.0 / 3.0}) {
      for (std::size_t i = 0; i < n; ++i) {
        std::uint64_t q[3];
        for (int a = 0; a < 3; ++a) {
          // The shifted positions lie in a cube twice the side.
          const double t =
              side > 0.0 ? (points.positions[i][a] - cube.min[a] + shift * side) / (2.0 * side) * cells : 0.0;
          q[a] = static_cast<std::uint64_t>(std::clamp(t, 0.0, cells - 1.0));
        }
        keys[i] = mortonCode3(q[0], q[1], q[2]) << index_bits | i;
      }
      radixSort(keys, 3 * axis_bits + index_bits, scratch);
      const std::uint64_t mask = (std::uint64_t{1} << index_bits) - 1;
      scan([&](std::size_t t) { return static_cast<std::size_t>(keys[t] & mask); }, kShiftedWindow);
    }
    std::vector<float> found;
    for (std::size_t k = 0; k < missing.size(); ++k) {
      const Nearest& near = nearest[k];
      int count = 0;
      while (count < kNearest && near.point[count] != kNone) ++count;
      const float r = count > 0 ? 0.75f * near.distance[count - 1] : 0.0f;
      points.radii[missing[k]] = r;
      if (r > 0.0f) found.push_back(r);
    }
    float fallback = 1.0e-3f;
    if (!found.empty()) {
      std::nth_element(found.begin(), found.begin() + found.size() / 2, found.end());
      fallback = found[found.size() / 2];
    }
    for (std::size_t i : missing) {
      if (!(points.radii[i] > 0.0f)) points.radii[i] = fallback;
    }
  }

  // A node computed in memory and not yet written: its box, its encoded
  // levels with their errors, its children, and what its parent gathers.
  struct Built {
    Box3 box = emptyBox();
    std::vector<dataset::EncodedPayload> payloads;
    std::vector<float> errors;
    float scalar_min = 0.0f, scalar_max = 0.0f;
    bool has_scalars = false;
    std::vector<Built> children;
    PointSet gather;
    bool leaf = false;
    std::uint64_t merged = 0;  // points merged at the depth cap (leaves)
  };

  // The node of points [b, e) (sorted by their root-relative `codes`) whose
  // cell is `cube`, `depth` below the root. Children run on other threads
  // while fewer than the hardware's are busy.
  void computeSubtree(const PointSet& points, const std::vector<std::uint64_t>& codes, std::size_t b, std::size_t e,
                      const Box3& cube, int depth, Built& node) {
    std::string ignored;
    if (cancelled(ignored)) return;
    // A leaf: few enough points, the depth cap, or points that all share
    // one code (coincident at this precision: octants would not part them).
    if (e - b <= options_.leaf_points || depth >= kMaxDepth || codes[b] == codes[e - 1]) {
      PointSet leaf;
      leaf.reserve(e - b, points.hasNormals(), points.hasColors(), points.hasScalars());
      for (std::size_t i = b; i < e; ++i) leaf.append(points, i);
      const std::size_t most = 4 * static_cast<std::size_t>(options_.leaf_points);
      if (leaf.size() > most) {
        // The depth cap: only coincident (or nearly) points get here.
        PointSet merged = clusterPoints(leaf, most, rule_, nullptr, nullptr, kRuns);
        node.merged = leaf.size() - merged.size();
        leaf = std::move(merged);
      }
      node.leaf = true;
      makeLevels(std::move(leaf), node);
      return;
    }
    const int shift = 3 * (kMaxDepth - 1 - depth);
    std::vector<std::pair<std::size_t, std::size_t>> ranges;
    std::vector<Box3> cubes;
    for (std::size_t start = b; start < e;) {
      // Codes are sorted: each octant of this node is a contiguous run.
      const std::uint64_t k = (codes[start] >> shift) & 7u;
      std::size_t end = start;
      while (end < e && ((codes[end] >> shift) & 7u) == k) ++end;
      ranges.emplace_back(start, end);
      cubes.push_back(octantOf(cube, static_cast<int>(k)));
      start = end;
    }
    node.children.resize(ranges.size());
    std::vector<std::thread> helpers;
    for (std::size_t c = 0; c < ranges.size(); ++c) {
      auto task = [&, c] {
        computeSubtree(points, codes, ranges[c].first, ranges[c].second, cubes[c], depth + 1, node.children[c]);
      };
      const bool big = ranges[c].second - ranges[c].first > 2 * static_cast<std::size_t>(options_.leaf_points);
      if (big && c + 1 < ranges.size() && busy_.fetch_add(1) < threads_ - 1) {
        helpers.emplace_back([task, this] {
          task();
          busy_.fetch_sub(1);
        });
      } else {
        if (big && c + 1 < ranges.size()) busy_.fetch_sub(1);
        task();
      }
    }
    for (std::thread& t : helpers) t.join();
    PointSet all;
    std::size_t total = 0;
    for (const Built& child : node.children) total += child.gather.size();
    all.reserve(total, attributes_.normals, attributes_.colors, attributes_.scalars);
    Box3 box = emptyBox();
    float floor_error = 0.0f;
    for (Built& child : node.children) {
      grow(box, child.box);
      for (std::size_t i = 0; i < child.gather.size(); ++i) all.append(child.gather, i);
      child.gather = PointSet{};
      if (!child.errors.empty()) floor_error = std::max(floor_error, child.errors.front());
    }
    node.box = box;
    makeLevels(innerFinest(std::move(all)), node, floor_error);
  }

  // An inner node's finest level: what its children gathered, clustered to
  // a leaf's size only when there is more.
  PointSet innerFinest(PointSet gathered) const {
    if (gathered.size() <= options_.leaf_points) return gathered;
    return clusterPoints(gathered, options_.leaf_points, rule_, nullptr, nullptr, kRuns);
  }

  // The chain of `finest` (quarters), the node's box (grown from its
  // children's, in node.box), the encoded levels, and what its parent gathers.
  void makeLevels(PointSet finest, Built& node, float floor_error = 0.0f) {
    std::vector<PointSet> levels;
    levels.push_back(std::move(finest));
    while (levels.size() < dataset::kMaxLevels && levels.back().size() > kMinLevelPoints) {
      PointSet next = clusterPoints(levels.back(), levels.back().size() / 4, rule_, nullptr, nullptr, kRuns);
      if (next.size() * 5 > levels.back().size() * 4) break;  // coincident points: no progress
      levels.push_back(std::move(next));
    }
    for (const PointSet& level : levels) {
      for (std::size_t i = 0; i < level.size(); ++i) grow(node.box, level.positions[i], level.radii[i]);
      for (float v : level.scalars) {
        if (!node.has_scalars) node.scalar_min = node.scalar_max = v, node.has_scalars = true;
        node.scalar_min = std::min(node.scalar_min, v);
        node.scalar_max = std::max(node.scalar_max, v);
      }
    }
    float error_m = floor_error;
    for (const PointSet& level : levels) {
      error_m = std::max(error_m, largestExtent(level));
      const dataset::PointView view{level.positions.data(),
                                    level.size(),
                                    level.radii.data(),
                                    level.weights.data(),
                                    level.hasNormals() ? level.normals.data() : nullptr,
                                    level.hasColors() ? level.colors.data() : nullptr,
                                    level.hasScalars() ? level.scalars.data() : nullptr};
      dataset::EncodedPayload encoded;
      std::string why;
      if (!dataset::encodePointPayload(view, node.box, payload_options_, encoded, why)) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (task_error_.empty())
          task_error_ = "encoding a level of " + std::to_string(level.size()) + " points: " + why;
        return;
      }
      node.payloads.push_back(std::move(encoded));
      node.errors.push_back(error_m);
    }
    // The parent gathers the coarsest level that keeps a 32nd of a leaf:
    // eight children's fill about half a leaf, the parent's finest level.
    std::size_t pick = 0;
    for (std::size_t l = 1; l < levels.size(); ++l) {
      if (levels[l].size() * 32 >= options_.leaf_points) pick = l;
    }
    node.gather = std::move(levels[pick]);
  }

  // Writes `node` and its subtree under `parent`: nodes in pre-order, each
  // node's levels after its children's (as a node over cells on disk can
  // only be), so the packs are the same however the cells were loaded.
  bool writeSubtree(Built& node, int depth, NodeId parent, std::string& error) {
    const NodeId id = writer_.addNode(parent, node.box);
    countNode(depth);
    if (node.leaf) {
      ++summary_.leaves;
      summary_.points_stored += node.payloads.front().vertex_count;
      summary_.merged_at_cap += node.merged;
      report("building", summary_.points_stored, summary_.points_read);
    }
    for (Built& child : node.children) {
      if (!writeSubtree(child, depth + 1, id, error)) return false;
    }
    return writeLevels(id, node, error);
  }

  bool writeLevels(NodeId id, Built& node, std::string& error) {
    if (node.has_scalars) writer_.noteScalar(node.scalar_min), writer_.noteScalar(node.scalar_max);
    for (std::size_t l = 0; l < node.payloads.size(); ++l) {
      dataset::LevelStats stats;
      if (!writer_.addEncodedLevel(id, node.payloads[l], node.errors[l], error, &stats)) return false;
      summary_.payload_bytes += stats.payload_bytes;
      ++summary_.levels;
    }
    node.payloads.clear();
    return true;
  }

  // An inner node over cells built on disk: its levels from what its
  // children gathered, its box from theirs; written at once (its id was
  // given before its children's).
  bool finishInner(NodeId id, std::vector<Gathered>& children, Gathered& out, std::string& error) {
    PointSet all;
    std::size_t total = 0;
    for (const Gathered& g : children) total += g.points.size();
    all.reserve(total, attributes_.normals, attributes_.colors, attributes_.scalars);
    Built node;
    float floor_error = 0.0f;
    for (Gathered& g : children) {
      grow(node.box, g.box);
      for (std::size_t i = 0; i < g.points.size(); ++i) all.append(g.points, i);
      g.points = PointSet{};
      floor_error = std::max(floor_error, g.finest_error);
    }
    makeLevels(innerFinest(std::move(all)), node, floor_error);
    if (!task_error_.empty()) {
      error = task_error_;
      return false;
    }
    writer_.setNodeBox(id, node.box);
    if (!writeLevels(id, node, error)) return false;
    out.box = node.box;
    out.points = std::move(node.gather);
    out.finest_error = node.errors.empty() ? 0.0f : node.errors.front();
    return true;
  }

  void countNode(int depth) {
    ++summary_.nodes;
    summary_.depth = std::max(summary_.depth, depth);
  }

  const PointBuildOptions& options_;
  PointBuildSummary& summary_;
  const PointProgressFn& progress_;
  std::uint64_t capacity_ = 0;
  Attributes attributes_;
  Box3 root_cube_;
  std::vector<std::uint64_t> radius_histogram_ = std::vector<std::uint64_t>(4096, 0);
  double reference_radius_ = 1.0;
  RadiusRule rule_ = RadiusRule::kSurface;
  builder::TempDirectory spill_;
  std::uint64_t next_spill_ = 0;
  dataset::DatasetWriter writer_;
  dataset::PointPayloadOptions payload_options_;
  int threads_ = 1;
  std::atomic<int> busy_{0};  // helper threads of computeSubtree running
  std::mutex mutex_;
  std::string task_error_;  // the first failure of a computing thread
};

}  // namespace

bool buildPointDataset(PointSource& source, const PointBuildOptions& options, PointBuildSummary& summary,
                       const PointProgressFn& progress, std::string& error) {
  if (options.leaf_points < 64 || options.leaf_points > dataset::kMaxLevelVertices / 4) {
    error = "leaf points " + std::to_string(options.leaf_points) + " outside 64.." +
            std::to_string(dataset::kMaxLevelVertices / 4);
    return false;
  }
  summary = PointBuildSummary{};
  PointBuilder builder(options, summary, progress);
  return builder.run(source, error);
}

}  // namespace tessera::points
