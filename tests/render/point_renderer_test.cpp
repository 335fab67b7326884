// The point renderer (render/point_renderer.h) against independent
// references: opaque discs sampled on a square and on a sphere against the
// in-memory triangle renderer's image of the same surfaces (coverage: no
// hole inside, nothing outside beyond a splat's radius; shade: the same
// headlight) and against the sphere's analytic silhouette; additive splats,
// and blended splats sorted back to front, against a CPU rasterizer of the
// same splats; a tile of a wall against the same pixels of the whole wall.
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "common/wall.h"
#include "render/point_renderer.h"
#include "render/scene_renderer.h"
#include "render_test_util.h"

namespace tessera {
namespace {

using test::kPi;

class PointRendererTest : public test::GlTest {};

// A deterministic uniform stream in [0, 1) (an LCG): the same on every platform.
struct Uniform {
  std::uint64_t state;
  double operator()() {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) * 0x1.0p-53;
  }
};

// A camera at `eye` looking at the origin, +Y up, a 45-degree field.
Camera viewFrom(const glm::dvec3& eye) {
  Camera camera = lookAt(eye, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, 45.0 * kPi / 180.0);
  camera.near_m = 0.5;
  camera.far_m = 50.0;
  return camera;
}

bool isSky(const RgbImage& image, int x, int y) {
  const std::uint8_t* p = &image.pixels[3 * (static_cast<std::size_t>(y) * image.width + x)];
  return std::abs(p[0] - test::kSky[0]) <= 1 && std::abs(p[1] - test::kSky[1]) <= 1 &&
         std::abs(p[2] - test::kSky[2]) <= 1;
}

// Points on a square grid of spacing h over [-1, 1]^2 at z = 0, each moved
// up to a quarter of h along each axis, facing +Z, radius 1.1 h: no point of
// the square is farther than 0.75 sqrt(2) h = 1.06 h from a sample.
dataset::NodePoints squareSamples(double h, bool normals) {
  dataset::NodePoints p;
  std::uint64_t state = 7;
  auto jitter = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return (static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5) * 0.5 * h;
  };
  const int n = static_cast<int>(std::round(2.0 / h));
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double x = std::clamp(-1.0 + i * h + jitter(), -1.0, 1.0);
      const double y = std::clamp(-1.0 + j * h + jitter(), -1.0, 1.0);
      p.positions.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.0f);
      p.radii.push_back(static_cast<float>(1.1 * h));
      p.weights.push_back(1.0f);
      if (normals) p.normals.push_back(dataset::packNormal2101010({0.0f, 0.0f, 1.0f}));
      p.colors.push_back({200, 120, 60, 255});
    }
  }
  return p;
}

Mesh squareMesh() {
  Mesh m;
  test::addQuadZ(m, {0.0, 0.0, 0.0}, 1.0, 1.0, {200, 120, 60, 255});
  return m;
}

RgbImage drawPoints(const dataset::NodePoints& points, const PointStyle& style, const Camera& camera,
                    const Frustum& frustum, int w, int h, PointDrawStats* out = nullptr) {
  PointRenderer renderer;
  std::string error;
  EXPECT_TRUE(renderer.init(w, h, style, 64ull << 20, error)) << error;
  EXPECT_TRUE(renderer.upload({0, 0}, glm::dvec3(0.0), points));
  renderer.beginFrame(camera, frustum);
  const NodeKey key{0, 0};
  const PointDrawStats stats = renderer.draw({&key, 1});
  EXPECT_EQ(stats.points, points.size());
  if (out) *out = stats;
  renderer.finish();
  return renderer.readback();
}

RgbImage drawMesh(const Mesh& mesh, const Camera& camera, const Frustum& frustum, int w, int h) {
  SceneRenderer renderer;
  std::string error;
  EXPECT_TRUE(renderer.init(w, h, error)) << error;
  renderer.setMesh(mesh);
  renderer.draw(camera, frustum);
  renderer.finish();
  return renderer.readback();
}

// Pixels the mesh covers and the splats leave open, farther than `band` px
// from the mesh's silhouette (holes), and pixels the splats cover farther
// than `band` from it outside (spill).
struct Coverage {
  long holes = 0, spill = 0, covered = 0;
};

Coverage compare(const RgbImage& splats, const RgbImage& mesh, int band) {
  Coverage c;
  const int w = mesh.width, h = mesh.height;
  auto near_edge = [&](int x, int y) {
    const bool inside = !isSky(mesh, x, y);
    for (int dy = -band; dy <= band; ++dy) {
      for (int dx = -band; dx <= band; ++dx) {
        const int u = std::clamp(x + dx, 0, w - 1), v = std::clamp(y + dy, 0, h - 1);
        if (!isSky(mesh, u, v) != inside) return true;
      }
    }
    return false;
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool in_mesh = !isSky(mesh, x, y), in_splats = !isSky(splats, x, y);
      c.covered += in_splats;
      if (in_mesh == in_splats && !in_mesh) continue;
      if (near_edge(x, y)) continue;
      if (in_mesh && !in_splats) ++c.holes;
      if (!in_mesh && in_splats) ++c.spill;
    }
  }
  return c;
}

