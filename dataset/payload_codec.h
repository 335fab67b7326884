// One level of detail of one node as bytes in a pack file (the "payload"),
// and its decoded, GPU-ready form. Layout in docs/dataset_format.md:
//
//   28-byte header: u32 vertex_count, u32 index_count, u8 flags, u8[3] zero,
//                   u32 positions_bytes, u32 normals_bytes, u32 colors_bytes,
//                   u32 indices_bytes
//   body:           the four streams in that order (absent ones 0 bytes),
//                   zstd-compressed as one frame when flags has kPayloadZstd
//
//   positions  u16 x3 + u16 zero pad per vertex, quantized to the node box,
//              meshopt vertex codec, stride 8
//   normals    octahedral snorm8 x2 + 2 zero bytes (kPayloadNormals16: snorm16
//              x2), meshopt vertex codec, stride 4
//   colors     RGBA8, meshopt vertex codec, stride 4
//   indices    triangle list, meshopt index codec version 1 (it may rotate
//              a triangle's corners; the winding is kept)
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace tessera::dataset {

constexpr std::size_t kPayloadHeaderBytes = 28;
constexpr std::uint8_t kPayloadNormals = 1u << 0;
constexpr std::uint8_t kPayloadColors = 1u << 1;
constexpr std::uint8_t kPayloadZstd = 1u << 2;
constexpr std::uint8_t kPayloadNormals16 = 1u << 3;  // normals are snorm16 octahedral (else snorm8)
constexpr std::uint8_t kKnownPayloadFlags = kPayloadNormals | kPayloadColors | kPayloadZstd | kPayloadNormals16;
// Upper bound on the decompressed body of one payload.
constexpr std::uint32_t kMaxPayloadBodyBytes = 1u << 28;

// A borrowed, read-only view of an indexed triangle mesh in world metres.
// normals and colors are null or vertex_count long. The viewed arrays must
// outlive the call they are passed to.
struct MeshView {
  const glm::dvec3* positions = nullptr;
  std::size_t vertex_count = 0;
  const glm::vec3* normals = nullptr;
  const Rgba8* colors = nullptr;
  const std::uint32_t* indices = nullptr;
  std::size_t index_count = 0;

  static MeshView of(const Mesh& m) {
    return {m.positions.data(),
            m.positions.size(),
            m.hasNormals() ? m.normals.data() : nullptr,
            m.hasColors() ? m.colors.data() : nullptr,
            m.indices.data(),
            m.indices.size()};
  }
};

// The decoded form of one payload, ready for upload: the renderer interleaves
// these into its 20-byte vertex (float offset, GL_INT_2_10_10_10_REV normal,
// RGBA8) in one pass and draws with 32-bit indices.
struct NodeGeometry {
  // Metres, relative to the node origin (NodeRecord::origin), float: the
  // renderer adds origin - eye in double (invariant 7).
  std::vector<glm::vec3> positions;
  // Unit normals packed as GL_INT_2_10_10_10_REV signed normalized x, y, z
  // (bits 0-9, 10-19, 20-29), w = 0. Empty when the dataset has no normals.
  std::vector<std::uint32_t> normals;
  std::vector<Rgba8> colors;           // empty when the dataset has no colours
  std::vector<std::uint32_t> indices;  // triangle list, each < positions.size()

  std::size_t vertexCount() const { return positions.size(); }
  std::size_t triangleCount() const { return indices.size() / 3; }
};

struct PayloadOptions {
  bool keep_normals = true;    // store normals (the input must have them)
  bool keep_colors = false;    // store colours (the input must have them)
  int normal_bits = 8;         // 8 or 16: octahedral snorm precision
  bool optimize_order = true;  // reorder for the vertex cache and fetch (better compression, same triangles)
  bool compress = true;        // zstd over the body; kept only when it saves bytes
  int zstd_level = 3;
};

struct EncodedPayload {
  std::vector<std::uint8_t> bytes;
  std::uint32_t vertex_count = 0;  // after optimization drops unreferenced vertices
  std::uint32_t triangle_count = 0;
};

// Quantization of one coordinate to the node box: q = round((p - min) /
// (max - min) * 65535), clamped to 0..65535; 0 when max - min is 0 or not
// positive. Decoding gives min + q * (max - min) / 65535, within
// (max - min) / 65535 / 2 of p.
std::uint16_t quantizeCoordinate(double p, double min, double max);
double dequantizeCoordinate(std::uint16_t q, double min, double max);

// Octahedral encoding of a unit vector into two snorm values of `bits` bits
// (8 or 16); a zero or non-finite vector encodes as +Z.
void octEncode(const glm::vec3& n, int bits, std::int32_t& x, std::int32_t& y);
// std::lround(x) for |x| < 2^31, without the call into libm (octEncode's rounding).
std::int32_t roundHalfAway(float x);
glm::vec3 octDecode(std::int32_t x, std::int32_t y, int bits);
std::uint32_t packNormal2101010(const glm::vec3& n);
glm::vec3 unpackNormal2101010(std::uint32_t packed);

// Encodes `mesh` for a node whose box is `box`. Positions must be finite and
// inside the box, within 1e-6 of its largest extent (they are clamped to it);
// indices a triangle list of at least one triangle, each < vertex_count.
// Deterministic. Returns false with a reason on bad input.
bool encodePayload(const MeshView& mesh, const Box3& box, const PayloadOptions& options, EncodedPayload& out,
                   std::string& error);

// What the hierarchy says a payload must hold.
struct PayloadExpectation {
  Box3 box;
  glm::dvec3 origin{0.0};
  std::uint32_t vertex_count = 0;
  std::uint32_t triangle_count = 0;
  bool has_normals = false;
  bool has_colors = false;
};

// Decodes untrusted payload bytes (no checksum: DatasetReader::decodeLevel
// checks that first). Safe on any input: every count and length is checked
// before anything is allocated or read. The error names the payload byte
// offset and the reason; the caller prefixes the file and node.
bool decodePayload(const std::uint8_t* data, std::size_t size, const PayloadExpectation& expect, NodeGeometry& out,
                   std::string& error);

}  // namespace tessera::dataset
