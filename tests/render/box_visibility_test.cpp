// Box visibility tests for cPLP (EGL surfaceless, llvmpipe): occlusion
// queries and the flag-writing draw give the same answers, which are the
// truth on constructed scenes (a box behind a wall is occluded, one peeking
// past its edge is visible, one straddling the near plane or holding the eye
// is visible without a test) and never miss a visible box on random scenes,
// where the truth is whether drawing the box changes the image.
// Each test skips (GTEST_SKIP) when no OpenGL 4.5 core context can be made.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "common/camera.h"
#include "dataset/payload_codec.h"
#include "render/box_visibility.h"
#include "render/node_renderer.h"
#include "render/scene_renderer.h"
#include "tests/render/render_test_util.h"

namespace tessera {
namespace {

using dataset::NodeGeometry;

std::shared_ptr<NodeGeometry> geometryOf(const Mesh& mesh, const glm::dvec3& origin) {
  auto g = std::make_shared<NodeGeometry>();
  for (const glm::dvec3& p : mesh.positions) g->positions.push_back(glm::vec3(p - origin));
  for (const glm::vec3& n : mesh.normals) g->normals.push_back(dataset::packNormal2101010(n));
  g->colors = mesh.colors;
  g->indices = mesh.indices;
  return g;
}

Box3 box(glm::dvec3 lo, glm::dvec3 hi) {
  Box3 b;
  b.min = lo;
  b.max = hi;
  return b;
}

class BoxVisibilityTest : public test::GlTest {
 protected:
  // Draws `mesh` as one node at `origin` into a fresh renderer.
  void drawScene(const Mesh& mesh, const glm::dvec3& origin, const Camera& camera, const Frustum& frustum) {
    renderer_ = std::make_unique<NodeRenderer>();
    std::string error;
    ASSERT_TRUE(renderer_->init(kWidth, kHeight, {16u << 20, 0}, error)) << error;
    ASSERT_EQ(renderer_->upload({0, 0}, origin, geometryOf(mesh, origin)), UploadResult::kQueued);
    renderer_->pumpUploads();
    renderer_->beginFrame(camera, frustum);
    const NodeKey key{0, 0};
    ASSERT_EQ(renderer_->draw({&key, 1}).levels_drawn, 1u);
    ASSERT_TRUE(tester_.init(error)) << error;
  }

  std::vector<std::uint8_t> test(BoxTestMethod method, const Camera& camera, const Frustum& frustum,
                                 const std::vector<Box3>& boxes, BoxTestStats* stats = nullptr) {
    const auto ticket = tester_.submit(method, renderer_->target(), camera, frustum, boxes, stats);
    std::vector<std::uint8_t> visible;
    tester_.wait(ticket, visible);
    EXPECT_EQ(visible.size(), boxes.size());
    return visible;
  }

  static constexpr int kWidth = 128, kHeight = 96;
  std::unique_ptr<NodeRenderer> renderer_;
  BoxVisibilityTester tester_;
};

std::string bits(const std::vector<std::uint8_t>& v) {
  std::string s;
  for (std::uint8_t b : v) s += b ? '1' : '0';
  return s;
}

TEST_F(BoxVisibilityTest, ConstructedCasesGiveTheTruthByBothMethods) {
  // A 4 m x 4 m wall 10 m ahead; its right edge is at x/|z| = 0.2 while the
  // view reaches 0.62.
  Mesh wall;
  test::addQuadZ(wall, {0.0, 0.0, -10.0}, 2.0, 2.0, {200, 200, 200, 255});
  const Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0);
  const Frustum frustum = test::symmetricFrustum(camera, double(kWidth) / kHeight);
  drawScene(wall, {0.0, 0.0, -10.0}, camera, frustum);
  const RgbImage before = renderer_->readback();

