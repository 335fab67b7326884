// The selector on a real dataset: a generated plant built by the builder
// library (levels of detail, HLOD, measured visibility coefficients and
// normal cones), read back by the untrusted DatasetReader, drawn on a 2x2
// wall of 1280x1024 tiles from several cameras. Checks the on-screen error of
// every drawn node against the stored errors, seam agreement between tiles,
// the budget, and that every leaf the normal-cone test culls has no
// triangle turned to the eye.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "common/crease_normals.h"
#include "dataset/dataset_reader.h"
#include "input/plant_generator.h"
#include "selection/normal_cone.h"
#include "selection/selector.h"

namespace tessera::selection {
namespace {

namespace fs = std::filesystem;

class PlantDataset : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("tessera_selection_plant_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    PlantOptions po;
    po.target_triangles = 60000;
    po.seed = 5;
    builder::MeshTriangleSource source(generatePlant(po), "plant:60000:5");
    builder::BuildOptions o;
    o.output_dir = dir_->string();
    o.max_triangles_per_leaf = 2000;
    o.memory_bytes = 512u << 20;
    std::string error;
    built_ = builder::buildDataset(source, o, *summary_, error);
    build_error_ = new std::string(error);
    reader_ = new dataset::DatasetReader();
    if (built_) built_ = reader_->open(dir_->string(), *build_error_);
    // A one-sided wavy sheet facing +z: narrow normal cones.
    terrain_reader_ = new dataset::DatasetReader();
    if (built_) {
      builder::MeshTriangleSource sheet(terrainMesh(), "wavy sheet");
      o.output_dir = (*dir_ / "terrain").string();
      built_ = builder::buildDataset(sheet, o, *terrain_summary_, *build_error_) &&
               terrain_reader_->open(o.output_dir, *build_error_);
    }
  }

  static Mesh terrainMesh() {
    Mesh m;
    const int n = 150;
    for (int j = 0; j <= n; ++j) {
      for (int i = 0; i <= n; ++i) {
        const double x = -50.0 + 100.0 * i / n, y = -50.0 + 100.0 * j / n;
        m.positions.push_back({x, y, 0.5 * std::sin(x / 7) * std::cos(y / 5)});
      }
    }
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const std::uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
        m.indices.insert(m.indices.end(), {a, b, c, a, c, d});  // counter-clockwise seen from +z
      }
    }
    applyCreaseNormals(m);
    return m;
  }
  static void TearDownTestSuite() {
    delete reader_;
    delete terrain_reader_;
    fs::remove_all(*dir_);
    delete dir_;
    delete build_error_;
  }
  void SetUp() override { ASSERT_TRUE(built_) << *build_error_; }

  static const dataset::Hierarchy& h() { return reader_->hierarchy(); }

  static inline fs::path* dir_ = nullptr;
  static inline bool built_ = false;
  static inline std::string* build_error_ = nullptr;
  static inline builder::BuildSummary* summary_ = new builder::BuildSummary();
  static inline dataset::DatasetReader* reader_ = nullptr;
  static inline builder::BuildSummary* terrain_summary_ = new builder::BuildSummary();
  static inline dataset::DatasetReader* terrain_reader_ = nullptr;
};

WallConfig wall2x2() {
  WallConfig w;
  w.bottom_right_m = {2.5, 0, 0};
  w.top_left_m = {0, 2.0, 0};
  w.columns = w.rows = 2;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) w.tiles.push_back({c, r, r * 2 + c, {}});
  return w;
}

// Outside, above, at the edge and inside the plant (z up).
std::vector<Camera> plantCameras() {
  std::vector<Camera> out;
  const glm::dvec3 eyes[][2] = {{{0, -260, 80}, {0, 0, 10}},
                                {{150, 120, 60}, {0, 0, 0}},
                                {{-95, -30, 8}, {20, 10, 12}},
                                {{5, 2, 6}, {60, 40, 4}}};
  for (const auto& e : eyes) {
    Camera c = lookAt(e[0], e[1], {0, 0, 1}, 0.9);
    c.near_m = 0.1;
    c.far_m = 2000;
    out.push_back(c);
  }
  return out;
}

double distanceTo(const Box3& b, const glm::dvec3& e) {
  const glm::dvec3 lo = b.min - e, hi = e - b.max;
  const glm::dvec3 g(std::max({lo.x, hi.x, 0.0}), std::max({lo.y, hi.y, 0.0}), std::max({lo.z, hi.z, 0.0}));
  return glm::length(g);
}

TEST_F(PlantDataset, DrawnErrorsAreUnderTheThresholdAndTilesAgree) {
  const WallConfig wall = wall2x2();
  std::size_t drawn_total = 0, seam_checked = 0;
  for (const Camera& cam : plantCameras()) {
    const double ppr = wall.wallHeightPx() / (2.0 * std::tan(cam.fov_y_rad / 2));
    SelectionSettings s;
    s.threshold_px = 2.0;
    std::vector<std::map<std::uint32_t, int>> tiles(4);
    std::vector<FrustumCuller> cullers;
    for (int t = 0; t < 4; ++t) {
      const SelectionView v = tileView(wall, cam, t);
      cullers.emplace_back(cam, v.frustum);
      Selector sel(h());
      sel.begin(v, s);
      for (const DrawItem& d : sel.draws()) {
        const dataset::NodeRecord& n = h().nodes[d.node];
        const double px = n.levels[d.level].error_m * ppr / std::max(distanceTo(n.box, cam.position), cam.near_m);
        if (n.child_count > 0 || d.level > 0) {
          EXPECT_LE(px, s.threshold_px) << "node " << d.node;
        }
        tiles[t][d.node] = d.level;
      }
      drawn_total += sel.draws().size();
    }
    for (int a = 0; a < 4; ++a) {
      for (int b = 0; b < 4; ++b) {
        if (a == b) continue;
        for (const auto& [node, level] : tiles[a]) {
          if (cullers[b].classify(h().nodes[node].box) == BoxFrustum::kOutside) continue;
          ++seam_checked;
          const auto it = tiles[b].find(node);
          ASSERT_NE(it, tiles[b].end()) << "tile " << b << " lacks node " << node << " drawn by tile " << a;
          EXPECT_EQ(it->second, level) << "node " << node;
        }
      }
    }
  }
  EXPECT_GT(drawn_total, 50u);
  EXPECT_GT(seam_checked, 20u);
}

