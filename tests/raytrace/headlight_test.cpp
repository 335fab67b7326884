// The tracer alone, against numbers worked out by hand from the shader's
// formula (render/gl_common.cpp): a large square facing the eye is lit
// kAmbient + (1 - kAmbient) * cos at its corners, a square whose normals lie
// across the view is lit by the ambient term alone, the sky is the
// framebuffer's clear colour, rows run top to bottom; then the tracer's own
// figures (rays, hits, back-face pixels, the BVH's bytes), images that do not
// depend on the threads or the packet width, and refused options. One test
// draws the analytic square with GL too, and skips without a GL context.
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "common/camera.h"
#include "common/image.h"
#include "common/mesh.h"
#include "raytrace/headlight.h"
#include "raytrace/mesh_tracer.h"
#include "render/scene_renderer.h"
#include "tests/render/render_test_util.h"

namespace tessera {
namespace {

using test::kPi;

constexpr Rgba8 kOrange{200, 100, 50, 255};

// The square's half size and distance: its corners are
// sqrt(d^2 + 2 (1.5 d)^2) = 2.345 d from the eye, at cos = 0.4264.
constexpr double kDistance = 4.0, kHalfSize = 1.5 * kDistance;

Mesh squareFacingTheEye(glm::vec3 normal = {0.0f, 0.0f, 1.0f}) {
  Mesh mesh;
  test::addQuadZ(mesh, {0.0, 0.0, -kDistance}, kHalfSize, kHalfSize, kOrange);
  for (glm::vec3& n : mesh.normals) n = normal;
  return mesh;
}

// The shader's colour of a vertex of colour `c` lit by `factor`, 8 bits.
int expected(int c, double factor) { return static_cast<int>(std::lround(c * factor)); }

double cornerFactor() {
  const double cosine = kDistance / std::sqrt(kDistance * kDistance + 2.0 * kHalfSize * kHalfSize);
  return 0.25 + 0.75 * cosine;
}

MeshTracer makeTracer(int w, int h, int threads = 2, int packet_width = 0) {
  MeshTracerOptions options;
  options.threads = threads;
  options.packet_width = packet_width;
  MeshTracer tracer(options);
  std::string error;
  EXPECT_TRUE(tracer.init(w, h, error)) << error;
  return tracer;
}

// Every pixel of `image` is (r, g, b); the first that is not, else none.
::testing::AssertionResult allPixelsAre(const RgbImage& image, int r, int g, int b) {
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = image.row(y) + 3 * x;
      if (p[0] != r || p[1] != g || p[2] != b) {
        return ::testing::AssertionFailure()
               << "pixel (" << x << ", " << y << ") is (" << int(p[0]) << ", " << int(p[1]) << ", " << int(p[2])
               << "), not (" << r << ", " << g << ", " << b << ")";
      }
    }
  }
  return ::testing::AssertionSuccess();
}

const Camera& eyeAtOrigin() {
  static const Camera camera = test::cameraLookingDownZ({0.0, 0.0, 0.0}, 0.1, 100.0, 60.0);
  return camera;
}

TEST(HeadlightTest, ALargeSquareFacingTheEyeHasTheShadersColour) {
  const double factor = cornerFactor();
  EXPECT_NEAR(factor, 0.5698, 1e-4);
  MeshTracer tracer = makeTracer(64, 48);
  std::string error;
  ASSERT_TRUE(tracer.setMesh(squareFacingTheEye(), error)) << error;
  const TraceStats stats = tracer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), 64.0 / 48.0));
  EXPECT_EQ(stats.rays, 64u * 48u);
  EXPECT_EQ(stats.hits, 64u * 48u);
  EXPECT_EQ(stats.back_face_pixels, 0u);
  // (114, 57, 28): 200, 100 and 50 times 0.5698.
  EXPECT_TRUE(allPixelsAre(tracer.image(), expected(200, factor), expected(100, factor), expected(50, factor)));
  std::printf("square facing the eye, corners at cos %.4f: every pixel (%d, %d, %d)\n", (factor - 0.25) / 0.75,
              expected(200, factor), expected(100, factor), expected(50, factor));
}