// The largest difference, over the pixels the splats cover, from the
// headlight's analytic shade of the plane z = 0 (normal +Z) where the
// pixel's ray meets it: colour x (0.25 + 0.75 |cos|), the cosine between the
// normal and the direction to the eye. (The triangles' shade is
// interpolated across their corners, so it is no reference for this.)
int analyticShadeError(const RgbImage& image, const Camera& camera, const Frustum& f) {
  const glm::dmat4 rotation = viewRotation(camera);
  const glm::dmat3 to_world = glm::transpose(glm::dmat3(rotation));
  int worst = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      if (isSky(image, x, y)) continue;
      const double sx = (x + 0.5) / image.width, sy = 1.0 - (y + 0.5) / image.height;
      const glm::dvec3 ray = glm::normalize(
          to_world * glm::dvec3(f.left + sx * (f.right - f.left), f.bottom + sy * (f.top - f.bottom), -f.near_m));
      if (!(ray.z < 0.0)) continue;
      const double cosine = std::abs(ray.z);  // the eye direction is -ray wherever it meets the plane
      const double light = 0.25 + 0.75 * cosine;
      const int expected[3] = {static_cast<int>(std::lround(200 * light)), static_cast<int>(std::lround(120 * light)),
                               static_cast<int>(std::lround(60 * light))};
      const std::uint8_t* p = &image.pixels[3 * (static_cast<std::size_t>(y) * image.width + x)];
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(p[k] - expected[k]));
    }
  }
  return worst;
}

TEST_F(PointRendererTest, OpaqueDiscsOnASquareCoverWhatItsTrianglesCoverSeenFromAboveAndAslant) {
  constexpr int kW = 256, kH = 256;
  const dataset::NodePoints oriented = squareSamples(0.02, true);
  const dataset::NodePoints facing = squareSamples(0.02, false);
  PointStyle style;
  struct View {
    glm::dvec3 eye;
    glm::dvec3 target;
  };
  for (const View& v : {View{{0.0, 0.0, 3.0}, {0.0, 0.0, 0.0}}, View{{0.0, -2.4, 1.6}, {0.0, 0.0, 0.0}}}) {
    Camera camera = lookAt(v.eye, v.target, {0.0, 1.0, 0.0}, 50.0 * kPi / 180.0);
    camera.near_m = 0.1;
    camera.far_m = 100.0;
    const Frustum frustum = test::symmetricFrustum(camera, 1.0);
    const RgbImage mesh = drawMesh(squareMesh(), camera, frustum, kW, kH);
    // A splat reaches 1.1 h = 0.022 m past the square: about 2.3 px here.
    for (const dataset::NodePoints* points : {&oriented, &facing}) {
      const RgbImage image = drawPoints(*points, style, camera, frustum, kW, kH);
      const Coverage c = compare(image, mesh, 3);
      EXPECT_EQ(c.holes, 0) << "eye z " << v.eye.z << (points == &oriented ? " oriented" : " facing");
      EXPECT_EQ(c.spill, 0);
      EXPECT_GT(c.covered, kW * kH / 10);
      if (points == &oriented) {
        EXPECT_LE(analyticShadeError(image, camera, frustum), 3) << "eye z " << v.eye.z;
      }
    }
  }
  // Negative control: discs of 0.44 h leave holes.
  Camera camera = lookAt({0.0, 0.0, 3.0}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, 50.0 * kPi / 180.0);
  camera.near_m = 0.1;
  camera.far_m = 100.0;
  const Frustum frustum = test::symmetricFrustum(camera, 1.0);
  style.size_scale = 0.4f;
  const Coverage thin = compare(drawPoints(squareSamples(0.02, true), style, camera, frustum, 512, 512),
                                drawMesh(squareMesh(), camera, frustum, 512, 512), 3);
  EXPECT_GT(thin.holes, 1000);
}

TEST_F(PointRendererTest, ASampledSphereFillsItsAnalyticSilhouetteAndNoMore) {
  // Fibonacci points on a sphere of radius 1 at the origin, outward normals.
  constexpr int kN = 40000, kW = 256, kH = 256;
  dataset::NodePoints p;
  const double spacing = std::sqrt(4.0 * kPi / kN);
  for (int i = 0; i < kN; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / kN;
    const double r = std::sqrt(1.0 - z * z), phi = i * kPi * (3.0 - std::sqrt(5.0));
    const glm::dvec3 x(r * std::cos(phi), r * std::sin(phi), z);
    p.positions.emplace_back(x);
    p.radii.push_back(static_cast<float>(0.8 * spacing));
    p.weights.push_back(1.0f);
    p.normals.push_back(dataset::packNormal2101010(glm::vec3(x)));
  }
  const double distance = 4.0;
  Camera camera = lookAt({0.0, 0.0, distance}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, 40.0 * kPi / 180.0);
  camera.near_m = 0.1;
  camera.far_m = 100.0;
  const Frustum frustum = test::symmetricFrustum(camera, 1.0);
  const RgbImage image = drawPoints(p, PointStyle{}, camera, frustum, kW, kH);
  // The silhouette: a disc of angular radius asin(1 / distance) around the
  // image centre, in pixels through the projection.
  const double pixels_per_tan = kH / 2.0 / std::tan(camera.fov_y_rad / 2.0);
  const double silhouette_px = std::tan(std::asin(1.0 / distance)) * pixels_per_tan;
  const double splat_px = 0.8 * spacing * pixels_per_tan / (distance - 1.0);
  long holes = 0, spill = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const double d = std::hypot(x + 0.5 - kW / 2.0, y + 0.5 - kH / 2.0);
      const bool sky = isSky(image, x, y);
      if (d < silhouette_px - 1.5 && sky) ++holes;
      if (d > silhouette_px + splat_px + 1.5 && !sky) ++spill;
    }
  }
  EXPECT_EQ(holes, 0) << "silhouette " << silhouette_px << " px";
  EXPECT_EQ(spill, 0);
}

