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
                kOrderFirst = 13, kOpacity = 14, kCount = 15, kWidth = 16, kHasLight = 17, kHasSum = 18, kPass = 19;
// Shader storage bindings: a level's splats (the sorted draw and the
// compute pass), the sorted draw's order, the compute pass's light.
constexpr GLuint kSplatBinding = 1, kOrderBinding = 2, kLightBinding = 3;

// Additive splats under this diameter (pixels, at their level's nearest
// depth) are summed by the compute pass instead of drawn: on llvmpipe a GL
// point costs 0.35-0.7 us in the one thread that runs vertices and set-up,
// a compute invocation about 0.06 us plus 0.03 us a pixel it adds to, on
// every thread (tessera-bench-point-draw).
constexpr float kComputeMaxPx = 8.0f;
// Opaque splats under this diameter take the compute pass's two passes (the
// nearest depth, then the colour at it): on llvmpipe 0.13 us a sub-pixel
// splat, 0.19 us at 1.5 px, 0.27 us at 3, against 0.27, 0.52 and 0.65 us
// drawn (levels in random depth order); at 6 px quads are as cheap.
constexpr float kOpaqueComputeMaxPx = 4.0f;
constexpr GLuint kComputeGroup = 64;
// The compute pass's u_pass: additive light, opaque splats' nearest depth,
// opaque splats' colour where their depth is the nearest.
constexpr GLint kLightPass = 0, kDepthPass = 1, kColorPass = 2;

// GLSL shared by the splats' vertex shader and the compute pass: the
// projected size and the colour of a splat, so that both give a splat the
// same pixels and light.
const char* const kSplatCommon = R"(
struct Splat {
  float x, y, z, radius;
  uint normal, color;
  float weight, scalar;
};
layout(location = 0) uniform mat4 u_model_view;  // view rotation * (origin - eye)
layout(location = 1) uniform mat4 u_projection;
layout(location = 2) uniform float u_pixel_scale;  // pixels per unit of (size / depth)
layout(location = 3) uniform vec2 u_viewport;
layout(location = 4) uniform vec2 u_scalar_range;
layout(location = 5) uniform int u_color_source;  // 0 colours, 1 scalar, 2 grey
layout(location = 7) uniform float u_exposure;
layout(location = 8) uniform float u_size_scale;
layout(binding = 0) uniform sampler1D u_color_map;
// The projected diameter (pixels) of the sphere around a disc of `radius`
// whose centre lies `depth` ahead: it bounds the disc's at any angle.
float projectedSize(float radius, float depth) {
  return 2.0 * radius * u_pixel_scale / max(depth - radius, 0.5 * depth);
}
vec3 baseColor(vec4 color, float scalar) {
  return u_color_source == 1
             ? textureLod(u_color_map,
                          clamp((scalar - u_scalar_range.x) / max(u_scalar_range.y - u_scalar_range.x, 1e-30), 0.0, 1.0),
                          0.0).rgb
         : u_color_source == 0 ? color.rgb
                               : vec3(180.0 / 255.0);
}
// A splat under a pixel covers one pixel with its area's share.
float coverage(float size) { return size < 1.0 ? 0.78539816 * size * size : 1.0; }
layout(location = 9) uniform vec4 u_window;  // the frustum's left, right, bottom, top at z = -near
layout(location = 10) uniform float u_near;
// An oriented disc of `radius` about `center` facing `normal` (camera
// space): the clip-space depth where the ray through the window position
// `pixel` meets it, or -1 where the ray misses it.
float discDepth(vec2 pixel, vec3 center, vec3 normal, float radius) {
  vec2 s = pixel / u_viewport;
  vec3 ray = vec3(mix(u_window.x, u_window.y, s.x), mix(u_window.z, u_window.w, s.y), -u_near);
  float facing = dot(ray, normal);
  if (facing == 0.0) return -1.0;
  float t = dot(center, normal) / facing;
  vec3 hit = t * ray;
  if (t <= 0.0 || distance(hit, center) > radius) return -1.0;
  vec4 clip = u_projection * vec4(hit, 1.0);
  return clip.z / clip.w;
}
)";

