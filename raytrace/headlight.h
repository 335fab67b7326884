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

// A normal component as the GL vertex stores it (GL_INT_2_10_10_10_REV,
// signed normalized, 10 bits; render/gl_common.h's packNormal): clamped to
// [-1, 1] (non-finite: 0) and rounded to the nearest step q / 511, q in
// -511..511. Returns q. A normal of three zero steps is "no normal" (lit at
// full colour).
inline std::int16_t normalStep(float component) {
  const float clamped = std::isfinite(component) ? std::clamp(component, -1.0f, 1.0f) : 0.0f;
  return static_cast<std::int16_t>(std::lround(clamped * 511.0f));
}
// What the vertex shader reads of a step: q / 511 (at least -1, the OpenGL
// 4.2+ rule for signed normalized integers, which -511..511 always is).
inline float normalOfStep(std::int16_t q) { return static_cast<float>(q) / 511.0f; }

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