// Calls covered(x, y, coverage) for every pixel (x right, y up) splat i of
// `p` covers, its quad and disc as point_renderer.h states them; coverage
// is the area's share of a splat under a pixel, else 1.
template <typename Covered>
void rasterizeSplat(const dataset::NodePoints& p, std::size_t i, const PointStyle& style, const Camera& camera,
                    const Frustum& frustum, int w, int h, Covered&& covered) {
  const glm::dmat4 projection = projectionReversedZ(frustum);
  const glm::dmat4 view = viewRotation(camera);
  const double pixel_scale = projection[1][1] * 0.5 * h;
  const glm::dvec3 center = glm::dvec3(view * glm::dvec4(glm::dvec3(p.positions[i]) - camera.position, 1.0));
  const double depth = -center.z, radius = p.radii[i] * style.size_scale;
  if (!(depth > 0.0) || !(radius > 0.0)) return;
  const glm::dvec4 clip = projection * glm::dvec4(center, 1.0);
  const double cx = (clip.x / clip.w * 0.5 + 0.5) * w, cy = (clip.y / clip.w * 0.5 + 0.5) * h;
  const double size = 2.0 * radius * pixel_scale / std::max(depth - radius, 0.5 * depth);
  const double half_px = std::max(0.5 * size, 0.5);
  const double coverage = size < 1.0 ? 0.78539816 * size * size : 1.0;
  for (int y = static_cast<int>(std::floor(cy - half_px)); y <= static_cast<int>(std::ceil(cy + half_px)); ++y) {
    for (int x = static_cast<int>(std::floor(cx - half_px)); x <= static_cast<int>(std::ceil(cx + half_px)); ++x) {
      if (x < 0 || y < 0 || x >= w || y >= h) continue;
      const double px = x + 0.5, py = y + 0.5;
      if (px < cx - half_px || px >= cx + half_px || py < cy - half_px || py >= cy + half_px) continue;
      const double u = (px - cx) / std::max(0.5 * size, 1e-30), v = (py - cy) / std::max(0.5 * size, 1e-30);
      if (size >= 1.0 && u * u + v * v > 1.0) continue;
      covered(x, y, coverage);
    }
  }
}

// `rgba` (premultiplied colour and alpha per pixel, rows bottom to top) laid
// over the sky and rounded to 8 bits once, rows top to bottom as readback()
// gives them.
RgbImage overSky(const std::vector<double>& rgba, int w, int h) {
  RgbImage out;
  out.width = w;
  out.height = h;
  out.pixels.resize(static_cast<std::size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double* c = &rgba[4 * (static_cast<std::size_t>(y) * w + x)];
      for (int k = 0; k < 3; ++k) {
        const double value = 255.0 * c[k] + test::kSky[k] * (1.0 - c[3]);
        out.pixels[3 * (static_cast<std::size_t>(h - 1 - y) * w + x) + k] =
            static_cast<std::uint8_t>(std::clamp(std::lround(value), 0l, 255l));
      }
    }
  }
  return out;
}

double channel(const Rgba8& c, int k) { return (k == 0 ? c.r : k == 1 ? c.g : c.b) / 255.0; }

// The CPU reference of additive splats: each splat's light summed per
// pixel, added to the sky.
RgbImage additiveReference(const dataset::NodePoints& p, const PointStyle& style, const Camera& camera,
                           const Frustum& frustum, int w, int h) {
  std::vector<double> sum(static_cast<std::size_t>(w) * h * 4, 0.0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    rasterizeSplat(p, i, style, camera, frustum, w, h, [&](int x, int y, double coverage) {
      const double light = p.weights[i] * style.exposure * coverage;
      for (int k = 0; k < 3; ++k) sum[4 * (static_cast<std::size_t>(y) * w + x) + k] += channel(p.colors[i], k) * light;
    });
  }
  return overSky(sum, w, h);
}

