// The renderer of point datasets (point_renderer.h).
#include "render/point_renderer.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <unordered_map>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "render/gl_common.h"

namespace tessera {
namespace {

// 32 bytes a point: offset from the node origin, radius, normal
// (GL_INT_2_10_10_10_REV; 0 for none), RGBA8, weight, scalar.
struct SplatVertex {
  float offset[3];
  float radius;
  std::uint32_t normal;
  std::uint8_t color[4];
  float weight;
  float scalar;
};
static_assert(sizeof(SplatVertex) == 32);

constexpr GLint kModelView = 0, kProjection = 1, kPixelScale = 2, kViewport = 3, kScalarRange = 4, kColorSource = 5,
                kMode = 6, kExposure = 7, kSizeScale = 8, kFrustumWindow = 9, kNear = 10, kAsPoints = 11, kSorted = 12,
                kOrderFirst = 13, kOpacity = 14;
// Shader storage bindings of the sorted draw: a level's splats, the order.
constexpr GLuint kSplatBinding = 1, kOrderBinding = 2;

const char* const kSplatVertexShader = R"(#version 450 core
layout(location = 0) in vec3 a_offset;  // metres from the node origin
layout(location = 1) in float a_radius;
layout(location = 2) in vec4 a_normal;  // world frame; zero: none
layout(location = 3) in vec4 a_color;
layout(location = 4) in float a_weight;
layout(location = 5) in float a_scalar;
layout(location = 0) uniform mat4 u_model_view;  // view rotation * (origin - eye)
layout(location = 1) uniform mat4 u_projection;
layout(location = 2) uniform float u_pixel_scale;  // pixels per unit of (size / depth)
layout(location = 3) uniform vec2 u_viewport;
layout(location = 4) uniform vec2 u_scalar_range;
layout(location = 5) uniform int u_color_source;  // 0 colours, 1 scalar, 2 grey
layout(location = 6) uniform int u_mode;          // 0 opaque, 1 additive, 2 blended
layout(location = 7) uniform float u_exposure;
layout(location = 8) uniform float u_size_scale;
layout(location = 11) uniform int u_as_points;  // 1: one GL point a splat (a level whose splats are all under a pixel)
// 1: the splats are read from the level's buffer in the frame's order (the
// attributes are not bound), splat k of the draw at order[u_order_first + k].
layout(location = 12) uniform int u_sorted;
layout(location = 13) uniform int u_order_first;
layout(location = 14) uniform float u_opacity;
layout(binding = 0) uniform sampler1D u_color_map;
struct Splat {
  float x, y, z, radius;
  uint normal, color;
  float weight, scalar;
};
layout(std430, binding = 1) readonly buffer SplatBuffer { Splat splats[]; };
layout(std430, binding = 2) readonly buffer OrderBuffer { uint order[]; };
out vec2 v_uv;  // the disc is |v_uv| <= 1
flat out vec3 v_color;
flat out float v_alpha;
flat out vec3 v_center;  // camera space
flat out vec3 v_normal;  // camera space
flat out float v_radius;
flat out float v_size;  // projected diameter, pixels
const float kAmbient = 0.25;
void main() {
  vec3 offset = a_offset;
  float radius = a_radius;
  vec4 color = a_color;
  float weight = a_weight, scalar = a_scalar;
  if (u_sorted == 1) {
    Splat s = splats[order[u_order_first + (u_as_points == 1 ? gl_VertexID : gl_InstanceID)]];
    offset = vec3(s.x, s.y, s.z);
    radius = s.radius;
    color = unpackUnorm4x8(s.color);
    weight = s.weight;
    scalar = s.scalar;
  }
  vec3 center = (u_model_view * vec4(offset, 1.0)).xyz;
  radius *= u_size_scale;
  float depth = -center.z;
  vec4 clip = u_projection * vec4(center, 1.0);
  // The projected diameter of the sphere around the disc bounds the disc's
  // at any angle.
  float size = 2.0 * radius * u_pixel_scale / max(depth - radius, 0.5 * depth);
  float half_px = max(0.5 * size, 0.5);  // at least one pixel across: it holds one pixel centre
  vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1)) * 2.0 - 1.0;
  if (u_as_points == 1) {
    corner = vec2(0.0);
    gl_PointSize = 1.0;
  }
  clip.xy += corner * (2.0 * half_px / u_viewport) * clip.w;
  gl_Position = depth > 0.0 && radius > 0.0 ? clip : vec4(0.0, 0.0, 0.0, -1.0);
  v_uv = corner * (half_px / max(0.5 * size, 1e-30));
  vec3 base = u_color_source == 1
                  ? texture(u_color_map, clamp((scalar - u_scalar_range.x) /
                                                   max(u_scalar_range.y - u_scalar_range.x, 1e-30), 0.0, 1.0)).rgb
              : u_color_source == 0 ? color.rgb
                                    : vec3(180.0 / 255.0);
  // Blended splats are read sorted, without their normals: they face the eye.
  vec3 normal = u_sorted == 1 ? vec3(0.0) : mat3(u_model_view) * a_normal.xyz;
  // A splat under a pixel covers one pixel with its area's share.
  float coverage = size < 1.0 ? 0.78539816 * size * size : 1.0;
  if (u_mode == 0) {
    float n2 = dot(normal, normal), c2 = dot(center, center);
    float lambert = n2 > 0.0 && c2 > 0.0 ? abs(dot(normal, -center)) * inversesqrt(n2 * c2) : 1.0;
    v_color = base * (kAmbient + (1.0 - kAmbient) * lambert);
    v_alpha = 1.0;
  } else if (u_mode == 1) {
    v_color = base * (weight * u_exposure * coverage);
    v_alpha = 0.0;  // the float sum's alpha stays 0: the composite adds the light to the sky
  } else {
    // Premultiplied: weight input splats stacked.
    v_alpha = coverage * (1.0 - pow(1.0 - u_opacity, max(weight, 0.0)));
    v_color = base * v_alpha;
  }
  v_center = center;
  v_normal = normal;
  v_radius = radius;
  v_size = size;
}
)";