const char* const kSplatVertexShader = R"(
layout(location = 0) in vec3 a_offset;  // metres from the node origin
layout(location = 1) in float a_radius;
layout(location = 2) in vec4 a_normal;  // world frame; zero: none
layout(location = 3) in vec4 a_color;
layout(location = 4) in float a_weight;
layout(location = 5) in float a_scalar;
layout(location = 6) uniform int u_mode;        // 0 opaque, 1 additive, 2 blended
layout(location = 11) uniform int u_as_points;  // 1: one GL point a splat (a level whose splats are all under a pixel)
// 1: the splats are read from the level's buffer in the frame's order (the
// attributes are not bound), splat k of the draw at order[u_order_first + k].
layout(location = 12) uniform int u_sorted;
layout(location = 13) uniform int u_order_first;
layout(location = 14) uniform float u_opacity;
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
  float size = projectedSize(radius, depth);
  float half_px = max(0.5 * size, 0.5);  // at least one pixel across: it holds one pixel centre
  vec2 corner = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1)) * 2.0 - 1.0;
  if (u_as_points == 1) {
    corner = vec2(0.0);
    gl_PointSize = 1.0;
  }
  clip.xy += corner * (2.0 * half_px / u_viewport) * clip.w;
  gl_Position = depth > 0.0 && radius > 0.0 ? clip : vec4(0.0, 0.0, 0.0, -1.0);
  v_uv = corner * (half_px / max(0.5 * size, 1e-30));
  vec3 base = baseColor(color, scalar);
  // Blended splats are read sorted, without their normals: they face the eye.
  vec3 normal = u_sorted == 1 ? vec3(0.0) : mat3(u_model_view) * a_normal.xyz;
  if (u_mode == 0) {
    float n2 = dot(normal, normal), c2 = dot(center, center);
    float lambert = n2 > 0.0 && c2 > 0.0 ? abs(dot(normal, -center)) * inversesqrt(n2 * c2) : 1.0;
    v_color = base * (kAmbient + (1.0 - kAmbient) * lambert);
    v_alpha = 1.0;
  } else if (u_mode == 1) {
    v_color = base * (weight * u_exposure * coverage(size));
    v_alpha = 0.0;  // the float sum's alpha stays 0: the composite adds the light to the sky
  } else {
    // Premultiplied: weight input splats stacked.
    v_alpha = coverage(size) * (1.0 - pow(1.0 - u_opacity, max(weight, 0.0)));
    v_color = base * v_alpha;
  }
  v_center = center;
  v_normal = normal;
  v_radius = radius;
  v_size = size;
}
)";

const char* const kSplatFragmentShader = R"(
in vec2 v_uv;
flat in vec3 v_color;
flat in float v_alpha;
flat in vec3 v_center;
flat in vec3 v_normal;
flat in float v_radius;
flat in float v_size;
layout(location = 6) uniform int u_mode;
layout(location = 0) out vec4 o_color;
void main() {
  if (v_size >= 1.0 && dot(v_uv, v_uv) > 1.0) discard;
  float depth = gl_FragCoord.z;
  if (u_mode == 0 && v_size >= 2.0 && dot(v_normal, v_normal) > 0.0) {
    depth = discDepth(gl_FragCoord.xy, v_center, v_normal, v_radius);
    if (depth < 0.0) discard;
  }
  gl_FragDepth = depth;
  o_color = vec4(v_color, v_alpha);
}
)";

