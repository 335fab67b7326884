// Visibility coefficients and normal cones (iWalk ch. 3.2): a flat square is
// opaque face-on and invisible edge-on, a sparse leaf is mostly see-through,
// the leaf proxy is coarse on a smooth surface and fine on thin tubes, cones
// of flat and closed surfaces, and inner nodes bound their children.
#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>

#include "builder/dataset_builder.h"
#include "builder/mesh_triangle_source.h"
#include "builder/visibility_coefficients.h"
#include "dataset/dataset_reader.h"
#include "input/plant_generator.h"

namespace tessera::builder {
namespace {

namespace fs = std::filesystem;

void addQuad(Mesh& m, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const glm::dvec3& d) {
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  m.positions.insert(m.positions.end(), {a, b, c, d});
  m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

Mesh flatSquare() {  // [0,1]^2 at z = 0, counter-clockwise seen from +Z
  Mesh m;
  addQuad(m, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  return m;
}

Mesh sphere(int rings, int segments) {
  Mesh m;
  const double pi = 3.14159265358979323846;
  for (int r = 0; r <= rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const double th = pi * r / rings, ph = 2 * pi * s / segments;
      m.positions.emplace_back(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
    }
  }
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const auto i = [&](int rr, int ss) { return static_cast<std::uint32_t>(rr * segments + (ss % segments)); };
      m.indices.insert(m.indices.end(), {i(r, s), i(r + 1, s), i(r + 1, s + 1), i(r, s), i(r + 1, s + 1), i(r, s + 1)});
    }
  }
  return m;
}

// One renderer (one GL context) for the whole test program.
VisibilityRenderer& renderer() {
  static VisibilityRenderer r;
  return r;
}

// A coverage pass that failed: a skip where the machine has no headless GL
// context at all, a failure where the context exists and the pass does not
// work (a shader that does not compile, a framebuffer that is incomplete).
bool noGlContext(const std::string& reason) { return reason.rfind("no headless GL context", 0) == 0; }
#define TESSERA_COMPUTE_OR_SKIP(mesh, box, v)                                                        \
  if (!renderer().compute(mesh, box, v)) {                                                           \
    if (noGlContext(renderer().unavailableReason())) GTEST_SKIP() << renderer().unavailableReason(); \
    FAIL() << "the coverage pass failed with a GL context: " << renderer().unavailableReason();      \
  }

// The definition boxCoveragePixels() counts by: every pixel centre tested
// against every edge of the corners' convex hull.
int coveragePixelsOneByOne(const std::array<glm::dvec2, 8>& corners, int size) {
  const ProjectedHull h = projectedHull(corners);
  int count = 0;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const glm::dvec2 q((x + 0.5) / size * 2.0 - 1.0, (y + 0.5) / size * 2.0 - 1.0);
      bool inside = h.edges > 0;
      for (int e = 0; e < h.edges && inside; ++e) inside = hullCross(h.points[e], h.points[e + 1], q) >= 0;
      count += inside ? 1 : 0;
    }
  }
  return count;
}