const char* const kSplatFragmentShader = R"(#version 450 core
in vec2 v_uv;
flat in vec3 v_color;
flat in float v_alpha;
flat in vec3 v_center;
flat in vec3 v_normal;
flat in float v_radius;
flat in float v_size;
layout(location = 1) uniform mat4 u_projection;
layout(location = 3) uniform vec2 u_viewport;
layout(location = 6) uniform int u_mode;
layout(location = 9) uniform vec4 u_window;  // the frustum's left, right, bottom, top at z = -near
layout(location = 10) uniform float u_near;
layout(location = 0) out vec4 o_color;
void main() {
  if (v_size >= 1.0 && dot(v_uv, v_uv) > 1.0) discard;
  float depth = gl_FragCoord.z;
  if (u_mode == 0 && v_size >= 2.0 && dot(v_normal, v_normal) > 0.0) {
    // An oriented disc: where this pixel's ray meets the disc's plane.
    vec2 s = gl_FragCoord.xy / u_viewport;
    vec3 ray = vec3(mix(u_window.x, u_window.y, s.x), mix(u_window.z, u_window.w, s.y), -u_near);
    float facing = dot(ray, v_normal);
    if (facing == 0.0) discard;
    float t = dot(v_center, v_normal) / facing;
    vec3 hit = t * ray;
    if (t <= 0.0 || distance(hit, v_center) > v_radius) discard;
    vec4 clip = u_projection * vec4(hit, 1.0);
    depth = clip.z / clip.w;
  }
  gl_FragDepth = depth;
  o_color = vec4(v_color, v_alpha);
}
)";

// Additive and blended splats gather in a float buffer of premultiplied
// colour (alpha 0 for additive light); this lays it over the sky once, with
// one rounding to 8 bits (blending ONE, ONE_MINUS_SRC_ALPHA into the RGBA8
// target).
const char* const kCompositeVertexShader = R"(#version 450 core
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