// The compute pass of additive splats under kComputeMaxPx: one invocation a
// splat adds its light to the pixels whose centres its projected disc holds
// (one pixel, its area's share, when it is under a pixel), the pixels the
// vertex shader's quad or point would give it. The light buffer holds three
// channels a pixel in fixed point, 2^24 units to 1: integer sums do not
// depend on the order of the additions, so the image is the same every time
// whatever the threads do. A channel at 128 or more (white many times over:
// the composite clamps at 1) is brought back to 128 by the addition that
// finds it there, so no sum wraps: a splat adds at most 1 to a channel (more
// would show the same), and the additions in flight between one that finds
// 128 and its atomicMin are far fewer than the 2^7 x 2^24 units to spare.
const char* const kSplatComputeShader = R"(
layout(local_size_x = 64) in;
layout(location = 15) uniform uint u_count;
layout(location = 16) uniform int u_width;
layout(location = 19) uniform int u_pass;  // 0 additive light, 1 opaque depth, 2 opaque colour
layout(std430, binding = 1) readonly buffer SplatBuffer { Splat splats[]; };
layout(std430, binding = 3) buffer LightBuffer { uint light[]; };
const float kFixedOne = 16777216.0;
const uint kSaturated = 0x80000000u;
const float kAmbient = 0.25;
void addChannel(uint k, uint units) {
  if (atomicAdd(light[k], units) >= kSaturated) atomicMin(light[k], kSaturated);
}
// A GL_INT_2_10_10_10_REV normal (the vertex array's normalized attribute).
vec3 unpackNormal(uint bits) {
  ivec3 q = ivec3(int(bits << 22) >> 22, int(bits << 12) >> 22, int(bits << 2) >> 22);
  return max(vec3(q) / 511.0, vec3(-1.0));
}
void main() {
  if (gl_GlobalInvocationID.x >= u_count) return;
  Splat s = splats[gl_GlobalInvocationID.x];
  vec3 center = (u_model_view * vec4(s.x, s.y, s.z, 1.0)).xyz;
  float radius = s.radius * u_size_scale;
  float depth = -center.z;
  if (!(depth > 0.0 && radius > 0.0)) return;
  vec4 clip = u_projection * vec4(center, 1.0);
  if (clip.z < 0.0 || clip.z > clip.w) return;  // beyond the far plane or before the near one, as GL clips
  vec2 window = (clip.xy / clip.w * 0.5 + 0.5) * u_viewport;
  float size = projectedSize(radius, depth);
  vec3 base = baseColor(unpackUnorm4x8(s.color), s.scalar);
  uvec3 units = uvec3(0u);
  vec3 normal = vec3(0.0);
  uint color = 0u;
  bool oriented = false;
  if (u_pass == 0) {
    units = uvec3(min(base * (s.weight * u_exposure * coverage(size)), vec3(1.0)) * kFixedOne + 0.5);
  } else {
    // The vertex and fragment shaders' opaque disc: lit by the headlight,
    // at its centre's depth, or where each pixel's ray meets it when it
    // has a normal and is 2 px across or more.
    normal = mat3(u_model_view) * unpackNormal(s.normal);
    float n2 = dot(normal, normal), c2 = dot(center, center);
    float lambert = n2 > 0.0 && c2 > 0.0 ? abs(dot(normal, -center)) * inversesqrt(n2 * c2) : 1.0;
    color = packUnorm4x8(vec4(base * (kAmbient + (1.0 - kAmbient) * lambert), 1.0));
    oriented = size >= 2.0 && n2 > 0.0;
  }
  ivec2 last = ivec2(u_viewport) - 1;
  ivec2 lo, hi;
  float half_px = 0.5 * size;
  if (size < 1.0) {
    lo = hi = ivec2(floor(window));
  } else {
    // The pixels whose centres (x + 0.5, y + 0.5) lie within half_px of the
    // splat's, at most the diameter's bound across.
    lo = ivec2(ceil(window - half_px - 0.5));
    hi = min(ivec2(floor(window + half_px - 0.5)), lo + ivec2(int(2.0 * kMaxHalf)));
  }
  lo = max(lo, ivec2(0));
  hi = min(hi, last);
  for (int y = lo.y; y <= hi.y; ++y) {
    for (int x = lo.x; x <= hi.x; ++x) {
      vec2 d = vec2(x, y) + 0.5 - window;
      if (size >= 1.0 && dot(d, d) > half_px * half_px) continue;
      uint k = (uint(y) * uint(u_width) + uint(x)) * 3u;
      if (u_pass == 0) {
        addChannel(k, units.r);
        addChannel(k + 1u, units.g);
        addChannel(k + 2u, units.b);
        continue;
      }
      float z = oriented ? discDepth(vec2(x, y) + 0.5, center, normal, radius) : clip.z / clip.w;
      if (z < 0.0) continue;
      // Reversed Z: nearer is larger; non-negative floats order as their bits.
      uint bits = floatBitsToUint(z);
      if (u_pass == 1) {
        // A nearer depth there already (levels come nearest first): no atomic.
        if (light[k] < bits) atomicMax(light[k], bits);
      } else if (light[k] == bits) {
        atomicMax(light[k + 1u], color);  // ties: the same colour whatever the order
      }
    }
  }
}
)";

