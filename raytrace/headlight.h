// The GL renderers' headlight (render/gl_common.cpp, the lit program), on
// the CPU: the same constants, the same normal quantization, the same
// per-vertex lighting and the same 8-bit output, so that a ray-traced tile
// shades every pixel as SceneRenderer does. The shader's arithmetic is
// float; so is this. tests/raytrace checks these against images the GL
// renderer draws (the background, an analytic square, whole scenes).
//
// Units: positions in metres, relative to the eye, in any frame that is a
// rotation of camera space (the lighting depends only on lengths and dot
// products). Colours linear, 0..1 unless named 8-bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera::headlight {

// The shader's kAmbient: the share of a vertex's colour lit whatever the
// angle; the rest follows |cos| of the angle between normal and eye ray.
constexpr float kAmbient = 0.25f;
// The sky behind the scene (the GL framebuffer's clear colour), linear RGB.
constexpr float kBackground[3] = {0.10f, 0.12f, 0.15f};
// The colour of vertices that carry none.
constexpr Rgba8 kDefaultColor{180, 180, 180, 255};

// A normal as the GL vertex shader reads it: stored in 10 bits a component
// (GL_INT_2_10_10_10_REV, signed normalized; render/gl_common.h's
// packNormal), so each component is clamped to [-1, 1] (non-finite: 0) and
// rounded to the nearest multiple of 1/511. All three 0 means "no normal"
// (lit at full colour).
inline glm::vec3 quantizeNormal(const glm::vec3& n) {
  const auto component = [](float v) {
    return static_cast<float>(std::lround((std::isfinite(v) ? std::clamp(v, -1.0f, 1.0f) : 0.0f) * 511.0f)) / 511.0f;
  };
  return {component(n.x), component(n.y), component(n.z)};
}

// The factor a vertex's colour is multiplied by: kAmbient + (1 - kAmbient)
// * |dot(n, -p)| / (|n| |p|), or 1 where the normal or the eye vector has
// no length. `position` is the vertex minus the eye.
inline float litFactor(const glm::vec3& normal, const glm::vec3& position) {
  const float normal_len2 = glm::dot(normal, normal);
  const float eye_len2 = glm::dot(position, position);
  float lambert = 1.0f;
  if (normal_len2 > 0.0f && eye_len2 > 0.0f) {
    lambert = std::abs(glm::dot(normal, -position)) / std::sqrt(normal_len2 * eye_len2);
  }
  return kAmbient + (1.0f - kAmbient) * lambert;
}

// A colour channel as the RGBA8 framebuffer stores it: clamped to [0, 1],
// times 255, rounded to the nearest integer.
inline std::uint8_t toUnorm8(float value) {
  const float clamped = std::clamp(value, 0.0f, 1.0f);
  return static_cast<std::uint8_t>(clamped * 255.0f + 0.5f);
}

}  // namespace tessera::headlight