// The CPU reference of blended splats drawn in `order`: each splat's
// opacity as point_renderer.h states it, composited "over" per pixel in
// double precision.
RgbImage blendedReference(const dataset::NodePoints& p, const std::vector<std::size_t>& order, const PointStyle& style,
                          const Camera& camera, const Frustum& frustum, int w, int h) {
  std::vector<double> rgba(static_cast<std::size_t>(w) * h * 4, 0.0);
  for (const std::size_t i : order) {
    const double opaque = 1.0 - std::pow(1.0 - static_cast<double>(style.opacity), std::max(0.0f, p.weights[i]));
    rasterizeSplat(p, i, style, camera, frustum, w, h, [&](int x, int y, double coverage) {
      double* c = &rgba[4 * (static_cast<std::size_t>(y) * w + x)];
      const double alpha = coverage * opaque;
      for (int k = 0; k < 3; ++k) c[k] = channel(p.colors[i], k) * alpha + (1.0 - alpha) * c[k];
      c[3] = alpha + (1.0 - alpha) * c[3];
    });
  }
  return overSky(rgba, w, h);
}

// `p`'s indices by exact distance from `eye`, farthest first.
std::vector<std::size_t> exactBackToFront(const dataset::NodePoints& p, const glm::dvec3& eye) {
  std::vector<std::size_t> order(p.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return glm::length(glm::dvec3(p.positions[a]) - eye) > glm::length(glm::dvec3(p.positions[b]) - eye);
  });
  return order;
}

TEST_F(PointRendererTest, AdditiveSplatsAreTheCpuReferencesSum) {
  constexpr int kW = 200, kH = 160;
  dataset::NodePoints p;
  Uniform uniform{3};
  for (int i = 0; i < 3000; ++i) {
    p.positions.emplace_back(static_cast<float>(uniform() * 4 - 2), static_cast<float>(uniform() * 3 - 1.5),
                             static_cast<float>(uniform() * 2 - 1));
    // Radii from a hundredth of a pixel to about twenty pixels.
    p.radii.push_back(static_cast<float>(0.0002 * std::pow(1000.0, uniform() * uniform())));
    p.weights.push_back(static_cast<float>(0.2 + uniform()));
    p.colors.push_back({static_cast<std::uint8_t>(uniform() * 255), static_cast<std::uint8_t>(uniform() * 255),
                        static_cast<std::uint8_t>(uniform() * 255), 255});
  }
  const Camera camera = viewFrom({0.3, 0.2, 5.0});
  const Frustum frustum = test::symmetricFrustum(camera, double(kW) / kH);
  PointStyle style;
  style.mode = SplatMode::kAdditive;
  style.exposure = 0.3f;
  PointDrawStats stats;
  const RgbImage gl = drawPoints(p, style, camera, frustum, kW, kH, &stats);
  // The splats under 8 pixels went through the compute pass, the others as
  // quads.
  EXPECT_GT(stats.splats_computed, p.size() / 2);
  EXPECT_LT(stats.splats_computed, p.size() - 20);
  EXPECT_EQ(stats.points_as_pixels, 0u);
  const RgbImage cpu = additiveReference(p, style, camera, frustum, kW, kH);
  const test::Difference d = test::difference(gl, cpu);
  // A pixel centre on a disc's or quad's edge may fall either side in float
  // and in double; a fragment's rounding may differ by a step.
  EXPECT_LE(d.pixels_over(2), kW * kH / 200) << "max error " << d.max_error;
  EXPECT_GT(1.0 - test::skyShare(gl), 0.1);
  // Negative control: twice the exposure is another image.
  style.exposure = 0.6f;
  EXPECT_GT(test::difference(drawPoints(p, style, camera, frustum, kW, kH), cpu).pixels_over(2), kW * kH / 20);
}

TEST_F(PointRendererTest, AdditiveSplatsGiveTheSameImageHoweverTheyAreGroupedIntoLevels) {
  // Many faint splats: each adds well under one 8-bit step. Summed in 8 bits
  // they were lost, and grouping the same points into other levels (other
  // origins, other buffers) changed the image by several percent.
  constexpr int kW = 160, kH = 128;
  dataset::NodePoints all;
  Uniform uniform{5};
  for (int i = 0; i < 40000; ++i) {
    all.positions.emplace_back(static_cast<float>(uniform() * 2 - 1), static_cast<float>(uniform() * 2 - 1),
                               static_cast<float>(uniform() * 2 - 1));
    all.radii.push_back(static_cast<float>(0.05 + 0.1 * uniform()));
    all.weights.push_back(0.01f);
    all.colors.push_back({255, 200, 100, 255});
  }
  const Camera camera = viewFrom({0.0, 0.0, 5.0});
  const Frustum frustum = test::symmetricFrustum(camera, double(kW) / kH);
  PointStyle style;
  style.mode = SplatMode::kAdditive;
  style.exposure = 0.25f;
  const RgbImage one = drawPoints(all, style, camera, frustum, kW, kH);
  // The same points as 10 levels about other origins.
  PointRenderer renderer;
  std::string error;
  ASSERT_TRUE(renderer.init(kW, kH, style, 64ull << 20, error)) << error;
  std::vector<NodeKey> keys;
  for (std::uint32_t l = 0; l < 10; ++l) {
    dataset::NodePoints part;
    const glm::dvec3 origin(0.37 * l, -0.11 * l, 0.05 * l);
    for (std::size_t i = l; i < all.size(); i += 10) {
      part.positions.push_back(glm::vec3(glm::dvec3(all.positions[i]) - origin));
      part.radii.push_back(all.radii[i]);
      part.weights.push_back(all.weights[i]);
      part.colors.push_back(all.colors[i]);
    }
    ASSERT_TRUE(renderer.upload({l, 0}, origin, part));
    keys.push_back({l, 0});
  }
  renderer.beginFrame(camera, frustum);
  renderer.draw(keys);
  renderer.finish();
  const test::Difference d = test::difference(one, renderer.readback());
  EXPECT_LE(d.max_error, 1);
  // And they are there: the sum is the CPU reference's, well above the sky.
  const RgbImage cpu = additiveReference(all, style, camera, frustum, kW, kH);
  EXPECT_LE(test::difference(one, cpu).pixels_over(2), kW * kH / 200);
  EXPECT_LT(test::skyShare(one), 0.8);
}

