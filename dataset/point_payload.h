// One level of one node of a point dataset as bytes in a pack file (a
// "point payload"), and its decoded, GPU-ready form. Layout in
// docs/dataset_format.md:
//
//   32-byte header: u32 point_count, u8 flags, u8[3] zero,
//                   u32 positions_bytes, u32 sizes_bytes, u32 normals_bytes,
//                   u32 colors_bytes, u32 scalars_bytes, u32 zero
//   body:           the five streams in that order (absent ones 0 bytes),
//                   zstd-compressed as one frame when flags has kPayloadZstd
//
//   positions  u16 x3 + u16 zero pad per point, quantized to the node box
//              (seed 003 sec. 3 stores coordinates relative to the cluster
//              in bytes or shorts; the node is that cluster here), meshopt
//              vertex codec, stride 8
//   sizes      IEEE half radius / scale + half weight, scale 1/256 of the
//              node box's largest extent (of 1 m for a box of no extent), so
//              radii from 2^-22 to 256 times the extent keep 11 significant
//              bits (meshoptimizer's conversion flushes subnormals to 0),
//              meshopt vertex codec, stride 4
//   normals    octahedral snorm8 x2 + 2 zero bytes, meshopt vertex codec
//   colors     RGBA8, meshopt vertex codec
//   scalars    f32, meshopt vertex codec
//
// Points are stored in Morton order of their quantized positions (neighbours
// next to each other: the vertex codec's deltas stay small).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"
#include "dataset/payload_codec.h"

namespace tessera::dataset {

constexpr std::size_t kPointPayloadHeaderBytes = 32;
// Flags: kPayloadNormals, kPayloadColors and kPayloadZstd as for triangles, and:
constexpr std::uint8_t kPayloadScalars = 1u << 4;
constexpr std::uint8_t kKnownPointPayloadFlags = kPayloadNormals | kPayloadColors | kPayloadZstd | kPayloadScalars;

// A borrowed view of points in world metres; the optional arrays are null
// or `count` long.
struct PointView {
  const glm::dvec3* positions = nullptr;
  std::size_t count = 0;
  const float* radii = nullptr;    // metres, >= 0
  const float* weights = nullptr;  // flux per unit area (points/point_set.h), >= 0
  const glm::vec3* normals = nullptr;
  const Rgba8* colors = nullptr;
  const float* scalars = nullptr;
};

// The decoded form of one point payload, ready for upload.
struct NodePoints {
  std::vector<glm::vec3> positions;  // metres, relative to the node origin
  std::vector<float> radii;          // metres
  std::vector<float> weights;
  std::vector<std::uint32_t> normals;  // GL_INT_2_10_10_10_REV as NodeGeometry's; empty when none
  std::vector<Rgba8> colors;           // empty when none
  std::vector<float> scalars;          // empty when none
  std::size_t size() const { return positions.size(); }
};

struct PointPayloadOptions {
  bool keep_normals = false;
  bool keep_colors = false;
  bool keep_scalars = false;
  bool compress = true;
  int zstd_level = 3;
};

// Encodes `points` (at least one, finite, inside `box` within 1e-6 of its
// largest extent; radii and weights finite and >= 0, radii at most 65504 x
// pointRadiusScale(box), weights at most 65504) for a node whose box is
// `box`. Deterministic.
// out.vertex_count is the point count, out.triangle_count 0.
bool encodePointPayload(const PointView& points, const Box3& box, const PointPayloadOptions& options,
                        EncodedPayload& out, std::string& error);

struct PointExpectation {
  Box3 box;
  glm::dvec3 origin{0.0};
  std::uint32_t point_count = 0;
  bool has_normals = false;
  bool has_colors = false;
  bool has_scalars = false;
};

// Decodes untrusted bytes (the checksum is the reader's): every count and
// length is checked before anything is allocated or read. Errors name the
// payload byte offset and the reason.
bool decodePointPayload(const std::uint8_t* data, std::size_t size, const PointExpectation& expect, NodePoints& out,
                        std::string& error);

// IEEE 754 binary16 to float, exact (subnormals, infinities and NaN kept).
float halfToFloat(std::uint16_t h);

// The scale radii are stored relative to: 1/256 of the box's largest extent,
// or of 1 m when it has none.
double pointRadiusScale(const Box3& box);

}  // namespace tessera::dataset