TEST(HeadlightTest, NormalsAcrossTheViewLeaveTheAmbientTerm) {
  MeshTracer tracer = makeTracer(32, 24);
  std::string error;
  ASSERT_TRUE(tracer.setMesh(squareFacingTheEye({1.0f, 0.0f, 0.0f}), error)) << error;
  tracer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), 32.0 / 24.0));
  // Not exactly across at the corners (they lie off the axis), but each
  // corner's |cos| is 1.5 d / 2.345 d along x: the factor is the same at all
  // four, 0.25 + 0.75 * 0.6396.
  const double cosine = kHalfSize / std::sqrt(kDistance * kDistance + 2.0 * kHalfSize * kHalfSize);
  const double factor = headlight::kAmbient + (1.0 - headlight::kAmbient) * cosine;
  EXPECT_TRUE(allPixelsAre(tracer.image(), expected(200, factor), expected(100, factor), expected(50, factor)));

  // A normal of zero length: the shader lights it at full colour.
  ASSERT_TRUE(tracer.setMesh(squareFacingTheEye({0.0f, 0.0f, 0.0f}), error)) << error;
  tracer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), 32.0 / 24.0));
  EXPECT_TRUE(allPixelsAre(tracer.image(), 200, 100, 50));
}

TEST(HeadlightTest, TheSkyIsTheFramebuffersClearColour) {
  MeshTracer tracer = makeTracer(16, 8);
  EXPECT_TRUE(allPixelsAre(tracer.image(), test::kSky[0], test::kSky[1], test::kSky[2])) << "before any draw";
  tracer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), 2.0));
  EXPECT_TRUE(allPixelsAre(tracer.image(), test::kSky[0], test::kSky[1], test::kSky[2])) << "without a mesh";
  std::string error;
  ASSERT_TRUE(tracer.setMesh(Mesh(), error)) << error;
  const TraceStats stats = tracer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), 2.0));
  EXPECT_EQ(stats.hits, 0u);
  EXPECT_TRUE(allPixelsAre(tracer.image(), test::kSky[0], test::kSky[1], test::kSky[2])) << "an empty mesh";
}

// A quad over the upper half of the view fills the image's first rows.
TEST(HeadlightTest, RowsRunTopToBottom) {
  const int w = 40, h = 30;
  Mesh mesh;
  test::addQuadZ(mesh, {0.0, 5.0, -kDistance}, 20.0, 5.0, kOrange);  // y from 0 to 10
  MeshTracer tracer = makeTracer(w, h);
  std::string error;
  ASSERT_TRUE(tracer.setMesh(mesh, error)) << error;
  tracer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), double(w) / h));
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* p = tracer.image().row(y) + 3 * (w / 2);
    EXPECT_EQ(p[0] != test::kSky[0], y < h / 2) << "row " << y;
  }
}

// A clockwise quad (a back face) in front of a counter-clockwise one.
TEST(TracerFiguresTest, BackFacePixelsAreCountedWhenDrawnAndWhenCulled) {
  Mesh mesh;
  test::addQuadZ(mesh, {0.0, 0.0, -8.0}, 20.0, 20.0, {90, 90, 90, 255});
  Mesh back;
  test::addQuadZ(back, {0.0, 0.0, -kDistance}, 1.0, 1.0, kOrange);
  for (std::size_t t = 0; t < back.indices.size(); t += 3) std::swap(back.indices[t + 1], back.indices[t + 2]);
  test::append(mesh, back);
  const int w = 64, h = 48;
  MeshTracer tracer = makeTracer(w, h);
  std::string error;
  ASSERT_TRUE(tracer.setMesh(mesh, error)) << error;
  const Frustum frustum = test::symmetricFrustum(eyeAtOrigin(), double(w) / h);
  const TraceStats drawn = tracer.draw(eyeAtOrigin(), frustum);
  const RgbImage drawn_image = tracer.image();
  tracer.setCullBackFaces(true);
  const TraceStats culled = tracer.draw(eyeAtOrigin(), frustum);
  // The quad covers 2 m of the 2 * 4 * tan(30 deg) = 4.62 m the view shows
  // vertically at its distance: about 21 of 48 rows, 21 * 64 / (4 / 3) wide.
  EXPECT_GT(drawn.back_face_pixels, 300u);
  EXPECT_LT(drawn.back_face_pixels, 600u);
  EXPECT_EQ(drawn.hits, std::uint64_t(w) * h);
  EXPECT_EQ(culled.back_face_pixels, drawn.back_face_pixels) << "culled back faces nearer than the hit are counted";
  EXPECT_EQ(culled.hits, std::uint64_t(w) * h) << "culled rays go on to the quad behind";
  const std::uint8_t* centre = tracer.image().row(h / 2) + 3 * (w / 2);
  EXPECT_EQ(int(centre[0]), int(centre[1])) << "the grey quad behind shows where the back face was culled";
  EXPECT_NE(int(drawn_image.row(h / 2)[3 * (w / 2)]), int(centre[0]));
}

