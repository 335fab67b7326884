// The point-cloud builder (points/point_builder.h) end to end on generated
// and hand-written clouds: the dataset validates and holds every input
// point; flux is kept at every level of the root (seed 003 eq. 1, against
// the sum over the input); every input point lies within a level's stored
// error of one of its splats; the same bytes whatever the threads and
// whether cells are split on disk; coincident points end in a capped leaf,
// counted; a failed build leaves nothing.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "dataset/dataset_reader.h"
#include "input/point_generators.h"
#include "input/point_source.h"
#include "points/point_builder.h"

namespace tessera::points {
namespace {

namespace fs = std::filesystem;

class Scratch {
 public:
  Scratch() {
    std::string pattern = (fs::temp_directory_path() / "tessera-points-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp");
    path_ = pattern;
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Every input point of `spec`.
PointBatch readAll(const std::string& spec) {
  auto source = openPointGenerator(spec);
  PointBatch all, part;
  while (source->next(part, 65536)) {
    all.positions.insert(all.positions.end(), part.positions.begin(), part.positions.end());
    all.radii.insert(all.radii.end(), part.radii.begin(), part.radii.end());
  }
  return all;
}

bool build(PointSource& source, const std::string& dir, PointBuildOptions options, PointBuildSummary& summary,
           std::string& error) {
  options.output_dir = dir;
  return buildPointDataset(source, options, summary, nullptr, error);
}

std::vector<char> bytesOf(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The files of a dataset directory and their bytes.
std::vector<std::pair<std::string, std::vector<char>>> filesOf(const std::string& dir) {
  std::vector<std::pair<std::string, std::vector<char>>> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().filename() == "dataset.json") continue;
    files.emplace_back(fs::relative(e.path(), dir).string(), bytesOf(e.path().string()));
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(PointBuilder, AClusteredCloudKeepsItsFluxAndEveryPointIsWithinTheStoredError) {
  Scratch scratch;
  const std::string spec = "points:clustered:60000:2";
  auto source = openPointGenerator(spec);
  PointBuildOptions options;
  options.leaf_points = 2048;
  PointBuildSummary summary;
  std::string error;
  ASSERT_TRUE(build(*source, scratch / "c.tess", options, summary, error)) << error;
  EXPECT_EQ(summary.points_read, 60000u);
  EXPECT_EQ(summary.points_stored, 60000u);
  EXPECT_TRUE(summary.scattered);
  EXPECT_EQ(summary.radii_estimated, 0u);
  EXPECT_GT(summary.leaves, 16u);

  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open(scratch / "c.tess", error)) << error;
  const dataset::Hierarchy& h = reader.hierarchy();
  ASSERT_TRUE(h.isPoints() && h.scattered() && h.hasScalars());
  EXPECT_EQ(h.total_triangles, 60000u);
  EXPECT_LT(h.scalar_min, h.scalar_max);

  // Every input point carries the same light: weight (r_ref / r)^2, r_ref
  // the median radius the build reports, within [1e-4, 1e4].
  const PointBatch input = readAll(spec);
  std::ifstream manifest(scratch / "c.tess/dataset.json");
  const double r_ref = nlohmann::json::parse(manifest)["build_options"]["reference_radius_m"].get<double>();
  std::vector<float> sorted = input.radii;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  EXPECT_NEAR(r_ref / sorted[sorted.size() / 2], 1.0, 0.05) << "the median radius, to 1/16 of an octave";
  double flux_in = 0.0;
  for (float r : input.radii) flux_in += double(r) * r * std::clamp(r_ref * r_ref / (double(r) * r), 1e-4, 1e4);
  const dataset::NodeRecord& root = h.nodes[0];
  ASSERT_GE(root.level_count, 2);
  const double step = (root.box.max.x - root.box.min.x) / 65535.0 * std::sqrt(3.0);
  for (std::uint32_t l = 0; l < root.level_count; ++l) {
    dataset::NodePoints level;
    ASSERT_TRUE(reader.loadPointLevel(0, l, level, error)) << error;
    double flux = 0.0;
    for (std::size_t i = 0; i < level.size(); ++i) flux += double(level.radii[i]) * level.radii[i] * level.weights[i];
    // Half floats: 11 significant bits a radius and a weight.
    EXPECT_NEAR(flux / flux_in, 1.0, 0.005) << "root level " << l;
    // Each input point lies within the level's error of one of its splats.
    const double allowed = root.levels[l].error_m + step;
    double worst = 0.0;
    for (std::size_t i = 0; i < input.size(); i += 7) {
      double nearest = 1e300;
      for (std::size_t j = 0; j < level.size(); ++j) {
        nearest = std::min(nearest, glm::length(glm::dvec3(level.positions[j]) + root.origin - input.positions[i]));
      }
      worst = std::max(worst, nearest);
    }
    EXPECT_LE(worst, allowed) << "root level " << l << " of " << level.size() << " points";
    EXPECT_GT(worst, 0.1 * allowed) << "a stored error far above what the level deviates is no use to the selection";
  }
  // The leaves' finest levels are the input points, each within the
  // quantization step of its box.
  std::size_t leaf_points = 0;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    if (h.nodes[n].child_count != 0) continue;
    EXPECT_EQ(h.nodes[n].levels[0].error_m, 0.0f);
    leaf_points += h.nodes[n].levels[0].vertex_count;
  }
  EXPECT_EQ(leaf_points, 60000u);
}

TEST(PointBuilder, TheSameBytesForAnyThreadsAndWhetherCellsSplitOnDisk) {
  Scratch scratch;
  PointBuildOptions options;
  options.leaf_points = 256;
  std::string error;
  PointBuildSummary one, three, disk;
  {
    auto s = openPointGenerator("points:clustered:20000:5");
    options.threads = 1;
    ASSERT_TRUE(build(*s, scratch / "one.tess", options, one, error)) << error;
  }
  {
    auto s = openPointGenerator("points:clustered:20000:5");
    options.threads = 3;
    ASSERT_TRUE(build(*s, scratch / "three.tess", options, three, error)) << error;
  }
  {
    auto s = openPointGenerator("points:clustered:20000:5");
    options.memory_bytes = 1;  // cells of 4 leaves at most: split on disk
    ASSERT_TRUE(build(*s, scratch / "disk.tess", options, disk, error)) << error;
  }
  EXPECT_EQ(one.disk_splits, 0u);
  EXPECT_GT(disk.disk_splits, 10u);
  EXPECT_GT(disk.cells_in_memory, 10u);
  const auto a = filesOf(scratch / "one.tess");
  EXPECT_EQ(a, filesOf(scratch / "three.tess"));
  EXPECT_EQ(a, filesOf(scratch / "disk.tess"));
  EXPECT_EQ(disk.points_stored, 20000u);
}

TEST(PointBuilder, ScannedPointsGetRadiiFromTheirNeighbours) {
  Scratch scratch;
  auto source = openPointGenerator("points:scanned:40000:1");
  PointBuildOptions options;
  options.leaf_points = 4096;
  PointBuildSummary summary;
  std::string error;
  ASSERT_TRUE(build(*source, scratch / "s.tess", options, summary, error)) << error;
  EXPECT_FALSE(summary.scattered);
  EXPECT_EQ(summary.radii_estimated, 40000u);
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open(scratch / "s.tess", error)) << error;
  const dataset::Hierarchy& h = reader.hierarchy();
  EXPECT_TRUE(h.isPoints() && !h.scattered() && h.hasNormals() && h.hasColors() && !h.hasScalars());
  // A scan of 40000 points over the plant's surface: the discs' total area is
  // of the order of the surface's (a disc a point, overlapping).
  double area = 0.0;
  std::size_t leaves = 0;
  for (std::uint32_t n = 0; n < h.nodes.size(); ++n) {
    if (h.nodes[n].child_count != 0) continue;
    dataset::NodePoints leaf;
    ASSERT_TRUE(reader.loadPointLevel(n, 0, leaf, error)) << error;
    for (float r : leaf.radii) area += 3.14159265 * double(r) * r;
    ++leaves;
  }
  // The ground alone is 200 m x 200 m.
  EXPECT_GT(area, 40000.0);
  EXPECT_LT(area, 40.0 * 40000.0);
  EXPECT_GT(leaves, 8u);
}

// A source of hand-made points, for what generators do not make.
class ListSource final : public PointSource {
 public:
  explicit ListSource(PointBatch points, std::size_t fail_after = ~std::size_t{0})
      : points_(std::move(points)), fail_after_(fail_after) {}
  bool next(PointBatch& out, std::size_t max_points) override {
    out.clear();
    if (done_ >= fail_after_) throw InputError("list.ply: byte 1234: file ends inside vertex 9 of 10 (truncated?)");
    const std::size_t end = std::min(points_.size(), done_ + std::min(max_points, std::size_t{1000}));
    for (; done_ < end; ++done_) {
      out.positions.push_back(points_.positions[done_]);
      out.radii.push_back(points_.radii[done_]);
    }
    return !out.positions.empty();
  }
  bool hasNormals() const override { return false; }
  bool hasColors() const override { return false; }
  bool hasRadii() const override { return true; }
  std::string scalarName() const override { return {}; }
  std::uint64_t expectedPoints() const override { return points_.size(); }
  std::uint64_t progressDone() const override { return done_; }
  const PointReport& report() const override { return report_; }
  std::string description() const override { return "list"; }
  bool surfaceSamples() const override { return false; }