// Opaque splats of the compute pass into the target: each pixel the
// passes reached at its nearest depth, depth tested against what was drawn.
const char* const kOpaqueMergeFragmentShader = R"(#version 450 core
layout(location = 16) uniform int u_width;
layout(std430, binding = 3) readonly buffer LightBuffer { uint light[]; };
layout(location = 0) out vec4 o_color;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  uint k = (uint(p.y) * uint(u_width) + uint(p.x)) * 3u;
  uint bits = light[k];
  if (bits == 0u) discard;
  gl_FragDepth = uintBitsToFloat(bits);
  o_color = unpackUnorm4x8(light[k + 1u]);
}
)";

// Additive and blended splats gather in a float buffer of premultiplied
// colour (alpha 0 for additive light), and the compute pass's additive
// light in its own buffer; this lays both over the sky once, with one
// rounding to 8 bits (blending ONE, ONE_MINUS_SRC_ALPHA into the RGBA8
// target).
const char* const kCompositeVertexShader = R"(#version 450 core
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
)";

const char* const kCompositeFragmentShader = R"(#version 450 core
layout(binding = 0) uniform sampler2D u_sum;
layout(location = 16) uniform int u_width;
layout(location = 17) uniform int u_has_light;
layout(location = 18) uniform int u_has_sum;
layout(std430, binding = 3) readonly buffer LightBuffer { uint light[]; };
layout(location = 0) out vec4 o_color;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  o_color = u_has_sum == 1 ? texelFetch(u_sum, p, 0) : vec4(0.0);
  if (u_has_light == 1) {
    uint k = (uint(p.y) * uint(u_width) + uint(p.x)) * 3u;
    o_color.rgb += vec3(light[k], light[k + 1u], light[k + 2u]) * (1.0 / 16777216.0);
  }
}
)";