TEST_F(PointRendererTest, ALevelOfSplatsUnderAPixelIsComputedWhenAdditiveAndDrawnAsPointsWhenBlended) {
  constexpr int kW = 200, kH = 160;
  dataset::NodePoints p;
  Uniform uniform{11};
  for (int i = 0; i < 20000; ++i) {
    p.positions.emplace_back(static_cast<float>(uniform() * 4 - 2), static_cast<float>(uniform() * 3 - 1.5),
                             static_cast<float>(uniform() * 2 - 1));
    p.radii.push_back(static_cast<float>(0.004 * uniform()));  // at most 0.39 px across here
    p.weights.push_back(1.0f);
    p.colors.push_back({static_cast<std::uint8_t>(uniform() * 255), 200, 90, 255});
  }
  const Camera camera = viewFrom({0.3, 0.2, 5.0});
  const Frustum frustum = test::symmetricFrustum(camera, double(kW) / kH);
  PointStyle style;
  style.mode = SplatMode::kAdditive;
  style.exposure = 2.0f;
  PointDrawStats stats;
  const RgbImage gl = drawPoints(p, style, camera, frustum, kW, kH, &stats);
  EXPECT_EQ(stats.splats_computed, p.size());
  EXPECT_EQ(stats.points_as_pixels, 0u);
  const test::Difference d = test::difference(gl, additiveReference(p, style, camera, frustum, kW, kH));
  EXPECT_LE(d.pixels_over(2), kW * kH / 200) << "max error " << d.max_error;
  // Forty times as large (up to 15 px), part of the level is drawn as quads,
  // and the two parts are still the reference's sum.
  style.size_scale = 40.0f;
  style.exposure = 0.05f;
  const RgbImage mixed = drawPoints(p, style, camera, frustum, kW, kH, &stats);
  EXPECT_GT(stats.splats_computed, p.size() / 10);
  EXPECT_LT(stats.splats_computed, p.size() * 9 / 10);
  const test::Difference m = test::difference(mixed, additiveReference(p, style, camera, frustum, kW, kH));
  EXPECT_LE(m.pixels_over(2), kW * kH / 200) << "max error " << m.max_error;
  // Blended splats under a pixel go as one-pixel GL points, back to front.
  dataset::NodePoints sparse;
  for (std::size_t i = 0; i < 2000; ++i) {
    sparse.positions.push_back(p.positions[i]);
    sparse.radii.push_back(p.radii[i]);
    sparse.weights.push_back(p.weights[i]);
    sparse.colors.push_back(p.colors[i]);
  }
  style = PointStyle{};
  style.mode = SplatMode::kBlended;
  style.opacity = 0.6f;
  const RgbImage blended = drawPoints(sparse, style, camera, frustum, kW, kH, &stats);
  EXPECT_EQ(stats.levels_as_points, 1u);
  EXPECT_EQ(stats.splats_computed, 0u);
  const RgbImage reference =
      blendedReference(sparse, exactBackToFront(sparse, camera.position), style, camera, frustum, kW, kH);
  EXPECT_LE(test::difference(blended, reference).pixels_over(2), kW * kH / 200);
  EXPECT_LT(test::skyShare(blended), 0.99);
}

TEST_F(PointRendererTest, ADenselyLitPixelOfTheComputePassIsWhiteAndNeverWrapsToDark) {
  // 512 white splats of light 1 on the same pixels: 512, over the 256 that
  // a fixed-point channel holds. They must come out white, as the sum of
  // the CPU reference says, not the sky that the sum modulo 256 (0) gives.
  constexpr int kW = 32, kH = 32;
  dataset::NodePoints p;
  for (int i = 0; i < 512; ++i) {
    p.positions.emplace_back(0.0f, 0.0f, 0.0f);
    p.radii.push_back(0.004f);
    p.weights.push_back(1.0f);
    p.colors.push_back({255, 255, 255, 255});
  }
  const Camera camera = viewFrom({0.0, 0.0, 5.0});
  const Frustum frustum = test::symmetricFrustum(camera, 1.0);
  PointStyle style;
  style.mode = SplatMode::kAdditive;
  style.exposure = 1.0f;
  style.size_scale = 40.0f;  // about 2.5 px across: every splat lights the same four pixels fully
  PointDrawStats stats;
  const RgbImage gl = drawPoints(p, style, camera, frustum, kW, kH, &stats);
  EXPECT_EQ(stats.splats_computed, p.size());
  const RgbImage cpu = additiveReference(p, style, camera, frustum, kW, kH);
  EXPECT_EQ(test::difference(gl, cpu).pixels_over(0), 0);
  EXPECT_LT(test::skyShare(cpu), 1.0);  // something is lit
  // The same frame again: integer sums, the same bytes whatever the threads did.
  EXPECT_EQ(drawPoints(p, style, camera, frustum, kW, kH).pixels, gl.pixels);
}