TEST_F(PlantDataset, BudgetHoldsAndLodCutsTriangles) {
  const WallConfig wall = wall2x2();
  const Camera cam = plantCameras()[0];
  Selector sel(h());
  SelectionSettings s;
  s.lod = false;
  sel.begin(wallView(wall, cam), s);
  const std::uint64_t finest = sel.stats().triangles_wanted;
  s.lod = true;
  s.threshold_px = 4.0;
  sel.begin(wallView(wall, cam), s);
  const std::uint64_t lod = sel.stats().triangles_wanted;
  EXPECT_LT(lod, finest);
  s.triangle_budget = lod / 3;
  sel.begin(wallView(wall, cam), s);
  EXPECT_LE(sel.stats().triangles_wanted, s.triangle_budget);
  EXPECT_TRUE(sel.stats().budget_reached);
  std::printf("plant %zu nodes: finest %llu triangles, LOD at 4 px %llu, budget %llu -> %llu in %zu draws (%.3f ms)\n",
              h().nodes.size(), static_cast<unsigned long long>(finest), static_cast<unsigned long long>(lod),
              static_cast<unsigned long long>(s.triangle_budget),
              static_cast<unsigned long long>(sel.stats().triangles_wanted), sel.draws().size(), sel.stats().select_ms);
}

// Leaves of `h` that coneFacesAway() culls from `eye`; each culled leaf's
// finest triangles must all face away (area-weighted normal from the decoded
// positions). Returns the number of culled leaves.
std::size_t checkConeCulls(const dataset::DatasetReader& reader, const glm::dvec3& eye, std::size_t& faces) {
  const dataset::Hierarchy& h = reader.hierarchy();
  std::size_t culled = 0;
  for (std::uint32_t i = 0; i < h.nodes.size(); ++i) {
    const dataset::NodeRecord& n = h.nodes[i];
    if (n.child_count != 0 || n.level_count == 0) continue;
    if (!coneFacesAway(n.box, n.cone_axis, n.cone_cos, eye)) continue;
    ++culled;
    dataset::NodeGeometry g;
    std::string error;
    EXPECT_TRUE(reader.loadLevel(i, 0, g, error)) << error;
    for (std::size_t t = 0; t + 2 < g.indices.size(); t += 3) {
      const glm::dvec3 a = n.origin + glm::dvec3(g.positions[g.indices[t]]);
      const glm::dvec3 b = n.origin + glm::dvec3(g.positions[g.indices[t + 1]]);
      const glm::dvec3 c = n.origin + glm::dvec3(g.positions[g.indices[t + 2]]);
      const glm::dvec3 normal = glm::cross(b - a, c - a);
      if (glm::length(normal) < 1e-6) continue;  // degenerate after quantization
      ++faces;
      EXPECT_GE(glm::dot(normal, a - eye), 0.0) << "leaf " << i << " triangle " << t / 3;
    }
  }
  return culled;
}

TEST_F(PlantDataset, ConeCulledLeavesHaveNoFaceTurnedToTheEye) {
  if (terrain_summary_->visibility_leaves == 0) {
    GTEST_SKIP() << "the builder measured no normal cones here: " << terrain_summary_->visibility_note;
  }
  std::size_t faces = 0;
  // From below, the sheet shows only its back.
  const std::size_t below = checkConeCulls(*terrain_reader_, {3, -4, -30}, faces);
  // From above, never.
  EXPECT_EQ(checkConeCulls(*terrain_reader_, {3, -4, 30}, faces), 0u);
  // The plant's pipes face every way: its leaves keep wide cones.
  std::size_t plant = 0;
  for (const Camera& cam : plantCameras()) plant += checkConeCulls(*reader_, cam.position, faces);
  const std::size_t leaves =
      std::count_if(terrain_reader_->hierarchy().nodes.begin(), terrain_reader_->hierarchy().nodes.end(),
                    [](const dataset::NodeRecord& n) { return n.child_count == 0; });
  EXPECT_GT(below, leaves / 2);
  std::printf("sheet: %zu of %zu leaves culled from below; plant: %zu over 4 cameras; %zu faces checked\n", below,
              leaves, plant, faces);

  // The selector drops them: from below with culling on, fewer draws.
  Camera cam = lookAt({3, -4, -30}, {0, 0, 0}, {0, 1, 0}, 0.9);
  SelectionView v = wallView(wall2x2(), cam);
  SelectionSettings s;
  s.visibility = VisibilityMode::kAll;
  s.lod = false;
  Selector sel(terrain_reader_->hierarchy());
  sel.begin(v, s);
  const std::size_t all = sel.draws().size();
  s.cone_culling = true;
  sel.begin(v, s);
  EXPECT_GT(sel.stats().culled_cone, 0u);
  EXPECT_LT(sel.draws().size(), all);
}

}  // namespace
}  // namespace tessera::selection
