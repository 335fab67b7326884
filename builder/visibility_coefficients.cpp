// Visibility coefficients (iWalk, 000 ch. 3.2) and normal cones of a leaf.
// The view along a sample direction is orthographic, its window fitted to
// the box's projection (the camera axes of lookAt from that direction).
// The 20 directions are 10 opposite pairs (a dodecahedron is centrally
// symmetric), and an orthographic view along -d with no culling is the
// view along d mirrored left to right (lookAt flips the right axis and
// keeps up; the box's window mirrors with it), so the same pixel centres
// are covered, geometry and box alike: one view of each pair is drawn and
// its coefficient is both. The 10 views of a leaf are drawn by one
// instanced draw into the 64x64 tiles of a 5x2 atlas (a pixel of gutter
// around each) of one 8-bit channel, with no depth test, lighting or
// culling (coverage is all that is counted), and read back once. Positions
// go up as floats relative to the box centre. The box's own coverage is the
// convex hull of its projected corners, counted on the CPU at the same
// pixel centres. Cost per leaf: one upload, one draw of 10 x its
// triangles, one 330x132 readback.
#include "builder/visibility_coefficients.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <vector>

#include <GL/gl.h>
#include <GL/glext.h>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include <meshoptimizer.h>

#include "builder/lod_simplifier.h"
#include "common/camera.h"
#include "render/gl_common.h"
#include "render/platform.h"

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