TEST_F(PointRendererTest, TheComputePassGivesTheSplatsTheSamePixelsAsGlDrawsThem) {
  // Splats from a twentieth of a pixel to about 17 px across, overlapping, as
  // opaque discs (half of them oriented) and as additive light: through the
  // compute pass and drawn by GL alone (points and quads) they light the
  // same pixels the same, but where a pixel centre lies on a disc's edge
  // (GL snaps positions to 1/256 px; the compute pass does not).
  constexpr int kW = 240, kH = 180;
  dataset::NodePoints p;
  Uniform uniform{17};
  for (int i = 0; i < 6000; ++i) {
    p.positions.emplace_back(static_cast<float>(uniform() * 4 - 2), static_cast<float>(uniform() * 3 - 1.5),
                             static_cast<float>(uniform() * 2 - 1));
    p.radii.push_back(static_cast<float>(0.0005 * std::pow(400.0, uniform())));
    p.weights.push_back(static_cast<float>(0.3 + uniform()));
    p.colors.push_back({static_cast<std::uint8_t>(uniform() * 255), static_cast<std::uint8_t>(uniform() * 255),
                        static_cast<std::uint8_t>(uniform() * 255), 255});
    const glm::vec3 n(uniform() - 0.5, uniform() - 0.5, uniform() + 0.2);
    p.normals.push_back(i % 2 == 0 ? dataset::packNormal2101010(glm::normalize(n)) : 0u);
  }
  const Camera camera = viewFrom({0.3, 0.2, 5.0});
  const Frustum frustum = test::symmetricFrustum(camera, double(kW) / kH);
  for (const SplatMode mode : {SplatMode::kOpaque, SplatMode::kAdditive}) {
    PointStyle style;
    style.mode = mode;
    style.exposure = 0.2f;
    PointDrawStats computed_stats, drawn_stats;
    const RgbImage computed = drawPoints(p, style, camera, frustum, kW, kH, &computed_stats);
    style.compute_pass = false;
    const RgbImage drawn = drawPoints(p, style, camera, frustum, kW, kH, &drawn_stats);
    SCOPED_TRACE(splatModeName(mode));
    EXPECT_GT(computed_stats.splats_computed, p.size() / 2);
    EXPECT_LT(computed_stats.splats_computed, p.size());
    EXPECT_EQ(drawn_stats.splats_computed, 0u);
    EXPECT_GT(drawn_stats.points_as_pixels, 0u);
    const test::Difference d = test::difference(computed, drawn);
    // Measured: 2 (opaque) and 3 (additive) of 43200; 73 opaque with the
    // oriented discs' depth and edge left out of the compute pass.
    EXPECT_LE(d.pixels_over(2), kW * kH / 2000) << "max error " << d.max_error;
    EXPECT_LT(test::skyShare(computed), 0.9);
    // Negative control: the same splats a fifth larger are another image.
    style.size_scale = 1.2f;
    EXPECT_GT(test::difference(computed, drawPoints(p, style, camera, frustum, kW, kH)).pixels_over(2), kW * kH / 50);
  }
}

TEST_F(PointRendererTest, TheGpuBudgetNeverEvictsWhatTheFrameUses) {
  dataset::NodePoints level;
  for (int i = 0; i < 1000; ++i) {
    level.positions.emplace_back(0.001f * i, 0.0f, 0.0f);
    level.radii.push_back(0.01f);
    level.weights.push_back(1.0f);
  }
  const std::uint64_t bytes = PointRenderer::levelBytes(level.size());
  PointRenderer renderer;
  std::string error;
  ASSERT_TRUE(renderer.init(32, 32, PointStyle{}, 2 * bytes, error)) << error;
  Camera camera = lookAt({0.0, 0.0, 5.0}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, 45.0 * kPi / 180.0);
  const Frustum frustum = test::symmetricFrustum(camera, 1.0);
  renderer.beginFrame(camera, frustum);
  EXPECT_TRUE(renderer.upload({1, 0}, glm::dvec3(0.0), level));
  EXPECT_TRUE(renderer.upload({2, 0}, glm::dvec3(0.0), level));
  // A third does not fit beside two this frame uses.
  EXPECT_FALSE(renderer.upload({3, 0}, glm::dvec3(0.0), level));
  EXPECT_TRUE(renderer.isResident({1, 0}) && renderer.isResident({2, 0}));
  // Next frame uses level 2 only: level 1, the least recently used, goes.
  renderer.beginFrame(camera, frustum);
  EXPECT_TRUE(renderer.keep({2, 0}));
  EXPECT_TRUE(renderer.upload({3, 0}, glm::dvec3(0.0), level));
  EXPECT_FALSE(renderer.isResident({1, 0}));
  EXPECT_TRUE(renderer.isResident({2, 0}) && renderer.isResident({3, 0}));
  EXPECT_FALSE(renderer.keep({1, 0}));
  EXPECT_EQ(renderer.residentBytes(), 2 * bytes);
}

