// Visibility coefficients (iWalk, 000 ch. 3.2) and normal cones of a leaf.
// The "orthographic" view along a sample direction is a perspective camera
// 1000 box diagonals away whose frustum is fitted to the box's projection:
// the perspective distortion across the box is about 1e-3 (well under a
// pixel at 64x64), and relative-to-eye rendering keeps float precision. The
// box's own coverage is the convex hull of its projected corners, counted
// on the CPU at the same pixel centres.
#include "preprocess/builder/visibility_coefficients.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "common/camera.h"
#include "server/render/platform.h"
#include "server/render/scene_renderer.h"

namespace tessera::builder {

NormalCone computeNormalCone(const Mesh& mesh) {
  NormalCone cone;
  const std::size_t n = mesh.triangleCount();
  glm::dvec3 sum(0.0);
  double total = 0.0;
  auto faceCross = [&](std::size_t t) {
    const glm::dvec3& a = mesh.positions[mesh.indices[3 * t]];
    const glm::dvec3& b = mesh.positions[mesh.indices[3 * t + 1]];
    const glm::dvec3& c = mesh.positions[mesh.indices[3 * t + 2]];
    return glm::cross(b - a, c - a);  // 2 * area * unit normal
  };
  for (std::size_t t = 0; t < n; ++t) {
    const glm::dvec3 cr = faceCross(t);
    sum += cr;
    total += glm::length(cr);
  }
  const double len = glm::length(sum);
  if (!(total > 0.0) || !(len > 1e-9 * total)) return cone;  // closed or empty: no culling
  const glm::dvec3 axis = sum / len;
  double min_cos = 1.0;
  for (std::size_t t = 0; t < n; ++t) {
    const glm::dvec3 cr = faceCross(t);
    const double l = glm::length(cr);
    if (!(l > 0.0)) continue;  // degenerate faces have no normal to bound
    min_cos = std::min(min_cos, glm::dot(cr, axis) / l);
  }
  if (min_cos < 0.0) return cone;  // spread over 90 degrees
  cone.axis = glm::vec3(axis);
  // A little margin so that the float axis still bounds every face.
  cone.cos_half_angle = static_cast<float>(std::max(0.0, min_cos - 1e-5));
  return cone;
}

int boxCoveragePixels(const std::array<glm::dvec2, 8>& corners_ndc, int size) {
  // Convex hull (Andrew's monotone chain), counter-clockwise.
  std::array<glm::dvec2, 8> p = corners_ndc;
  std::sort(p.begin(), p.end(), [](const glm::dvec2& a, const glm::dvec2& b) {
    return a.x < b.x || (a.x == b.x && a.y < b.y);
  });
  auto cross = [](const glm::dvec2& o, const glm::dvec2& a, const glm::dvec2& b) {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
  };
  std::array<glm::dvec2, 17> hull;
  int k = 0;
  for (int i = 0; i < 8; ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  for (int i = 6, lower = k + 1; i >= 0; --i) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  const int m = k - 1;  // the last point repeats the first
  if (m < 3) return 0;
  int count = 0;
  for (int y = 0; y < size; ++y) {
    const double py = (y + 0.5) / size * 2.0 - 1.0;
    for (int x = 0; x < size; ++x) {
      const glm::dvec2 q((x + 0.5) / size * 2.0 - 1.0, py);
      bool inside = true;
      for (int e = 0; e < m && inside; ++e) inside = cross(hull[e], hull[e + 1], q) >= 0;
      count += inside ? 1 : 0;
    }
  }
  return count;
}

void mergeVisibility(VisibilityCoefficients& into, const VisibilityCoefficients& child) {
  for (std::size_t k = 0; k < into.size(); ++k) into[k] = std::max(into[k], child[k]);
}

struct VisibilityRenderer::Impl {
  std::unique_ptr<Platform> platform;
  SceneRenderer renderer;
  Mesh flat;  // the leaf's positions and indices, white, one normal: geometry pixels are grey
};

VisibilityRenderer::VisibilityRenderer() = default;
VisibilityRenderer::~VisibilityRenderer() = default;

bool VisibilityRenderer::ensureContext() {
  if (impl_) return true;
  if (failed_) return false;
  auto impl = std::make_unique<Impl>();
  impl->platform = makeHeadlessPlatform();
  std::string error;
  if (!impl->platform || !impl->platform->init(kSize, kSize, error)) {
    failed_ = true;
    reason_ = "no headless GL context: " + (error.empty() ? std::string("no platform") : error);
    return false;
  }
  if (!impl->renderer.init(kSize, kSize, error)) {
    failed_ = true;
    reason_ = "renderer init failed: " + error;
    return false;
  }
  impl_ = std::move(impl);
  return true;
}

bool VisibilityRenderer::compute(const Mesh& mesh, const Box3& box, VisibilityCoefficients& out) {
  if (!ensureContext()) return false;
  const double diag = glm::length(box.size());
  if (box.empty() || !(diag > 0.0) || !std::isfinite(diag) || mesh.triangleCount() == 0) {
    out.fill(255);  // nothing to measure: never cull on it
    return true;
  }
  Mesh& flat = impl_->flat;
  flat.positions = mesh.positions;
  flat.indices = mesh.indices;
  flat.normals.assign(flat.positions.size(), glm::vec3(0.0f, 0.0f, 1.0f));
  flat.colors.assign(flat.positions.size(), Rgba8{});
  impl_->renderer.setMesh(flat);

  const glm::dvec3 center = box.center();
  const double distance = 1000.0 * diag;
  const auto& dirs = dataset::sampleDirections();
  std::array<glm::dvec3, 8> corners;
  for (int i = 0; i < 8; ++i) {
    corners[i] = glm::dvec3((i & 1) ? box.max.x : box.min.x, (i & 2) ? box.max.y : box.min.y,
                            (i & 4) ? box.max.z : box.min.z);
  }
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    const glm::dvec3 d = glm::normalize(glm::dvec3(dirs[k]));
    const glm::dvec3 up = std::abs(d.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, 1, 0);
    const Camera camera = lookAt(center + d * distance, center, up, 0.01);
    const glm::dmat3 rotation(viewRotation(camera));
    Frustum f;
    f.near_m = distance - diag;
    f.far_m = distance + diag;
    std::array<glm::dvec2, 8> on_near;
    double l = 1e300, r = -1e300, b = 1e300, t = -1e300;
    for (int i = 0; i < 8; ++i) {
      const glm::dvec3 p = rotation * (corners[i] - camera.position);
      on_near[i] = glm::dvec2(p.x, p.y) * (f.near_m / -p.z);
      l = std::min(l, on_near[i].x);
      r = std::max(r, on_near[i].x);
      b = std::min(b, on_near[i].y);
      t = std::max(t, on_near[i].y);
    }
    // A flat box seen edge-on projects to a segment: widen the window a
    // little so the frustum stays valid (its hull then covers ~no pixel).
    const double min_extent = 1e-3 * std::max(r - l, t - b) + 1e-12 * f.near_m;
    if (r - l < min_extent) { const double m = 0.5 * (l + r); l = m - 0.5 * min_extent; r = m + 0.5 * min_extent; }
    if (t - b < min_extent) { const double m = 0.5 * (b + t); b = m - 0.5 * min_extent; t = m + 0.5 * min_extent; }
    f.left = l;
    f.right = r;
    f.bottom = b;
    f.top = t;
    std::array<glm::dvec2, 8> ndc;
    for (int i = 0; i < 8; ++i) {
      ndc[i] = glm::dvec2((on_near[i].x - l) / (r - l) * 2.0 - 1.0, (on_near[i].y - b) / (t - b) * 2.0 - 1.0);
    }
    const int box_pixels = boxCoveragePixels(ndc, kSize);
    if (box_pixels == 0) {
      out[k] = 0;
      continue;
    }
    impl_->renderer.draw(camera, f);
    const RgbImage image = impl_->renderer.readback();
    int geometry_pixels = 0;
    for (std::size_t p = 0; p + 2 < image.pixels.size(); p += 3) {
      // The background is not grey; white geometry under any light is.
      geometry_pixels += (image.pixels[p] == image.pixels[p + 1] && image.pixels[p + 1] == image.pixels[p + 2]) ? 1 : 0;
    }
    const double ratio = std::min(1.0, static_cast<double>(geometry_pixels) / box_pixels);
    out[k] = static_cast<std::uint8_t>(std::lround(ratio * 255.0));
  }
  return true;
}

}  // namespace tessera::builder