const char* const kCompositeFragmentShader = R"(#version 450 core
layout(binding = 0) uniform sampler2D u_sum;
layout(location = 0) out vec4 o_color;
void main() { o_color = texelFetch(u_sum, ivec2(gl_FragCoord.xy), 0); }
)";

}  // namespace

const char* splatModeName(SplatMode mode) {
  switch (mode) {
    case SplatMode::kOpaque:
      return "opaque";
    case SplatMode::kAdditive:
      return "additive";
    case SplatMode::kBlended:
      return "blended";
  }
  return "?";
}

void orderBackToFront(const dataset::Hierarchy& h, const glm::dvec3& eye_m, std::vector<NodeKey>& keys) {
  std::vector<std::pair<double, NodeKey>> keyed;
  keyed.reserve(keys.size());
  for (const NodeKey& k : keys) {
    const glm::dvec3 d = h.nodes[k.node].box.center() - eye_m;
    keyed.emplace_back(glm::dot(d, d), k);
  }
  std::sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first > b.first;
    return a.second.node != b.second.node ? a.second.node < b.second.node : a.second.level < b.second.level;
  });
  for (std::size_t i = 0; i < keys.size(); ++i) keys[i] = keyed[i].second;
}

void backToFrontOrder(std::span<const float> distance, std::vector<std::uint32_t>& counts,
                      std::vector<std::uint32_t>& order) {
  const std::size_t n = distance.size();
  if (n == 0) return;
  const std::size_t first = order.size();
  order.resize(first + n);
  float nearest = std::numeric_limits<float>::infinity(), farthest = 0.0f;
  for (const float d : distance) {
    nearest = std::min(nearest, d);
    farthest = std::max(farthest, d);
  }
  const std::size_t buckets = std::max<std::size_t>(4 * n, 1024);
  counts.assign(buckets + 1, 0);
  const double span = static_cast<double>(farthest) - nearest;
  const double scale = span > 0.0 ? static_cast<double>(buckets - 1) / span : 0.0;
  // Bucket 0 holds the farthest.
  const auto bucket = [&](float d) {
    return std::min(static_cast<std::size_t>((static_cast<double>(farthest) - d) * scale), buckets - 1);
  };
  for (std::size_t i = 0; i < n; ++i) ++counts[bucket(distance[i]) + 1];
  for (std::size_t b = 1; b <= buckets; ++b) counts[b] += counts[b - 1];
  for (std::size_t i = 0; i < n; ++i) order[first + counts[bucket(distance[i])]++] = static_cast<std::uint32_t>(i);
}

bool parseScalarRange(const std::string& text, float& min, float& max) {
  double lo = 0, hi = 0;
  char comma = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%lf %c %lf %c", &lo, &comma, &hi, &extra) != 3 || comma != ',' || !(hi > lo)) {
    return false;
  }
  min = static_cast<float>(lo);
  max = static_cast<float>(hi);
  return true;
}

bool pointStyleFor(const dataset::Hierarchy& h, const PointStyleOptions& o, PointStyle& style, std::string& error) {
  style.mode = o.splats == "additive"  ? SplatMode::kAdditive
               : o.splats == "blended" ? SplatMode::kBlended
               : o.splats == "opaque"  ? SplatMode::kOpaque
               : h.scattered()         ? SplatMode::kAdditive
                                       : SplatMode::kOpaque;
  if (!colorMapByName(o.color_map, style.color_map)) {
    error = "--color-map " + o.color_map + ": no such colour map; known: " + colorMapNames();
    return false;
  }
  style.color_by_scalar = h.hasScalars();
  style.scalar_min = h.scalar_min;
  style.scalar_max = h.scalar_max;
  if (!o.scalar_range.empty() && !parseScalarRange(o.scalar_range, style.scalar_min, style.scalar_max)) {
    error = "--scalar-range " + o.scalar_range + ": expected MIN,MAX with MIN < MAX, e.g. 0,1";
    return false;
  }
  style.exposure = o.exposure;
  style.opacity = o.opacity;
  style.size_scale = o.splat_scale;
  return true;
}