// Splats at distinct distances from `eye` (a ladder from 3 to 7 m, one
// rung a splat, in shuffled order), scattered over the view, with radii from
// under a pixel to about twenty, weights 0.2 to 3 and random colours: a
// bucket sort of 4n buckets puts each in its own bucket, so its order is the
// exact one.
dataset::NodePoints distanceLadder(int n, const glm::dvec3& eye, std::uint64_t seed) {
  dataset::NodePoints p;
  Uniform uniform{seed};
  std::vector<int> rung(n);
  for (int i = 0; i < n; ++i) rung[i] = i;
  for (int i = n - 1; i > 0; --i) std::swap(rung[i], rung[static_cast<int>(uniform() * (i + 1))]);
  for (int i = 0; i < n; ++i) {
    const double distance = 3.0 + 4.0 * rung[i] / (n - 1);
    const glm::dvec3 direction = glm::normalize(glm::dvec3(uniform() * 0.7 - 0.35, uniform() * 0.56 - 0.28, -1.0));
    p.positions.push_back(glm::vec3(eye + distance * direction));
    p.radii.push_back(static_cast<float>(0.0005 * std::pow(300.0, uniform())));
    p.weights.push_back(static_cast<float>(0.2 + 2.8 * uniform()));
    p.colors.push_back({static_cast<std::uint8_t>(uniform() * 255), static_cast<std::uint8_t>(uniform() * 255),
                        static_cast<std::uint8_t>(uniform() * 255), 255});
  }
  return p;
}

TEST_F(PointRendererTest, TheBucketSortPutsSplatsBackToFront) {
  const glm::dvec3 eye(0.3, 0.2, 5.0);
  const dataset::NodePoints p = distanceLadder(5000, eye, 17);
  std::vector<float> distances;
  for (const glm::vec3& q : p.positions) distances.push_back(glm::length(glm::vec3(glm::dvec3(q) - eye)));
  std::vector<std::uint32_t> counts, order = {7, 7};  // appends after what is there
  backToFrontOrder(distances, counts, order);
  ASSERT_EQ(order.size(), p.size() + 2);
  const std::vector<std::size_t> exact = exactBackToFront(p, eye);
  for (std::size_t i = 0; i < p.size(); ++i) ASSERT_EQ(order[i + 2], exact[i]) << i;
  // One distance for all: one bucket, the index order kept.
  const std::vector<float> same(100, 3.0f);
  order.clear();
  backToFrontOrder(same, counts, order);
  for (std::uint32_t i = 0; i < 100; ++i) ASSERT_EQ(order[i], i);
  backToFrontOrder({}, counts, order);
  EXPECT_EQ(order.size(), 100u);
}

TEST_F(PointRendererTest, BlendedSplatsAreTheCpuReferenceOfTheSameSortedSplats) {
  constexpr int kW = 200, kH = 160;
  const Camera camera = viewFrom({0.3, 0.2, 5.0});
  const Frustum frustum = test::symmetricFrustum(camera, double(kW) / kH);
  const dataset::NodePoints p = distanceLadder(3000, camera.position, 3);
  PointStyle style;
  style.mode = SplatMode::kBlended;
  style.opacity = 0.35f;
  const RgbImage gl = drawPoints(p, style, camera, frustum, kW, kH);
  const RgbImage cpu = blendedReference(p, exactBackToFront(p, camera.position), style, camera, frustum, kW, kH);
  const test::Difference d = test::difference(gl, cpu);
  // Edges as for additive splats; float against double over up to a few
  // dozen layers.
  EXPECT_LE(d.pixels_over(2), kW * kH / 200) << "max error " << d.max_error;
  EXPECT_GT(1.0 - test::skyShare(gl), 0.3);
  // Negative controls: the splats in their stored order (unsorted), and
  // front to back, are other images; so is another opacity.
  std::vector<std::size_t> stored(p.size());
  for (std::size_t i = 0; i < stored.size(); ++i) stored[i] = i;
  std::vector<std::size_t> reversed = exactBackToFront(p, camera.position);
  std::reverse(reversed.begin(), reversed.end());
  for (const auto& order : {stored, reversed}) {
    EXPECT_GT(test::difference(gl, blendedReference(p, order, style, camera, frustum, kW, kH)).pixels_over(2),
              kW * kH / 50);
  }
  style.opacity = 0.7f;
  EXPECT_GT(test::difference(drawPoints(p, style, camera, frustum, kW, kH), cpu).pixels_over(2), kW * kH / 50);
}