 private:
  PointBatch points_;
  std::size_t fail_after_;
  std::size_t done_ = 0;
  PointReport report_;
};

TEST(PointBuilder, AMillionCoincidentPointsEndInOneCappedLeafAndAreCounted) {
  Scratch scratch;
  PointBatch points;
  points.positions.assign(1000000, glm::dvec3(1.0e6, 2.0, -3.0));
  points.radii.assign(1000000, 0.01f);
  for (int i = 0; i < 5000; ++i) {
    points.positions.emplace_back(1.0e6 + 10.0 * std::sin(i), 2.0 + 10.0 * std::cos(0.7 * i), -3.0 + 0.001 * i);
    points.radii.push_back(0.02f);
  }
  ListSource source(points);
  PointBuildOptions options;
  options.leaf_points = 1024;
  options.memory_bytes = 64ull << 20;  // 400k points a cell: the coincident ones are reduced on disk first
  PointBuildSummary summary;
  std::string error;
  ASSERT_TRUE(build(source, scratch / "one.tess", options, summary, error)) << error;
  EXPECT_EQ(summary.points_read, 1005000u);
  EXPECT_GT(summary.merged_at_cap, 990000u);
  EXPECT_EQ(summary.points_stored + summary.merged_at_cap, 1005000u);
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open(scratch / "one.tess", error)) << error;
  // The flux of the million is kept: the root's coarsest level carries it.
  const dataset::Hierarchy& h = reader.hierarchy();
  dataset::NodePoints coarsest;
  ASSERT_TRUE(reader.loadPointLevel(0, h.nodes[0].level_count - 1, coarsest, error)) << error;
  double flux = 0.0;
  for (std::size_t i = 0; i < coarsest.size(); ++i) {
    flux += double(coarsest.radii[i]) * coarsest.radii[i] * coarsest.weights[i];
  }
  // Weights (r_ref / r)^2 with r_ref the median radius (0.01 to 1/16 of an
  // octave): every point's flux is r_ref^2.
  std::ifstream manifest(scratch / "one.tess/dataset.json");
  const double r_ref = nlohmann::json::parse(manifest)["build_options"]["reference_radius_m"].get<double>();
  EXPECT_NEAR(r_ref / 0.01, 1.0, 0.05);
  EXPECT_NEAR(flux / (1005000 * r_ref * r_ref), 1.0, 0.01);
}

TEST(PointBuilder, AFailedBuildLeavesNoDatasetAndNoSpillFiles) {
  Scratch scratch;
  PointBatch points;
  for (int i = 0; i < 5000; ++i) {
    points.positions.emplace_back(i, 0.5 * i, 0.0);
    points.radii.push_back(0.1f);
  }
  ListSource source(points, 3000);
  PointBuildOptions options;
  PointBuildSummary summary;
  std::string error;
  EXPECT_FALSE(build(source, scratch / "bad.tess", options, summary, error));
  EXPECT_NE(error.find("list.ply: byte 1234: file ends inside vertex 9"), std::string::npos) << error;
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(scratch.path())) left.push_back(e.path().filename().string());
  EXPECT_TRUE(left.empty()) << left.front();
}