struct PointRenderer::Impl {
  struct Level {
    GLuint buffer = 0;
    GLsizei count = 0;
    glm::dvec3 origin{0.0};
    std::uint64_t bytes = 0;
    std::uint64_t last_used = 0;
    bool has_colors = false, has_scalars = false;
    float max_radius = 0.0f;
    Box3 box;                        // of the splats' centres, relative to the origin
    std::vector<glm::vec3> offsets;  // blended: the centres again, for the sort
    // The buffer holds the splats by radius, smallest first; radius_steps[k]
    // is the largest radius among the first (k + 1) / kRadiusSteps of them.
    static constexpr std::size_t kRadiusSteps = 64;
    std::array<float, kRadiusSteps> radius_steps{};
  };

  gl::RenderTarget target;
  PointStyle style;
  GLuint program = 0, vertex_array = 0, point_array = 0, color_map = 0;
  // Additive mode: the float sum of the splats' light and its composite.
  GLuint sum_texture = 0, sum_framebuffer = 0, composite_program = 0, empty_array = 0;
  bool sum_pending = false;  // splats drawn into the sum since beginFrame(), not yet composited
  // Blended: a draw's order of splats, levels one after another.
  GLuint order_buffer = 0;
  std::vector<std::uint32_t> order, order_counts;
  std::vector<float> distances;  // of a level's splats from the eye, for the sort
  std::unordered_map<std::uint64_t, Level> levels;
  std::uint64_t budget = 0, resident = 0, host = 0, clock = 0;
  std::uint64_t frame_clock = 0;  // the clock at beginFrame(): levels used after it are not evicted
  Camera camera;
  Frustum frustum;
  glm::dmat4 projection{1.0}, view_rotation{1.0};
  std::vector<SplatVertex> staging;
  std::vector<std::uint64_t> by_radius;  // upload's scratch: radius bits << 32 | index, then the index

  ~Impl() {
    for (auto& [key, level] : levels) glDeleteBuffers(1, &level.buffer);
    if (color_map) glDeleteTextures(1, &color_map);
    if (vertex_array) glDeleteVertexArrays(1, &vertex_array);
    if (point_array) glDeleteVertexArrays(1, &point_array);
    if (sum_framebuffer) glDeleteFramebuffers(1, &sum_framebuffer);
    if (sum_texture) glDeleteTextures(1, &sum_texture);
    if (composite_program) glDeleteProgram(composite_program);
    if (empty_array) glDeleteVertexArrays(1, &empty_array);
    if (order_buffer) glDeleteBuffers(1, &order_buffer);
    if (program) glDeleteProgram(program);
  }