TEST_F(PointRendererTest, BlendedLevelsDrawnInTheOrderOfTheirNodesAreTheSortedImage) {
  // The ladder's splats split into 6 nodes by distance (shells 2/3 m thick):
  // orderBackToFront orders the nodes by their boxes' centres, whatever the
  // order the keys come in, and then every splat is drawn back to front as
  // one level of all of them is.
  constexpr int kW = 200, kH = 160;
  const Camera camera = viewFrom({0.3, 0.2, 5.0});
  const Frustum frustum = test::symmetricFrustum(camera, double(kW) / kH);
  const dataset::NodePoints all = distanceLadder(3000, camera.position, 9);
  PointStyle style;
  style.mode = SplatMode::kBlended;
  style.opacity = 0.35f;
  const RgbImage one = drawPoints(all, style, camera, frustum, kW, kH);
  constexpr int kNodes = 6;
  dataset::Hierarchy h;
  h.nodes.resize(kNodes);
  std::vector<dataset::NodePoints> parts(kNodes);
  for (int n = 0; n < kNodes; ++n) h.nodes[n].origin = glm::dvec3(0.1 * n, -0.2 * n, 0.3);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const double distance = glm::length(glm::dvec3(all.positions[i]) - camera.position);
    const int n = std::min(kNodes - 1, static_cast<int>((distance - 3.0) / 4.0 * kNodes));
    parts[n].positions.push_back(glm::vec3(glm::dvec3(all.positions[i]) - h.nodes[n].origin));
    parts[n].radii.push_back(all.radii[i]);
    parts[n].weights.push_back(all.weights[i]);
    parts[n].colors.push_back(all.colors[i]);
    h.nodes[n].box.extend(glm::dvec3(all.positions[i]));
  }
  PointRenderer renderer;
  std::string error;
  ASSERT_TRUE(renderer.init(kW, kH, style, 64ull << 20, error)) << error;
  std::vector<NodeKey> keys;
  for (const std::uint32_t n : {2u, 0u, 5u, 3u, 1u, 4u}) {
    ASSERT_TRUE(renderer.upload({n, 0}, h.nodes[n].origin, parts[n]));
    keys.push_back({n, 0});
  }
  const auto draw = [&](const std::vector<NodeKey>& in_order) {
    renderer.beginFrame(camera, frustum);
    renderer.draw(in_order);
    renderer.finish();
    return renderer.readback();
  };
  std::vector<NodeKey> sorted = keys;
  orderBackToFront(h, camera.position, sorted);
  for (int n = 0; n < kNodes; ++n) EXPECT_EQ(sorted[n].node, static_cast<std::uint32_t>(kNodes - 1 - n));
  const test::Difference d = test::difference(one, draw(sorted));
  EXPECT_LE(d.pixels_over(2), kW * kH / 1000) << "max error " << d.max_error;
  // Negative control: the nodes front to back.
  std::reverse(sorted.begin(), sorted.end());
  EXPECT_GT(test::difference(one, draw(sorted)).pixels_over(2), kW * kH / 50);
}

TEST_F(PointRendererTest, ATileIsItsPixelsOfTheWholeWallEvenWhereDiscsStraddleItsEdge) {
  // Large discs on a 2x1 wall: those around the seam have their centres in
  // one tile and parts in the other.
  const WallConfig wall = parseWallConfig(R"({"wall": {"bottom_left_m": [-1.2, 0, 0], "bottom_right_m": [1.2, 0, 0],
      "top_left_m": [-1.2, 1.0, 0], "columns": 2, "rows": 1, "tile_pixels": [120, 100]}})",
                                          "a 2x1 wall");
  dataset::NodePoints p = squareSamples(0.1, true);
  for (std::size_t i = 0; i < p.size(); ++i) p.colors[i] = {static_cast<std::uint8_t>(i * 37 % 256), 90, 200, 255};
  Camera camera = lookAt({0.2, 0.1, 2.5}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, 50.0 * kPi / 180.0);
  camera.near_m = 0.1;
  camera.far_m = 100.0;
  for (SplatMode mode : {SplatMode::kOpaque, SplatMode::kAdditive, SplatMode::kBlended}) {
    PointStyle style;
    style.mode = mode;
    const RgbImage whole =
        drawPoints(p, style, camera, pixelRectFrustum(wall, camera, 0, 0, wall.wallWidthPx(), wall.wallHeightPx()),
                   wall.wallWidthPx(), wall.wallHeightPx());
    for (int t = 0; t < 2; ++t) {
      const RgbImage tile = drawPoints(p, style, camera, tileFrustum(wall, camera, t), 120, 100);
      // The two projections round differently: a pixel centre on a disc's
      // edge may fall either side. A disc missing from the tile it reaches
      // into would leave a hundred pixels or more (measured: 0 to 23 drawn
      // right, 171 to 315 with splats dropped whose centre is off the tile).
      long differ = 0;
      for (int y = 0; y < 100; ++y) {
        for (int x = 0; x < 120; ++x) {
          int worst = 0;
          for (int k = 0; k < 3; ++k) {
            worst = std::max(worst, std::abs(tile.pixels[3 * (y * 120 + x) + k] -
                                             whole.pixels[3 * (y * wall.wallWidthPx() + x + 120 * t) + k]));
          }
          differ += worst > 2;
        }
      }
      EXPECT_LE(differ, 60) << splatModeName(mode) << " tile " << t;
    }
  }
}

}  // namespace
}  // namespace tessera