  const std::vector<Box3> boxes = {
      box({-0.5, -0.5, -14.0}, {0.5, 0.5, -12.0}),    // 0 behind the wall
      box({1.9, -0.5, -12.0}, {3.0, 0.5, -11.0}),     // 1 peeks past the right edge
      box({-0.3, -0.3, -6.0}, {0.3, 0.3, -5.0}),      // 2 in front of the wall
      box({0.01, -0.05, -0.3}, {0.05, 0.05, -0.05}),  // 3 straddles the near plane
      box({-1.0, -1.0, -1.0}, {1.0, 1.0, 1.0}),       // 4 holds the eye
      box({-1.0, -1.0, 5.0}, {1.0, 1.0, 6.0}),        // 5 behind the camera
      box({1.5, 1.5, -20.0}, {1.9, 1.9, -15.0}),      // 6 behind the wall, near its corner
      box({-1.0, -1.0, -12.0}, {1.0, 1.0, -10.0}),    // 7 front face on the wall: a tie, kept
      box({-1.0, -1.0, -10.0}, {1.0, 1.0, -9.5}),     // 8 back face on the wall
      box({30.0, -0.5, -12.0}, {31.0, 0.5, -11.0}),   // 9 right of the tile
      box({1.0, -0.2, -10.5}, {1.99, 0.2, -10.1}),    // 10 hidden just inside the right edge
  };
  const std::string truth = "01111001100";
  BoxTestStats stats;
  const auto queries = test(BoxTestMethod::kOcclusionQueries, camera, frustum, boxes, &stats);
  EXPECT_EQ(bits(queries), truth);
  EXPECT_EQ(stats.boxes, boxes.size());
  EXPECT_EQ(stats.visible_untested, 2u);  // 3 and 4
  EXPECT_EQ(stats.outside_frustum, 2u);   // 5 and 9
  EXPECT_EQ(stats.drawn, boxes.size() - 4);
  const auto flags = test(BoxTestMethod::kFlagDraw, camera, frustum, boxes);
  EXPECT_EQ(bits(flags), truth);

  // The tests left colour and depth alone: the wall still hides box 0 and
  // the image is unchanged.
  EXPECT_EQ(test::difference(before, renderer_->readback()).pixels_over(0), 0);
  EXPECT_EQ(bits(test(BoxTestMethod::kFlagDraw, camera, frustum, {boxes[0]})), "0");

  // A tile that shows only x/|z| >= 0.155 of the view: box 1 peeks into it
  // past the wall's edge, box 2 (|x/z| <= 0.06) is outside it.
  Frustum right = frustum;
  right.left = frustum.right * 0.25;
  drawScene(wall, {0.0, 0.0, -10.0}, camera, right);
  for (const BoxTestMethod method : {BoxTestMethod::kOcclusionQueries, BoxTestMethod::kFlagDraw}) {
    EXPECT_EQ(bits(test(method, camera, right, {boxes[1], boxes[2]})), "10") << boxTestMethodName(method);
  }
}

TEST_F(BoxVisibilityTest, BatchesStayInFlightAndAreCollectedWithoutBlocking) {
  Mesh wall;
  test::addQuadZ(wall, {0.0, 0.0, -10.0}, 2.0, 2.0, {200, 200, 200, 255});
  const Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0);
  const Frustum frustum = test::symmetricFrustum(camera, double(kWidth) / kHeight);
  drawScene(wall, {0.0, 0.0, -10.0}, camera, frustum);
  const std::vector<Box3> hidden = {box({-0.5, -0.5, -14.0}, {0.5, 0.5, -12.0})};
  const std::vector<Box3> shown = {box({-0.3, -0.3, -6.0}, {0.3, 0.3, -5.0}), box({-1.0, -1.0, 5.0}, {1.0, 1.0, 6.0})};
  const auto a = tester_.submit(BoxTestMethod::kFlagDraw, renderer_->target(), camera, frustum, hidden);
  const auto b = tester_.submit(BoxTestMethod::kOcclusionQueries, renderer_->target(), camera, frustum, shown);
  const auto c = tester_.submit(BoxTestMethod::kFlagDraw, renderer_->target(), camera, frustum, shown);
  EXPECT_EQ(tester_.batchesInFlight(), 3u);
  std::vector<std::uint8_t> va, vb, vc;
  bool done_b = false, done_c = false;
  for (int spins = 0; !(done_b && done_c) && spins < 10'000'000; ++spins) {
    done_b = done_b || tester_.poll(b, vb);
    done_c = done_c || tester_.poll(c, vc);
  }
  ASSERT_TRUE(done_b && done_c);
  tester_.wait(a, va);
  EXPECT_EQ(bits(va), "0");
  EXPECT_EQ(bits(vb), "10");
  EXPECT_EQ(bits(vc), "10");
  EXPECT_EQ(tester_.batchesInFlight(), 0u);
  // An empty batch and one decided wholly on the CPU are ready at once.
  EXPECT_TRUE(tester_.poll(tester_.submit(BoxTestMethod::kFlagDraw, renderer_->target(), camera, frustum, {}), va));
  EXPECT_TRUE(va.empty());
}