TEST(BuilderVisibility, BoxPixelsAreCountedAsAPixelByPixelTestWould) {
  std::uint64_t state = 12345;
  const auto uniform = [&state](double lo, double hi) {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<double>(state >> 11) * (1.0 / 9007199254740992.0);
  };
  int nonzero = 0;
  for (int trial = 0; trial < 400; ++trial) {
    // A box's 8 corners under a random linear map: parallelepipeds seen at
    // any angle, some reaching outside [-1, 1], some flat (one axis 0).
    glm::dvec2 axes[3];
    for (auto& a : axes) a = glm::dvec2(uniform(-1.2, 1.2), uniform(-1.2, 1.2));
    if (trial % 10 == 0) axes[trial % 3] = glm::dvec2(0.0);
    if (trial % 10 == 1) axes[1] = axes[0] * 0.5;  // a hull of fewer corners
    const glm::dvec2 centre(uniform(-0.3, 0.3), uniform(-0.3, 0.3));
    std::array<glm::dvec2, 8> corners;
    for (int i = 0; i < 8; ++i) {
      corners[i] = centre + ((i & 1) ? 0.5 : -0.5) * axes[0] + ((i & 2) ? 0.5 : -0.5) * axes[1] +
                   ((i & 4) ? 0.5 : -0.5) * axes[2];
    }
    if (trial % 10 == 2) {  // corners on pixel centres: the edges pass through them
      for (auto& c : corners) c = glm::round((c + 1.0) * 32.0 - 0.5) / 32.0 + (0.5 / 32.0) - 1.0;
    }
    for (int size : {1, 7, 64}) {
      const int expected = coveragePixelsOneByOne(corners, size);
      ASSERT_EQ(boxCoveragePixels(corners, size), expected) << "trial " << trial << " size " << size;
      nonzero += expected > 0 ? 1 : 0;
    }
  }
  EXPECT_GT(nonzero, 800);  // the cases are not all empty
}

TEST(BuilderVisibility, AFlatSquareIsOpaqueFaceOnAndEmptyEdgeOn) {
  const Mesh m = flatSquare();
  VisibilityCoefficients v;
  TESSERA_COMPUTE_OR_SKIP(m, bounds(m), v)
  const auto& dirs = dataset::sampleDirections();
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    const double z = std::abs(dirs[k].z);
    if (z > 0.5) {
      EXPECT_GE(v[k], 245) << "direction " << k;  // the box is the square: full coverage
    }
    if (z < 1e-6) {
      EXPECT_LE(v[k], 20) << "direction " << k;  // edge-on
    }
  }
}

TEST(BuilderVisibility, ASparseLeafIsMostlySeeThrough) {
  Mesh m;
  for (int i = 0; i < 4; ++i) {  // four thin slivers across a 10 m box
    const double o = 1.0 + 2.0 * i;
    addQuad(m, {o, 0, o}, {o + 0.05, 0, o}, {o + 0.05, 10, o + 0.05}, {o, 10, o + 0.05});
  }
  Box3 box;
  box.extend(glm::dvec3(0.0));
  box.extend(glm::dvec3(10.0));
  VisibilityCoefficients v;
  TESSERA_COMPUTE_OR_SKIP(m, box, v)
  for (std::size_t k = 0; k < v.size(); ++k) EXPECT_LE(v[k], 60) << "direction " << k;
}

// A bundle of thin tubes across a 2 m box (the plant's pipes).
Mesh thinTubes(int tubes, double radius) {
  Mesh m;
  const double pi = 3.14159265358979323846;
  constexpr int kSides = 8, kRings = 24;
  for (int t = 0; t < tubes; ++t) {
    const double cy = -0.9 + 1.8 * t / (tubes - 1), cz = 0.3 * std::sin(3.0 * t);
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (int r = 0; r <= kRings; ++r) {
      for (int s = 0; s < kSides; ++s) {
        const double a = 2 * pi * s / kSides;
        m.positions.emplace_back(-1.0 + 2.0 * r / kRings, cy + radius * std::cos(a), cz + radius * std::sin(a));
      }
    }
    for (int r = 0; r < kRings; ++r) {
      for (int s = 0; s < kSides; ++s) {
        const auto i = [&](int rr, int ss) { return base + static_cast<std::uint32_t>(rr * kSides + ss % kSides); };
        m.indices.insert(m.indices.end(),
                         {i(r, s), i(r + 1, s), i(r + 1, s + 1), i(r, s), i(r + 1, s + 1), i(r, s + 1)});
      }
    }
  }
  return m;
}