// The same image whatever the threads and the packet width (each pixel's
// ray is the same), and a frame's figures.
TEST(TracerFiguresTest, ThreadsAndPacketWidthsGiveTheSameImage) {
  Mesh mesh;
  for (int i = 0; i < 20; ++i) {
    test::addBox(mesh, {-3.0 + 0.31 * i, -1.0 + 0.07 * i, -6.0 - 0.2 * (i % 3)},
                 {-2.8 + 0.31 * i, -0.5 + 0.09 * i, -5.6 - 0.2 * (i % 3)},
                 {static_cast<std::uint8_t>(10 * i), 120, static_cast<std::uint8_t>(250 - 10 * i), 255});
  }
  const int w = 83, h = 61;  // not a multiple of the blocks or the packets
  Camera camera = lookAt({0.3, 0.6, 0.5}, {0.0, 0.0, -6.0}, {0.0, 1.0, 0.0}, 50.0 * kPi / 180.0);
  camera.near_m = 0.1;
  camera.far_m = 100.0;
  const Frustum frustum = test::symmetricFrustum(camera, double(w) / h);
  RgbImage reference;
  for (int threads : {1, 2, 3}) {
    for (int packet : {4, 8, 16}) {
      MeshTracer tracer = makeTracer(w, h, threads, packet);
      EXPECT_EQ(tracer.threads(), threads);
      EXPECT_EQ(tracer.packetWidth(), packet);
      std::string error;
      ASSERT_TRUE(tracer.setMesh(mesh, error)) << error;
      const TraceBuildStats& build = tracer.buildStats();
      EXPECT_EQ(build.triangles, 240u);
      EXPECT_EQ(build.vertices, 480u);
      EXPECT_GT(build.bvh_bytes, 0u);
      EXPECT_GE(build.build_peak_bytes, build.bvh_bytes);
      EXPECT_EQ(build.mesh_bytes, 480 * 24u + 240 * 12u);
      const TraceStats stats = tracer.draw(camera, frustum);
      EXPECT_GT(stats.hits, 0u);
      EXPECT_LT(stats.hits, stats.rays);
      EXPECT_GT(stats.trace_ms, 0.0);
      if (reference.pixels.empty()) {
        reference = tracer.image();
        std::printf("%d triangles: BVH %llu bytes (peak %llu) in %.2f ms; mesh copy %llu bytes\n", 240,
                    (unsigned long long)build.bvh_bytes, (unsigned long long)build.build_peak_bytes, build.build_ms,
                    (unsigned long long)build.mesh_bytes);
      } else {
        EXPECT_TRUE(tracer.image().pixels == reference.pixels) << threads << " threads, packets of " << packet;
      }
    }
  }
  MeshTracer native = makeTracer(8, 8);
  EXPECT_TRUE(native.packetWidth() == 4 || native.packetWidth() == 8 || native.packetWidth() == 16);
  std::printf("native packet width here: %d\n", native.packetWidth());
}

TEST(TracerFiguresTest, RefusedOptionsSayWhatIsValid) {
  std::string error;
  MeshTracer sized;
  EXPECT_FALSE(sized.init(0, 10, error));
  EXPECT_NE(error.find("0x10"), std::string::npos) << error;
  MeshTracerOptions options;
  options.packet_width = 5;
  MeshTracer packet(options);
  EXPECT_FALSE(packet.init(10, 10, error));
  EXPECT_NE(error.find("packet width 5"), std::string::npos) << error;
  EXPECT_NE(error.find("4, 8, 16"), std::string::npos) << error;
  options = MeshTracerOptions();
  options.threads = -1;
  MeshTracer threads(options);
  EXPECT_FALSE(threads.init(10, 10, error));
  EXPECT_NE(error.find("threads -1"), std::string::npos) << error;
}

// The same square drawn by GL: the formula holds for the GL image too, so
// the tracer and GL agree on every constant and on the 8-bit rounding.
class HeadlightGlTest : public test::GlTest {};

TEST_F(HeadlightGlTest, GlDrawsTheSquareWithTheSameColour) {
  SceneRenderer renderer;
  std::string error;
  ASSERT_TRUE(renderer.init(64, 48, error)) << error;
  renderer.setMesh(squareFacingTheEye());
  renderer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), 64.0 / 48.0));
  const double factor = cornerFactor();
  EXPECT_TRUE(allPixelsAre(renderer.readback(), expected(200, factor), expected(100, factor), expected(50, factor)));
  renderer.setMesh(Mesh());
  renderer.draw(eyeAtOrigin(), test::symmetricFrustum(eyeAtOrigin(), 64.0 / 48.0));
  const RgbImage sky = renderer.readback();
  EXPECT_TRUE(allPixelsAre(sky, headlight::toUnorm8(headlight::kBackground[0]),
                           headlight::toUnorm8(headlight::kBackground[1]),
                           headlight::toUnorm8(headlight::kBackground[2])));
}

}  // namespace
}  // namespace tessera