double hullCross(const glm::dvec2& o, const glm::dvec2& a, const glm::dvec2& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

ProjectedHull projectedHull(const std::array<glm::dvec2, 8>& corners) {
  // Andrew's monotone chain.
  std::array<glm::dvec2, 8> p = corners;
  std::sort(p.begin(), p.end(),
            [](const glm::dvec2& a, const glm::dvec2& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  ProjectedHull h;
  int k = 0;
  for (int i = 0; i < 8; ++i) {
    while (k >= 2 && hullCross(h.points[k - 2], h.points[k - 1], p[i]) <= 0) --k;
    h.points[k++] = p[i];
  }
  for (int i = 6, lower = k + 1; i >= 0; --i) {
    while (k >= lower && hullCross(h.points[k - 2], h.points[k - 1], p[i]) <= 0) --k;
    h.points[k++] = p[i];
  }
  h.edges = k - 1 >= 3 ? k - 1 : 0;  // the last point repeats the first
  return h;
}

int boxCoveragePixels(const std::array<glm::dvec2, 8>& corners_ndc, int size) {
  const ProjectedHull h = projectedHull(corners_ndc);
  const auto& hull = h.points;
  const int m = h.edges;
  if (m == 0) return 0;
  // Per row, each edge's test is monotone in x (q.x grows with x and every
  // rounding is monotone), so the centres inside form one run: its ends
  // are found by bisection, edge by edge, with the very test a per-pixel
  // loop would make (the same count; at most 7 tests an edge and row
  // instead of 64).
  const auto pixelCentre = [size](int i) { return (i + 0.5) / size * 2.0 - 1.0; };
  int count = 0;
  for (int y = 0; y < size; ++y) {
    const double py = pixelCentre(y);
    int first = 0, last = size - 1;  // the run so far, inclusive
    for (int e = 0; e < m && first <= last; ++e) {
      const auto inside = [&](int x) { return hullCross(hull[e], hull[e + 1], glm::dvec2(pixelCentre(x), py)) >= 0; };
      const double dy = hull[e + 1].y - hull[e].y;
      if (dy == 0.0) {  // the test does not depend on x
        if (!inside(first)) first = last + 1;
        continue;
      }
      if (dy > 0.0) {  // true up to some x: the last inside in [first, last]
        if (!inside(first)) {
          first = last + 1;
          continue;
        }
        int lo = first, hi = last;  // inside(lo)
        while (lo < hi) {
          const int mid = lo + (hi - lo + 1) / 2;
          if (inside(mid)) lo = mid;
          else hi = mid - 1;
        }
        last = lo;
      } else {  // true from some x on: the first inside in [first, last]
        if (!inside(last)) {
          first = last + 1;
          continue;
        }
        int lo = first, hi = last;  // inside(hi)
        while (lo < hi) {
          const int mid = lo + (hi - lo) / 2;
          if (inside(mid)) hi = mid;
          else lo = mid + 1;
        }
        first = hi;
      }
    }
    count += std::max(0, last - first + 1);
  }
  return count;
}

double coveragePixelMetres(const Box3& box) {
  const glm::dvec3 e = box.size();
  double ext[3] = {e.x, e.y, e.z};
  std::sort(ext, ext + 3);
  return ext[1] / VisibilityRenderer::kSize;
}

std::size_t coverageProxyLevel(const std::vector<float>& errors_m, const Box3& box, double pixels) {
  const double limit = pixels * coveragePixelMetres(box);
  std::size_t level = 0;
  while (level + 1 < errors_m.size() && errors_m[level + 1] <= limit) ++level;
  return level;
}

Mesh coverageProxy(const Mesh& mesh, const Box3& box, double pixels) {
  Mesh out;
  const glm::dvec3 e = box.size();
  if (mesh.triangleCount() == 0 || !(std::max({e.x, e.y, e.z}) > 0.0) || !(pixels > 0.0)) {
    out.positions = mesh.positions;
    out.indices = mesh.indices;
    return out;
  }
  // meshopt's error is relative to the largest extent of the mesh.
  const double pixel_m = coveragePixelMetres(box);
  const glm::dvec3 mesh_extent = bounds(mesh).size();
  const double largest = std::max({mesh_extent.x, mesh_extent.y, mesh_extent.z});
  const float relative = largest > 0 ? static_cast<float>(pixels * pixel_m / largest) : 0.f;
  const glm::dvec3 centre = box.center();
  std::vector<float> xyz(3 * mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const glm::dvec3 p = mesh.positions[v] - centre;
    xyz[3 * v] = static_cast<float>(p.x), xyz[3 * v + 1] = static_cast<float>(p.y),
            xyz[3 * v + 2] = static_cast<float>(p.z);
  }
  std::vector<unsigned int> dst(mesh.indices.size());
  std::size_t n = mesh.indices.size();
  if (relative >= 1e-3f) {  // meshopt's finest grid is 1/1000 of the extent: finer than that, draw it all
    n = meshopt_simplifySloppy(dst.data(), mesh.indices.data(), mesh.indices.size(), xyz.data(), mesh.positions.size(),
                               12, 0, relative, nullptr);
  }
  if (n == 0 || n == mesh.indices.size()) {
    out.positions = mesh.positions;
    out.indices = mesh.indices;
    return out;
  }
  dst.resize(n);
  out.positions = mesh.positions;
  out.indices.assign(dst.begin(), dst.end());
  compactVertices(out);
  return out;
}

Mesh leafCoverageProxy(const std::vector<const Mesh*>& levels, const std::vector<float>& errors_m, const Box3& box) {
  assert(!levels.empty() && levels.size() == errors_m.size());
  const Mesh& fine_source = *levels[coverageProxyLevel(errors_m, box, kCoverageProxyPixels)];
  Mesh coarse = coverageProxy(*levels[coverageProxyLevel(errors_m, box, kCoarseProxyPixels)], box, kCoarseProxyPixels);
  if (coarse.triangleCount() > 0 && surfaceArea(coarse) >= kCoarseProxyMinArea * surfaceArea(fine_source))
    return coarse;
  return coverageProxy(fine_source, box, kCoverageProxyPixels);
}

void mergeVisibility(VisibilityCoefficients& into, const VisibilityCoefficients& child) {
  for (std::size_t k = 0; k < into.size(); ++k) into[k] = std::max(into[k], child[k]);
}

namespace {

constexpr std::size_t kViews = dataset::kVisibilitySamples / 2;  // one of each opposite pair
constexpr int kColumns = 5, kRows = 2;                           // 10 tiles
constexpr int kGutter = 1;
constexpr int kPitch = VisibilityRenderer::kSize + 2 * kGutter;
constexpr int kAtlasWidth = kColumns * kPitch, kAtlasHeight = kRows * kPitch;
static_assert(kColumns * kRows >= static_cast<int>(kViews));

// The drawn directions: each that comes before its opposite in
// sampleDirections(), with the index of that opposite.
struct View {
  std::size_t direction, opposite;
};
const std::array<View, kViews>& drawnViews() {
  static const std::array<View, kViews> views = [] {
    const auto& dirs = dataset::sampleDirections();
    std::array<View, kViews> v{};
    std::size_t n = 0;
    for (std::size_t k = 0; k < dirs.size(); ++k) {
      const std::size_t opposite = dataset::nearestSampleDirection(-dirs[k]);
      if (k < opposite && n < kViews) v[n++] = {k, opposite};
    }
    return v;
  }();
  return views;
}

const char* const kVertexShader = R"(#version 450 core
layout(location = 0) in vec3 position;  // metres from the box centre
uniform vec4 u_x[10];  // atlas clip x = dot(u_x.xyz, position) + u_x.w, per direction
uniform vec4 u_y[10];
void main() {
  vec4 x = u_x[gl_InstanceID], y = u_y[gl_InstanceID];
  gl_Position = vec4(dot(x.xyz, position) + x.w, dot(y.xyz, position) + y.w, 0.0, 1.0);
}
)";

const char* const kFragmentShader = R"(#version 450 core
layout(location = 0) out float o_covered;
void main() { o_covered = 1.0; }
)";

}  // namespace

struct VisibilityRenderer::Impl {
  std::unique_ptr<Platform> platform;
  GLuint program = 0, framebuffer = 0, target = 0, vertex_array = 0, vertices = 0, indices = 0;
  GLint u_x = -1, u_y = -1;
  std::size_t vertex_capacity = 0, index_capacity = 0;  // bytes
  std::vector<float> xyz;
  std::vector<std::uint8_t> pixels;

  bool init(std::string& error) {
    if (!gl::compileProgram(kVertexShader, kFragmentShader, program, error)) {
      error = "coverage " + error;  // "coverage vertex shader does not compile: <log>"
      return false;
    }
    u_x = glGetUniformLocation(program, "u_x");
    u_y = glGetUniformLocation(program, "u_y");
    glCreateTextures(GL_TEXTURE_2D, 1, &target);
    glTextureStorage2D(target, 1, GL_R8, kAtlasWidth, kAtlasHeight);
    glCreateFramebuffers(1, &framebuffer);
    glNamedFramebufferTexture(framebuffer, GL_COLOR_ATTACHMENT0, target, 0);
    if (glCheckNamedFramebufferStatus(framebuffer, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      error = "coverage framebuffer (R8, " + std::to_string(kAtlasWidth) + "x" + std::to_string(kAtlasHeight) +
              ") is incomplete";
      return false;
    }
    glCreateVertexArrays(1, &vertex_array);
    glCreateBuffers(1, &vertices);
    glCreateBuffers(1, &indices);
    glEnableVertexArrayAttrib(vertex_array, 0);
    glVertexArrayAttribFormat(vertex_array, 0, 3, GL_FLOAT, GL_FALSE, 0);
    glVertexArrayAttribBinding(vertex_array, 0, 0);
    glVertexArrayVertexBuffer(vertex_array, 0, vertices, 0, 12);
    glVertexArrayElementBuffer(vertex_array, indices);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_CULL_FACE);  // coverage from both sides
    glDisable(GL_BLEND);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    const GLenum err = glGetError();
    if (err != GL_NO_ERROR) {
      error = "coverage pass setup failed: GL error " + std::to_string(err);
      return false;
    }
    return true;
  }

  // Uploads the buffers, growing them by doubling.
  void upload(GLuint buffer, std::size_t& capacity, const void* data, std::size_t bytes) {
    if (bytes > capacity) {
      capacity = std::max(bytes, 2 * capacity);
      glNamedBufferData(buffer, static_cast<GLsizeiptr>(capacity), nullptr, GL_STREAM_DRAW);
    }
    glNamedBufferSubData(buffer, 0, static_cast<GLsizeiptr>(bytes), data);
  }
};

VisibilityRenderer::VisibilityRenderer() = default;
VisibilityRenderer::~VisibilityRenderer() = default;

bool VisibilityRenderer::ensureContext() {
  if (impl_) return true;
  if (failed_) return false;
  auto impl = std::make_unique<Impl>();
  impl->platform = makeHeadlessPlatform();
  std::string error;
  if (!impl->platform || !impl->platform->init(kAtlasWidth, kAtlasHeight, error)) {
    failed_ = true;
    reason_ = "no headless GL context: " + (error.empty() ? std::string("no platform") : error);
    return false;
  }
  if (!impl->init(error)) {
    failed_ = true;
    reason_ = error;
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
  Impl& g = *impl_;
  const glm::dvec3 center = box.center();
  g.xyz.resize(3 * mesh.positions.size());
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const glm::dvec3 p = mesh.positions[v] - center;
    g.xyz[3 * v] = static_cast<float>(p.x), g.xyz[3 * v + 1] = static_cast<float>(p.y),
              g.xyz[3 * v + 2] = static_cast<float>(p.z);
  }
  g.upload(g.vertices, g.vertex_capacity, g.xyz.data(), g.xyz.size() * sizeof(float));
  g.upload(g.indices, g.index_capacity, mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));

  const auto& dirs = dataset::sampleDirections();
  const auto& views = drawnViews();
  std::array<glm::dvec3, 8> corners;
  for (int i = 0; i < 8; ++i) {
    corners[i] =
        glm::dvec3((i & 1) ? box.max.x : box.min.x, (i & 2) ? box.max.y : box.min.y, (i & 4) ? box.max.z : box.min.z) -
        center;
  }
  std::array<float, 4 * kViews> ux{}, uy{};
  std::array<int, kViews> box_pixels{};
  for (std::size_t k = 0; k < kViews; ++k) {
    const glm::dvec3 d = glm::normalize(glm::dvec3(dirs[views[k].direction]));
    const glm::dvec3 up = std::abs(d.z) < 0.9 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, 1, 0);
    const glm::dmat3 rotation(viewRotation(lookAt(center + d * diag, center, up, 0.01)));
    // View x and y of a vector v are (rotation * v).x and .y: rows 0 and 1.
    const glm::dvec3 right_axis(rotation[0][0], rotation[1][0], rotation[2][0]);
    const glm::dvec3 up_axis(rotation[0][1], rotation[1][1], rotation[2][1]);
    std::array<glm::dvec2, 8> on_view;
    double l = 1e300, r = -1e300, b = 1e300, t = -1e300;
    for (int i = 0; i < 8; ++i) {
      on_view[i] = glm::dvec2(glm::dot(corners[i], right_axis), glm::dot(corners[i], up_axis));
      l = std::min(l, on_view[i].x), r = std::max(r, on_view[i].x);
      b = std::min(b, on_view[i].y), t = std::max(t, on_view[i].y);
    }
    // A flat box seen edge-on projects to a segment: widen the window a
    // little so the mapping stays finite (its hull then covers ~no pixel).
    const double min_extent = 1e-3 * std::max(r - l, t - b) + 1e-12 * diag;
    if (r - l < min_extent) {
      const double m = 0.5 * (l + r);
      l = m - 0.5 * min_extent;
      r = m + 0.5 * min_extent;
    }
    if (t - b < min_extent) {
      const double m = 0.5 * (b + t);
      b = m - 0.5 * min_extent;
      t = m + 0.5 * min_extent;
    }
    std::array<glm::dvec2, 8> ndc;
    for (int i = 0; i < 8; ++i) {
      ndc[i] = glm::dvec2((on_view[i].x - l) / (r - l) * 2.0 - 1.0, (on_view[i].y - b) / (t - b) * 2.0 - 1.0);
    }
    box_pixels[k] = boxCoveragePixels(ndc, kSize);
    // View coordinate -> tile pixel -> atlas clip coordinate, as one affine map.
    const double ox = (static_cast<int>(k) % kColumns) * kPitch + kGutter;
    const double oy = (static_cast<int>(k) / kColumns) * kPitch + kGutter;
    const double sx = kSize / (r - l) * 2.0 / kAtlasWidth, sy = kSize / (t - b) * 2.0 / kAtlasHeight;
    const double cx = (ox - l * kSize / (r - l)) * 2.0 / kAtlasWidth - 1.0;
    const double cy = (oy - b * kSize / (t - b)) * 2.0 / kAtlasHeight - 1.0;
    for (int a = 0; a < 3; ++a) {
      ux[4 * k + a] = static_cast<float>(right_axis[a] * sx);
      uy[4 * k + a] = static_cast<float>(up_axis[a] * sy);
    }
    ux[4 * k + 3] = static_cast<float>(cx);
    uy[4 * k + 3] = static_cast<float>(cy);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, g.framebuffer);
  glViewport(0, 0, kAtlasWidth, kAtlasHeight);
  const GLfloat zero[4] = {0, 0, 0, 0};
  glClearNamedFramebufferfv(g.framebuffer, GL_COLOR, 0, zero);
  glUseProgram(g.program);
  glUniform4fv(g.u_x, static_cast<GLsizei>(kViews), ux.data());
  glUniform4fv(g.u_y, static_cast<GLsizei>(kViews), uy.data());
  glBindVertexArray(g.vertex_array);
  glDrawElementsInstanced(GL_TRIANGLES, static_cast<GLsizei>(mesh.indices.size()), GL_UNSIGNED_INT, nullptr,
                          static_cast<GLsizei>(kViews));
  g.pixels.resize(static_cast<std::size_t>(kAtlasWidth) * kAtlasHeight);
  glReadPixels(0, 0, kAtlasWidth, kAtlasHeight, GL_RED, GL_UNSIGNED_BYTE, g.pixels.data());
  for (std::size_t k = 0; k < kViews; ++k) {
    if (box_pixels[k] == 0) {
      out[views[k].direction] = out[views[k].opposite] = 0;
      continue;
    }
    const int ox = (static_cast<int>(k) % kColumns) * kPitch + kGutter;
    const int oy = (static_cast<int>(k) / kColumns) * kPitch + kGutter;
    int geometry_pixels = 0;
    for (int y = 0; y < kSize; ++y) {
      const std::uint8_t* row = g.pixels.data() + static_cast<std::size_t>(oy + y) * kAtlasWidth + ox;
      for (int x = 0; x < kSize; ++x) geometry_pixels += row[x] != 0 ? 1 : 0;
    }
    const double ratio = std::min(1.0, static_cast<double>(geometry_pixels) / box_pixels[k]);
    out[views[k].direction] = out[views[k].opposite] = static_cast<std::uint8_t>(std::lround(ratio * 255.0));
  }
  return true;
}

}  // namespace tessera::builder