TEST(BuilderVisibility, TheLeafProxyIsCoarseOnASmoothSurfaceAndFineOnThinTubes) {
  Box3 box;
  box.extend(glm::dvec3(-1.0));
  box.extend(glm::dvec3(1.0));  // a pixel of its 64x64 view is 2/64 m
  const std::vector<float> errors{0.f};
  {
    const Mesh ball = sphere(160, 320);  // a smooth closed surface
    const Mesh fine = coverageProxy(ball, box, kCoverageProxyPixels);
    const Mesh coarse = coverageProxy(ball, box, kCoarseProxyPixels);
    EXPECT_GE(surfaceArea(coarse), kCoarseProxyMinArea * surfaceArea(ball));
    const Mesh chosen = leafCoverageProxy({&ball}, errors, box);
    EXPECT_EQ(chosen.triangleCount(), coarse.triangleCount());
    EXPECT_LT(chosen.triangleCount(), fine.triangleCount() / 2) << "the coarse proxy draws a quarter as many";
  }
  {
    const Mesh tubes = thinTubes(30, 0.02);  // 1.3 pixels across
    const Mesh fine = coverageProxy(tubes, box, kCoverageProxyPixels);
    const Mesh coarse = coverageProxy(tubes, box, kCoarseProxyPixels);
    EXPECT_LT(surfaceArea(coarse), kCoarseProxyMinArea * surfaceArea(tubes))
        << "clustering at 2 pixels flattens the tubes";
    const Mesh chosen = leafCoverageProxy({&tubes}, errors, box);
    EXPECT_EQ(chosen.triangleCount(), fine.triangleCount());
    EXPECT_EQ(chosen.positions, fine.positions);
  }
}

TEST(BuilderVisibility, NormalConesOfAFlatPatchAndAClosedSphere) {
  Mesh patch;
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 4; ++x) addQuad(patch, {x, y, 2}, {x + 1, y, 2}, {x + 1, y + 1, 2}, {x, y + 1, 2});
  }
  const NormalCone flat = computeNormalCone(patch);
  EXPECT_GT(flat.cos_half_angle, 0.999f);
  EXPECT_NEAR(flat.axis.z, 1.0f, 1e-5f);
  EXPECT_NEAR(flat.axis.x, 0.0f, 1e-5f);
  EXPECT_EQ(computeNormalCone(sphere(12, 16)).cos_half_angle, -1.0f);
}

TEST(BuilderVisibility, LeavesAreMeasuredAndInnerNodesBoundTheirChildren) {
  const fs::path dir = fs::temp_directory_path() / ("tessera_visibility_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  PlantOptions po;
  po.target_triangles = 20000;
  po.seed = 5;
  MeshTriangleSource source(generatePlant(po), "plant");
  BuildOptions o;
  o.output_dir = (dir / "d.tess").string();
  o.max_triangles_per_leaf = 1500;
  o.memory_bytes = 512u << 20;  // over the floor (BuildOptions::memory_bytes) for the threads used here
  o.threads = 2;                // not the host's count: the floor grows with it
  BuildSummary s;
  std::string error;
  ASSERT_TRUE(buildDataset(source, o, s, error)) << error;
  dataset::DatasetReader reader;
  ASSERT_TRUE(reader.open(o.output_dir, error)) << error;
  const auto& nodes = reader.hierarchy().nodes;
  if (!s.visibility_note.empty()) {
    EXPECT_EQ(s.visibility_leaves, 0u);
    fs::remove_all(dir);
    if (noGlContext(s.visibility_note)) GTEST_SKIP() << s.visibility_note;
    FAIL() << "the build's coverage pass failed with a GL context: " << s.visibility_note;
  }
  EXPECT_EQ(s.visibility_leaves, s.leaves);
  bool some_below_255 = false;
  for (const auto& n : nodes) {
    for (std::uint32_t c = n.first_child; c < n.first_child + n.child_count; ++c) {
      for (std::size_t k = 0; k < dataset::kVisibilitySamples; ++k) {
        EXPECT_GE(n.visibility[k], nodes[c].visibility[k]);
      }
    }
    if (n.child_count == 0) {
      for (std::uint8_t v : n.visibility) some_below_255 |= v < 255;
    } else {
      EXPECT_EQ(n.cone_cos, -1.0f);
    }
  }
  EXPECT_TRUE(some_below_255);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tessera::builder