TEST(PointBuilder, RadiiFromNeighboursHaveNoOutliersAndTheViewFramesThePointsNotTheirClusters) {
  // 200000 points spread evenly over a unit sphere, without radii, as a
  // scan gives them. Each gets 0.75 x its 4th nearest neighbour's distance:
  // a median of 0.0062 m here, the largest 2.6 times that (measured). Found
  // in one Morton order alone, some points had no near neighbours in their
  // window: the largest 17.6 times the median, a disc 0.27 m across.
  Scratch scratch;
  PointBatch points;
  const std::size_t n = 200000;
  for (std::size_t i = 0; i < n; ++i) {
    // A Fibonacci sphere, each point nudged along it by a deterministic jitter.
    const double z = 1.0 - 2.0 * (static_cast<double>(i) + 0.5) / n;
    const double turn = 2.39996322972865332 * static_cast<double>(i) + 0.3 * std::sin(1.7 * static_cast<double>(i));
    const double r = std::sqrt(1.0 - z * z);
    points.positions.emplace_back(r * std::cos(turn), r * std::sin(turn), z);
    points.radii.push_back(0.0f);
  }
  ListSource source(points);
  PointBuildOptions options;
  options.leaf_points = 4096;
  PointBuildSummary summary;
  std::string error;
  ASSERT_TRUE(build(source, scratch / "sphere.tess", options, summary, error)) << error;
  EXPECT_EQ(summary.radii_estimated, n);
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open(scratch / "sphere.tess", error)) << error;
  const dataset::Hierarchy& h = reader.hierarchy();
  std::vector<float> radii;
  for (std::uint32_t k = 0; k < h.nodes.size(); ++k) {
    if (h.nodes[k].child_count != 0) continue;
    dataset::NodePoints leaf;
    ASSERT_TRUE(reader.loadPointLevel(k, 0, leaf, error)) << error;
    radii.insert(radii.end(), leaf.radii.begin(), leaf.radii.end());
  }
  ASSERT_EQ(radii.size(), n);
  std::sort(radii.begin(), radii.end());
  const double median = radii[n / 2], spacing = std::sqrt(4.0 * 3.14159265 / n);
  EXPECT_GT(median, 0.5 * spacing);
  EXPECT_LT(median, 2.0 * spacing);
  // One Morton order alone: the largest 17.6 times the median (measured).
  EXPECT_LT(radii.back(), 4.0 * median) << "largest " << radii.back() << ", median " << median;
  EXPECT_GT(radii.front(), 0.3 * median) << "smallest " << radii.front() << ", median " << median;
  // The view frames the points: the leaves' boxes, within their coarsest
  // splats of the unit sphere.
  const Box3 view = dataset::viewBounds(h);
  for (int a = 0; a < 3; ++a) {
    EXPECT_LT(view.max[a], 1.15);
    EXPECT_GT(view.min[a], -1.15);
    EXPECT_GE(view.max[a], 1.0 - 1e-3);
    EXPECT_LE(view.min[a], -1.0 + 1e-3);
  }
  // Not the root's box, which also holds the coarse levels' splats, each as
  // wide as the cluster it stands for: a root of [-5, 5]^3 over two leaves.
  dataset::Hierarchy made = h;
  made.nodes.resize(3);
  made.nodes[0].box = {glm::dvec3(-5.0), glm::dvec3(5.0)};
  made.nodes[0].child_count = 2;
  made.nodes[1].box = {glm::dvec3(-1.0), glm::dvec3(0.0, 0.5, 0.5)};
  made.nodes[2].box = {glm::dvec3(0.0, -0.5, -0.5), glm::dvec3(1.0)};
  for (const int k : {1, 2}) {
    made.nodes[k].child_count = 0;
    made.nodes[k].level_count = 1;
  }
  made.bounds = made.nodes[0].box;
  EXPECT_EQ(dataset::viewBounds(made).min, glm::dvec3(-1.0));
  EXPECT_EQ(dataset::viewBounds(made).max, glm::dvec3(1.0));
  made.flags = 0;  // triangles: the root's box
  EXPECT_EQ(dataset::viewBounds(made).max, glm::dvec3(5.0));
}

}  // namespace
}  // namespace tessera::points