  void uploadColorMap() {
    const std::vector<Rgba8> table = style.color_map.table(256);
    if (!color_map) {
      glCreateTextures(GL_TEXTURE_1D, 1, &color_map);
      glTextureStorage1D(color_map, 1, GL_RGBA8, 256);
      glTextureParameteri(color_map, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      glTextureParameteri(color_map, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      glTextureParameteri(color_map, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    }
    glTextureSubImage1D(color_map, 0, 0, 256, GL_RGBA, GL_UNSIGNED_BYTE, table.data());
  }

  // Adds the additive splats' float sum to the target (once a frame).
  void composite() {
    if (!sum_pending) return;
    sum_pending = false;
    target.bindForDrawing();
    glDisable(GL_DEPTH_TEST);
    glDepthMask(GL_FALSE);
    glDisable(GL_CULL_FACE);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glUseProgram(composite_program);
    glBindTextureUnit(0, sum_texture);
    glBindVertexArray(empty_array);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glUseProgram(0);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glEnable(GL_CULL_FACE);
  }

  void releaseLevel(std::unordered_map<std::uint64_t, Level>::iterator it) {
    glDeleteBuffers(1, &it->second.buffer);
    resident -= it->second.bytes;
    host -= 12ull * it->second.offsets.size();
    levels.erase(it);
  }
};

PointRenderer::PointRenderer() : impl_(std::make_unique<Impl>()) {}
PointRenderer::~PointRenderer() = default;

bool PointRenderer::init(int width_px, int height_px, const PointStyle& style, std::uint64_t gpu_bytes,
                         std::string& error) {
  Impl& s = *impl_;
  if (!s.target.create(width_px, height_px, error)) return false;
  if (!gl::compileProgram(kSplatVertexShader, kSplatFragmentShader, s.program, error)) return false;
  // The same attributes twice: one point an instance of the quad, and one
  // point a vertex for levels drawn as GL points.
  for (GLuint* array : {&s.vertex_array, &s.point_array}) {
    glCreateVertexArrays(1, array);
    const GLuint vao = *array;
    const auto attribute = [vao](GLuint index, GLint size, GLenum type, GLboolean normalized, GLuint offset) {
      glEnableVertexArrayAttrib(vao, index);
      glVertexArrayAttribFormat(vao, index, size, type, normalized, offset);
      glVertexArrayAttribBinding(vao, index, 0);
    };
    attribute(0, 3, GL_FLOAT, GL_FALSE, offsetof(SplatVertex, offset));
    attribute(1, 1, GL_FLOAT, GL_FALSE, offsetof(SplatVertex, radius));
    attribute(2, 4, GL_INT_2_10_10_10_REV, GL_TRUE, offsetof(SplatVertex, normal));
    attribute(3, 4, GL_UNSIGNED_BYTE, GL_TRUE, offsetof(SplatVertex, color));
    attribute(4, 1, GL_FLOAT, GL_FALSE, offsetof(SplatVertex, weight));
    attribute(5, 1, GL_FLOAT, GL_FALSE, offsetof(SplatVertex, scalar));
  }
  glVertexArrayBindingDivisor(s.vertex_array, 0, 1);
  glCreateBuffers(1, &s.order_buffer);
  // The float sum of additive and blended splats: 16 bytes a pixel.
  if (!gl::compileProgram(kCompositeVertexShader, kCompositeFragmentShader, s.composite_program, error)) return false;
  glCreateVertexArrays(1, &s.empty_array);
  glCreateTextures(GL_TEXTURE_2D, 1, &s.sum_texture);
  glTextureStorage2D(s.sum_texture, 1, GL_RGBA32F, width_px, height_px);
  glCreateFramebuffers(1, &s.sum_framebuffer);
  glNamedFramebufferTexture(s.sum_framebuffer, GL_COLOR_ATTACHMENT0, s.sum_texture, 0);
  if (glCheckNamedFramebufferStatus(s.sum_framebuffer, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    error = "the splats' RGBA32F framebuffer is incomplete";
    return false;
  }
  s.budget = gpu_bytes;
  setStyle(style);
  const GLenum code = glGetError();
  if (code != GL_NO_ERROR) {
    error = std::string("point renderer set-up: GL error ") + gl::errorName(code);
    return false;
  }
  return true;
}

void PointRenderer::setStyle(const PointStyle& style) {
  // Blended splats keep their positions on the host: levels uploaded under
  // another mode are uploaded again.
  if ((style.mode == SplatMode::kBlended) != (impl_->style.mode == SplatMode::kBlended)) releaseAll();
  impl_->style = style;
  impl_->uploadColorMap();
}

const PointStyle& PointRenderer::style() const { return impl_->style; }

bool PointRenderer::upload(NodeKey key, const glm::dvec3& origin_m, const dataset::NodePoints& points) {
  Impl& s = *impl_;
  if (const auto found = s.levels.find(key.packed()); found != s.levels.end()) {
    found->second.last_used = ++s.clock;
    return true;
  }
  const std::uint64_t bytes = levelBytes(points.size());
  if (bytes > s.budget) return false;
  // Least recently used first; a level kept since this frame began
  // (keep(), upload()) stays, so the frame never loses what it will draw.
  while (s.resident + bytes > s.budget) {
    auto oldest = s.levels.end();
    for (auto it = s.levels.begin(); it != s.levels.end(); ++it) {
      if (it->second.last_used > s.frame_clock) continue;
      if (oldest == s.levels.end() || it->second.last_used < oldest->second.last_used) oldest = it;
    }
    if (oldest == s.levels.end()) return false;
    s.releaseLevel(oldest);
  }
  const std::size_t n = points.size();
  s.staging.resize(n);
  Impl::Level level;
  // Splats by radius, smallest first: a frame draws the prefix under a
  // pixel as GL points (radius_steps says where it ends).
  // Keys of radius bits (non-negative floats order as their bits; -0 as 0)
  // over the index: one sort of plain integers, ties in stored order.
  s.by_radius.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &points.radii[i], 4);
    s.by_radius[i] = static_cast<std::uint64_t>(bits & 0x7fffffffu) << 32 | i;
  }
  std::sort(s.by_radius.begin(), s.by_radius.end());
  for (std::uint64_t& entry : s.by_radius) entry &= 0xffffffffu;
  for (std::size_t step = 1; step <= Impl::Level::kRadiusSteps; ++step) {
    const std::size_t end = n * step / Impl::Level::kRadiusSteps;
    level.radius_steps[step - 1] = end > 0 ? std::abs(points.radii[s.by_radius[end - 1]]) : 0.0f;
  }
  if (s.style.mode == SplatMode::kBlended) {
    level.offsets.resize(n);
    s.host += 12ull * n;
  }
  float max_radius = 0.0f;
  Box3 box;
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = s.by_radius[j];
    max_radius = std::max(max_radius, points.radii[i]);
    box.extend(glm::dvec3(points.positions[i]));
    if (!level.offsets.empty()) level.offsets[j] = points.positions[i];
    SplatVertex& v = s.staging[j];
    std::memcpy(v.offset, &points.positions[i], 12);
    v.radius = points.radii[i];
    v.normal = points.normals.empty() ? 0u : points.normals[i];
    const Rgba8 c = points.colors.empty() ? gl::kDefaultColor : points.colors[i];
    v.color[0] = c.r, v.color[1] = c.g, v.color[2] = c.b, v.color[3] = c.a;
    v.weight = points.weights[i];
    v.scalar = points.scalars.empty() ? 0.0f : points.scalars[i];
  }
  glCreateBuffers(1, &level.buffer);
  glNamedBufferStorage(level.buffer, static_cast<GLsizeiptr>(std::max<std::uint64_t>(bytes, 32)),
                       n > 0 ? s.staging.data() : nullptr, 0);
  level.count = static_cast<GLsizei>(n);
  level.origin = origin_m;
  level.bytes = bytes;
  level.last_used = ++s.clock;
  level.has_colors = !points.colors.empty();
  level.max_radius = max_radius;
  level.box = box;
  level.has_scalars = !points.scalars.empty();
  s.resident += bytes;
  s.levels.emplace(key.packed(), level);
  return true;
}

bool PointRenderer::isResident(NodeKey key) const { return impl_->levels.count(key.packed()) != 0; }

bool PointRenderer::keep(NodeKey key) {
  const auto found = impl_->levels.find(key.packed());
  if (found == impl_->levels.end()) return false;
  found->second.last_used = ++impl_->clock;
  return true;
}

void PointRenderer::release(NodeKey key) {
  const auto it = impl_->levels.find(key.packed());
  if (it != impl_->levels.end()) impl_->releaseLevel(it);
}

void PointRenderer::releaseAll() {
  while (!impl_->levels.empty()) impl_->releaseLevel(impl_->levels.begin());
}

std::uint64_t PointRenderer::residentBytes() const { return impl_->resident; }
std::uint64_t PointRenderer::budgetBytes() const { return impl_->budget; }
std::uint64_t PointRenderer::hostBytes() const { return impl_->host; }

void PointRenderer::beginFrame(const Camera& camera, const Frustum& frustum) {
  Impl& s = *impl_;
  s.camera = camera;
  s.frustum = frustum;
  s.projection = projectionReversedZ(frustum);
  s.view_rotation = viewRotation(camera);
  s.frame_clock = s.clock;
  s.target.beginFrame();
  if (s.style.mode != SplatMode::kOpaque) {
    const float zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    glClearNamedFramebufferfv(s.sum_framebuffer, GL_COLOR, 0, zero);
    s.sum_pending = true;
  }
}

PointDrawStats PointRenderer::draw(std::span<const NodeKey> keys) {
  Impl& s = *impl_;
  PointDrawStats stats;
  const SplatMode mode = s.style.mode;
  const bool sorted = mode == SplatMode::kBlended;
  // Blended: every resident level's splats back to front, one order buffer
  // for the draw (firsts[i]: where keys[i]'s order starts; -1 not resident).
  std::vector<std::int64_t> firsts(keys.size(), -1);
  if (sorted) {
    s.order.clear();
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const auto found = s.levels.find(keys[i].packed());
      if (found == s.levels.end()) continue;
      const Impl::Level& level = found->second;
      const glm::vec3 origin(level.origin - s.camera.position);
      s.distances.resize(level.offsets.size());
      for (std::size_t j = 0; j < level.offsets.size(); ++j) s.distances[j] = glm::length(origin + level.offsets[j]);
      firsts[i] = static_cast<std::int64_t>(s.order.size());
      backToFrontOrder(s.distances, s.order_counts, s.order);
    }
    glNamedBufferData(s.order_buffer, static_cast<GLsizeiptr>(std::max<std::size_t>(s.order.size(), 1) * 4),
                      s.order.empty() ? nullptr : s.order.data(), GL_STREAM_DRAW);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kOrderBinding, s.order_buffer);
  }
  s.target.bindForDrawing();
  glDisable(GL_CULL_FACE);
  if (mode != SplatMode::kOpaque) {
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, s.sum_framebuffer);
    glEnable(GL_BLEND);
    if (sorted) {
      glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // premultiplied "over", back to front
    } else {
      glBlendFunc(GL_ONE, GL_ONE);
    }
    glDisable(GL_DEPTH_TEST);
    glDepthMask(GL_FALSE);
  }
  glUseProgram(s.program);
  glBindTextureUnit(0, s.color_map);
  const GLuint p = s.program;
  const glm::mat4 projection(s.projection);
  glProgramUniformMatrix4fv(p, kProjection, 1, GL_FALSE, glm::value_ptr(projection));
  const double pixel_scale = s.projection[1][1] * 0.5 * s.target.height();
  glProgramUniform1f(p, kPixelScale, static_cast<float>(pixel_scale));
  glProgramUniform2f(p, kViewport, static_cast<float>(s.target.width()), static_cast<float>(s.target.height()));
  glProgramUniform2f(p, kScalarRange, s.style.scalar_min, s.style.scalar_max);
  glProgramUniform1i(p, kMode, static_cast<int>(mode));
  glProgramUniform1f(p, kExposure, s.style.exposure);
  glProgramUniform1f(p, kOpacity, s.style.opacity);
  glProgramUniform1f(p, kSizeScale, s.style.size_scale);
  glProgramUniform1i(p, kSorted, sorted ? 1 : 0);
  glProgramUniform4f(p, kFrustumWindow, static_cast<float>(s.frustum.left), static_cast<float>(s.frustum.right),
                     static_cast<float>(s.frustum.bottom), static_cast<float>(s.frustum.top));
  glProgramUniform1f(p, kNear, static_cast<float>(s.frustum.near_m));
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const auto found = s.levels.find(keys[i].packed());
    if (found == s.levels.end()) {
      ++stats.levels_not_resident;
      continue;
    }
    Impl::Level& level = found->second;
    level.last_used = ++s.clock;
    const glm::dmat4 model_view = s.view_rotation * glm::translate(glm::dmat4(1.0), level.origin - s.camera.position);
    const glm::mat4 mv(model_view);
    glProgramUniformMatrix4fv(p, kModelView, 1, GL_FALSE, glm::value_ptr(mv));
    glProgramUniform1i(p, kColorSource, s.style.color_by_scalar && level.has_scalars ? 1 : level.has_colors ? 0 : 2);
    // Splats that project under a pixel are drawn as GL points of one pixel:
    // the same pixel (the one whose centre its quad holds) at a quarter of
    // the vertices and without a quad's two triangles. The level's nearest
    // depth bounds every splat's size: under a pixel are the radii under
    // nearest / (2 pixel_scale + 1) (then 2 r pixel_scale < nearest - r),
    // a prefix of the level's splats by radius, rounded down to a step.
    double nearest = std::numeric_limits<double>::infinity();
    for (int corner = 0; corner < 8; ++corner) {
      const glm::dvec3 c((corner & 1) ? level.box.max.x : level.box.min.x,
                         (corner & 2) ? level.box.max.y : level.box.min.y,
                         (corner & 4) ? level.box.max.z : level.box.min.z);
      nearest = std::min(nearest, -(model_view * glm::dvec4(c, 1.0)).z);
    }
    const double under_pixel = nearest / (2.0 * pixel_scale + 1.0) / s.style.size_scale;
    GLsizei as_points = 0;
    if (level.count > 0 && nearest > 0.0) {
      if (level.max_radius < under_pixel) {
        as_points = level.count;
      } else if (!sorted) {
        // Blended splats keep one back-to-front sequence: points first would
        // break it, so a level in part under a pixel is all quads.
        std::size_t steps = 0;
        while (steps < level.radius_steps.size() && level.radius_steps[steps] < under_pixel) ++steps;
        as_points = static_cast<GLsizei>(static_cast<std::size_t>(level.count) * steps / Impl::Level::kRadiusSteps);
      }
    }
    // Sorted splats come from the level's buffer as storage, in the order's
    // sequence; the others from the vertex arrays, in their stored order.
    if (sorted) {
      glBindVertexArray(s.empty_array);
      glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kSplatBinding, level.buffer);
      glProgramUniform1i(p, kOrderFirst, static_cast<GLint>(firsts[i]));
    }
    if (as_points > 0) {
      if (!sorted) {
        glBindVertexArray(s.point_array);
        glVertexArrayVertexBuffer(s.point_array, 0, level.buffer, 0, sizeof(SplatVertex));
      }
      glProgramUniform1i(p, kAsPoints, 1);
      glDrawArrays(GL_POINTS, 0, as_points);
      stats.points_as_pixels += static_cast<std::uint64_t>(as_points);
      if (as_points == level.count) ++stats.levels_as_points;
    }
    if (as_points < level.count) {
      if (!sorted) {
        glBindVertexArray(s.vertex_array);
        glVertexArrayVertexBuffer(s.vertex_array, 0, level.buffer, 0, sizeof(SplatVertex));
      }
      glProgramUniform1i(p, kAsPoints, 0);
      // The instances from as_points on: the splats from the first over a
      // pixel (sorted splats start at 0: as_points is 0 for them here).
      glDrawArraysInstancedBaseInstance(GL_TRIANGLE_STRIP, 0, 4, level.count - as_points,
                                        static_cast<GLuint>(as_points));
    }
    stats.points += static_cast<std::uint64_t>(level.count);
    ++stats.levels_drawn;
  }
  glBindVertexArray(0);
  glUseProgram(0);
  if (mode != SplatMode::kOpaque) {
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
  }
  glEnable(GL_CULL_FACE);
  return stats;
}

void PointRenderer::finish() {
  impl_->composite();
  impl_->target.endFrame();
}
RgbImage PointRenderer::readback() {
  impl_->composite();
  return impl_->target.readback();
}
unsigned PointRenderer::framebuffer() const { return impl_->target.framebuffer(); }

}  // namespace tessera