// A shader of the splats: the version line, the compute pass's bound on a
// disc's half width (kComputeMaxPx / 2 and a pixel to spare), kSplatCommon,
// then `stage`.
std::string splatStage(const char* stage) {
  return "#version 450 core\nconst float kMaxHalf = " + std::to_string(0.5 * kComputeMaxPx + 1.0) + ";\n" +
         kSplatCommon + stage;
}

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
  GLuint program = 0, compute_program = 0, merge_program = 0, vertex_array = 0, point_array = 0, color_map = 0;
  // The compute pass's buffer, three words a pixel: additive light in three
  // fixed-point channels; opaque splats' nearest depth and its colour.
  GLuint light_buffer = 0;
  // Additive: the buffer was cleared for this frame, finish() adds it.
  // Opaque: each draw() merges it, then clears it.
  bool light_pending = false;
  // Additive mode: the float sum of the splats' light and its composite.
  GLuint sum_texture = 0, sum_framebuffer = 0, composite_program = 0, empty_array = 0;
  // The float sum was cleared for this frame (it is cleared only once a
  // frame draws into it: 84 MB at 2560x2048, 40 ms on llvmpipe), so the
  // composite adds it.
  bool sum_pending = false;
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
    if (light_buffer) glDeleteBuffers(1, &light_buffer);
    if (compute_program) glDeleteProgram(compute_program);
    if (merge_program) glDeleteProgram(merge_program);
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

  // Adds the float sum and the compute pass's light to the target (once a
  // frame).
  void composite() {
    if (style.mode == SplatMode::kOpaque || (!sum_pending && !light_pending)) return;
    target.bindForDrawing();
    glDisable(GL_DEPTH_TEST);
    glDepthMask(GL_FALSE);
    glDisable(GL_CULL_FACE);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glUseProgram(composite_program);
    glBindTextureUnit(0, sum_texture);
    glProgramUniform1i(composite_program, kHasSum, sum_pending ? 1 : 0);
    glProgramUniform1i(composite_program, kHasLight, light_pending ? 1 : 0);
    if (light_pending) {
      glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);  // the compute pass's atomics, before the reads
      glProgramUniform1i(composite_program, kWidth, target.width());
      glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kLightBinding, light_buffer);
    }
    sum_pending = light_pending = false;
    glBindVertexArray(empty_array);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glUseProgram(0);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glEnable(GL_CULL_FACE);
  }

  // Merges the compute pass's opaque splats into the target, depth tested
  // against what is drawn there, and clears its buffer for the next draw()
  // (whose colour pass must not find this one's colours).
  void mergeOpaque() {
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);  // the compute pass's atomics, before the reads
    target.bindForDrawing();
    glDisable(GL_CULL_FACE);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthMask(GL_TRUE);
    glUseProgram(merge_program);
    glProgramUniform1i(merge_program, kWidth, target.width());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kLightBinding, light_buffer);
    glBindVertexArray(empty_array);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glUseProgram(0);
    glEnable(GL_CULL_FACE);
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    const std::uint32_t zero = 0;
    glClearNamedBufferData(light_buffer, GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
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
  if (!gl::compileProgram(splatStage(kSplatVertexShader).c_str(), splatStage(kSplatFragmentShader).c_str(), s.program,
                          error) ||
      !gl::compileComputeProgram(splatStage(kSplatComputeShader).c_str(), s.compute_program, error)) {
    return false;
  }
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
  if (!gl::compileProgram(kCompositeVertexShader, kCompositeFragmentShader, s.composite_program, error) ||
      !gl::compileProgram(kCompositeVertexShader, kOpaqueMergeFragmentShader, s.merge_program, error)) {
    return false;
  }
  glCreateVertexArrays(1, &s.empty_array);
  glCreateTextures(GL_TEXTURE_2D, 1, &s.sum_texture);
  glTextureStorage2D(s.sum_texture, 1, GL_RGBA32F, width_px, height_px);
  glCreateBuffers(1, &s.light_buffer);
  glNamedBufferStorage(s.light_buffer, static_cast<GLsizeiptr>(width_px) * height_px * 12, nullptr, 0);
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
  s.sum_pending = false;
  s.light_pending = s.style.mode == SplatMode::kAdditive;
  if (s.style.mode != SplatMode::kBlended) {
    const std::uint32_t zero = 0;
    glClearNamedBufferData(s.light_buffer, GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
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
  glBindTextureUnit(0, s.color_map);
  const GLuint p = s.program, cp = s.compute_program;
  const glm::mat4 projection(s.projection);
  const double pixel_scale = s.projection[1][1] * 0.5 * s.target.height();
  // The uniforms of kSplatCommon, in both programs.
  for (const GLuint program : {p, cp}) {
    glProgramUniformMatrix4fv(program, kProjection, 1, GL_FALSE, glm::value_ptr(projection));
    glProgramUniform1f(program, kPixelScale, static_cast<float>(pixel_scale));
    glProgramUniform2f(program, kViewport, static_cast<float>(s.target.width()), static_cast<float>(s.target.height()));
    glProgramUniform2f(program, kScalarRange, s.style.scalar_min, s.style.scalar_max);
    glProgramUniform1f(program, kExposure, s.style.exposure);
    glProgramUniform1f(program, kSizeScale, s.style.size_scale);
  }
  glProgramUniform1i(cp, kWidth, s.target.width());
  for (const GLuint program : {p, cp}) {
    glProgramUniform4f(program, kFrustumWindow, static_cast<float>(s.frustum.left), static_cast<float>(s.frustum.right),
                       static_cast<float>(s.frustum.bottom), static_cast<float>(s.frustum.top));
    glProgramUniform1f(program, kNear, static_cast<float>(s.frustum.near_m));
  }
  glProgramUniform1i(p, kMode, static_cast<int>(mode));
  glProgramUniform1f(p, kOpacity, s.style.opacity);
  glProgramUniform1i(p, kSorted, sorted ? 1 : 0);

  // What each resident level draws how. A level's buffer holds its splats
  // by radius, smallest first, and its nearest depth bounds every splat's
  // size: those under D pixels are the radii under nearest / (2 pixel_scale
  // / D + 1) (then 2 r pixel_scale < D (nearest - r)), a prefix of the
  // level, rounded down to a step of radius_steps.
  struct LevelPlan {
    Impl::Level* level = nullptr;
    glm::mat4 model_view{1.0f};
    GLint color_source = 2;
    GLsizei computed = 0;   // additive: the prefix summed by the compute pass
    GLsizei as_points = 0;  // then, the prefix under a pixel drawn as GL points
  };
  std::vector<LevelPlan> plans(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const auto found = s.levels.find(keys[i].packed());
    if (found == s.levels.end()) {
      ++stats.levels_not_resident;
      continue;
    }
    LevelPlan& plan = plans[i];
    Impl::Level& level = found->second;
    plan.level = &level;
    level.last_used = ++s.clock;
    const glm::dmat4 model_view = s.view_rotation * glm::translate(glm::dmat4(1.0), level.origin - s.camera.position);
    plan.model_view = glm::mat4(model_view);
    plan.color_source = s.style.color_by_scalar && level.has_scalars ? 1 : level.has_colors ? 0 : 2;
    double nearest = std::numeric_limits<double>::infinity();
    for (int corner = 0; corner < 8; ++corner) {
      const glm::dvec3 c((corner & 1) ? level.box.max.x : level.box.min.x,
                         (corner & 2) ? level.box.max.y : level.box.min.y,
                         (corner & 4) ? level.box.max.z : level.box.min.z);
      nearest = std::min(nearest, -(model_view * glm::dvec4(c, 1.0)).z);
    }
    // The prefix of splats under `pixels` across.
    const auto prefixUnder = [&](double pixels) -> GLsizei {
      if (level.count == 0 || !(nearest > 0.0)) return 0;
      const double radius = nearest / (2.0 * pixel_scale / pixels + 1.0) / s.style.size_scale;
      if (level.max_radius < radius) return level.count;
      std::size_t steps = 0;
      while (steps < level.radius_steps.size() && level.radius_steps[steps] < radius) ++steps;
      return static_cast<GLsizei>(static_cast<std::size_t>(level.count) * steps / Impl::Level::kRadiusSteps);
    };
    if (!s.style.compute_pass && mode != SplatMode::kBlended) {
      plan.as_points = prefixUnder(1.0);
    } else if (mode == SplatMode::kAdditive) {
      // Order-independent: the compute pass takes every splat it can.
      plan.computed = prefixUnder(kComputeMaxPx);
    } else if (mode == SplatMode::kOpaque) {
      // Depth tested: the compute pass's nearest depths merge with the
      // quads' through the depth buffer.
      plan.computed = prefixUnder(kOpaqueComputeMaxPx);
    } else {
      // Splats under a pixel as GL points: the same pixel (the one whose
      // centre its quad holds) at a quarter of the vertices and without a
      // quad's two triangles. Blended splats keep one back-to-front
      // sequence: points first would break it, so only a level wholly
      // under a pixel goes as points.
      plan.as_points = prefixUnder(1.0);
      if (sorted && plan.as_points < level.count) plan.as_points = 0;
    }
    stats.points += static_cast<std::uint64_t>(level.count);
    stats.splats_computed += static_cast<std::uint64_t>(plan.computed);
    ++stats.levels_drawn;
  }

  // The compute pass first (it writes its buffer alone, so it needs no
  // order with the draws): additive light, or opaque splats' nearest depth
  // over every level, then their colour where they are the nearest.
  if (mode != SplatMode::kBlended) {
    glUseProgram(cp);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kLightBinding, s.light_buffer);
    static constexpr GLint kAdditivePasses[] = {kLightPass}, kOpaquePasses[] = {kDepthPass, kColorPass};
    const std::span<const GLint> passes =
        mode == SplatMode::kAdditive ? std::span<const GLint>(kAdditivePasses) : std::span<const GLint>(kOpaquePasses);
    for (const GLint pass : passes) {
      if (pass == kColorPass) glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
      glProgramUniform1i(cp, kPass, pass);
      for (const LevelPlan& plan : plans) {
        if (plan.computed == 0) continue;
        glProgramUniformMatrix4fv(cp, kModelView, 1, GL_FALSE, glm::value_ptr(plan.model_view));
        glProgramUniform1i(cp, kColorSource, plan.color_source);
        glProgramUniform1ui(cp, kCount, static_cast<GLuint>(plan.computed));
        glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kSplatBinding, plan.level->buffer);
        glDispatchCompute((static_cast<GLuint>(plan.computed) + kComputeGroup - 1) / kComputeGroup, 1, 1);
      }
    }
  }

  if (mode != SplatMode::kOpaque && !s.sum_pending &&
      std::any_of(plans.begin(), plans.end(),
                  [](const LevelPlan& plan) { return plan.level && plan.computed < plan.level->count; })) {
    const float zero[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    glClearNamedFramebufferfv(s.sum_framebuffer, GL_COLOR, 0, zero);
    s.sum_pending = true;
  }
  glUseProgram(p);
  for (std::size_t i = 0; i < plans.size(); ++i) {
    const LevelPlan& plan = plans[i];
    if (!plan.level || plan.computed == plan.level->count) continue;
    const Impl::Level& level = *plan.level;
    glProgramUniformMatrix4fv(p, kModelView, 1, GL_FALSE, glm::value_ptr(plan.model_view));
    glProgramUniform1i(p, kColorSource, plan.color_source);
    // Sorted splats come from the level's buffer as storage, in the order's
    // sequence; the others from the vertex arrays, in their stored order.
    if (sorted) {
      glBindVertexArray(s.empty_array);
      glBindBufferBase(GL_SHADER_STORAGE_BUFFER, kSplatBinding, level.buffer);
      glProgramUniform1i(p, kOrderFirst, static_cast<GLint>(firsts[i]));
    }
    if (plan.as_points > 0) {
      if (!sorted) {
        glBindVertexArray(s.point_array);
        glVertexArrayVertexBuffer(s.point_array, 0, level.buffer, 0, sizeof(SplatVertex));
      }
      glProgramUniform1i(p, kAsPoints, 1);
      glDrawArrays(GL_POINTS, 0, plan.as_points);
      stats.points_as_pixels += static_cast<std::uint64_t>(plan.as_points);
      if (plan.as_points == level.count) ++stats.levels_as_points;
    }
    // The instances after both prefixes (one of them is 0); sorted splats
    // start at 0, as_points being 0 for them here.
    const GLsizei first = plan.computed + plan.as_points;
    if (first < level.count) {
      if (!sorted) {
        glBindVertexArray(s.vertex_array);
        glVertexArrayVertexBuffer(s.vertex_array, 0, level.buffer, 0, sizeof(SplatVertex));
      }
      glProgramUniform1i(p, kAsPoints, 0);
      glDrawArraysInstancedBaseInstance(GL_TRIANGLE_STRIP, 0, 4, level.count - first, static_cast<GLuint>(first));
    }
  }
  if (mode == SplatMode::kOpaque && stats.splats_computed > 0) s.mergeOpaque();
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
void PointRenderer::waitForDrawing() { glFinish(); }
RgbImage PointRenderer::readback() {
  impl_->composite();
  return impl_->target.readback();
}
unsigned PointRenderer::framebuffer() const { return impl_->target.framebuffer(); }

}  // namespace tessera