// Deterministic pseudo-random numbers in [0, 1).
struct Lcg {
  std::uint64_t state;
  double next() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  }
  double in(double lo, double hi) { return lo + (hi - lo) * next(); }
};

TEST_F(BoxVisibilityTest, RandomScenesNeverHideAVisibleBoxAndBothMethodsAgree) {
  Lcg rng{12345};
  int visible_total = 0, hidden_total = 0, positives_without_pixels = 0;
  for (int scene_index = 0; scene_index < 3; ++scene_index) {
    Mesh scene;
    for (int i = 0; i < 12; ++i) {
      const double z = rng.in(-30.0, -6.0);
      test::addQuadZ(scene, {rng.in(-6.0, 6.0), rng.in(-4.0, 4.0), z}, rng.in(0.5, 4.0), rng.in(0.5, 4.0),
                     {60, static_cast<std::uint8_t>(100 + 10 * i), 60, 255});
    }
    Camera camera = lookAt({rng.in(-1.0, 1.0), rng.in(-1.0, 1.0), 0.0}, {0.0, 0.0, -20.0}, {0.0, 1.0, 0.0},
                           50.0 * test::kPi / 180.0);
    camera.near_m = 0.1;
    camera.far_m = 200.0;
    const Frustum frustum = test::symmetricFrustum(camera, double(kWidth) / kHeight);
    drawScene(scene, {0.0, 0.0, -18.0}, camera, frustum);
    std::vector<Box3> boxes;
    for (int i = 0; i < 60; ++i) {
      const glm::dvec3 lo(rng.in(-8.0, 8.0), rng.in(-6.0, 6.0), rng.in(-40.0, -3.0));
      boxes.push_back(box(lo, lo + glm::dvec3(rng.in(0.05, 1.5), rng.in(0.05, 1.5), rng.in(0.05, 1.5))));
    }
    const auto queries = test(BoxTestMethod::kOcclusionQueries, camera, frustum, boxes);
    const auto flags = test(BoxTestMethod::kFlagDraw, camera, frustum, boxes);
    EXPECT_EQ(bits(queries), bits(flags)) << "scene " << scene_index;

    // Truth: does the box (magenta) show in the in-memory image? A pixel of
    // the box is one that changed and is less green than red and blue, which
    // no quad of the scene is. A changed pixel alone is not enough: adding
    // the box to the mesh can move a scene pixel by one step of rounding
    // (a clang build changed (59,108,59) to (59,109,59) for a box that the
    // frustum test rightly found outside).
    SceneRenderer reference;
    std::string error;
    ASSERT_TRUE(reference.init(kWidth, kHeight, error)) << error;
    reference.setMesh(scene);
    reference.draw(camera, frustum);
    const RgbImage without = reference.readback();
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      Mesh with = scene;
      test::addBox(with, boxes[i].min, boxes[i].max, {255, 0, 255, 255});
      reference.setMesh(with);
      reference.draw(camera, frustum);
      const RgbImage with_box = reference.readback();
      bool truly_visible = false;
      for (int y = 0; y < with_box.height && !truly_visible; ++y) {
        const std::uint8_t* a = without.row(y);
        const std::uint8_t* b = with_box.row(y);
        for (int x = 0; x < with_box.width && !truly_visible; ++x, a += 3, b += 3) {
          truly_visible = (a[0] != b[0] || a[1] != b[1] || a[2] != b[2]) && b[1] < b[0] && b[1] < b[2];
        }
      }
      if (truly_visible) {
        EXPECT_TRUE(flags[i]) << "scene " << scene_index << " box " << i << " has pixels but was reported hidden";
      }
      positives_without_pixels += !truly_visible && flags[i];
      visible_total += truly_visible;
      hidden_total += !truly_visible;
    }
  }
  std::printf("random boxes: %d visible, %d hidden; %d reported visible without a pixel (conservative margin)\n",
              visible_total, hidden_total, positives_without_pixels);
  // The scenes exercise both answers, and the margin is thin.
  EXPECT_GT(visible_total, 20);
  EXPECT_GT(hidden_total, 20);
  EXPECT_LE(positives_without_pixels, (visible_total + hidden_total) / 20);
}

}  // namespace
}  // namespace tessera
