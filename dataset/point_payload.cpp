// Encoding and validating decoding of point payloads (point_payload.h).
// Cost: O(n log n) to encode (the Morton sort), O(n) to decode.
#include "dataset/point_payload.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numeric>

#include <meshoptimizer.h>

#include "common/morton.h"
#include "dataset/byte_io.h"
#include "dataset/dataset_format.h"
#include "dataset/payload_body.h"

namespace tessera::dataset {
namespace {

using detail::ByteWriter;
using detail::load;

constexpr std::size_t kPositionStride = 8, kSizeStride = 4, kNormalStride = 4, kColorStride = 4, kScalarStride = 4;
constexpr std::size_t kStreams = 5;
constexpr float kHalfMax = 65504.0f;

std::string at(std::uint64_t offset) { return "payload byte " + std::to_string(offset) + ": "; }

}  // namespace

float halfToFloat(std::uint16_t h) {
  const std::uint32_t sign = (h & 0x8000u) << 16;
  const std::uint32_t exponent = (h >> 10) & 0x1fu;
  const std::uint32_t mantissa = h & 0x3ffu;
  if (exponent == 0) {
    const float magnitude = std::ldexp(static_cast<float>(mantissa), -24);  // subnormal or zero
    return sign ? -magnitude : magnitude;
  }
  const std::uint32_t bits =
      exponent == 31 ? sign | 0x7f800000u | (mantissa << 13) : sign | ((exponent + 112) << 23) | (mantissa << 13);
  return std::bit_cast<float>(bits);
}

double pointRadiusScale(const Box3& box) {
  const glm::dvec3 e = box.max - box.min;
  const double largest = std::max({e.x, e.y, e.z});
  return (largest > 0.0 ? largest : 1.0) / 256.0;
}

bool encodePointPayload(const PointView& points, const Box3& box, const PointPayloadOptions& options,
                        EncodedPayload& out, std::string& error) {
  const std::size_t n = points.count;
  if (n == 0 || n > kMaxLevelVertices) {
    error = "a point payload holds 1.." + std::to_string(kMaxLevelVertices) + " points, not " + std::to_string(n);
    return false;
  }
  if (points.positions == nullptr || points.radii == nullptr || points.weights == nullptr ||
      (options.keep_normals && points.normals == nullptr) || (options.keep_colors && points.colors == nullptr) ||
      (options.keep_scalars && points.scalars == nullptr)) {
    error = "the points lack an attribute the dataset stores";
    return false;
  }
  const double scale = pointRadiusScale(box);
  const glm::dvec3 extent = box.max - box.min;
  const double tolerance = 1e-6 * std::max({extent.x, extent.y, extent.z}) + 1e-9;
  std::vector<std::uint16_t> q(n * 4, 0);
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order(n);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3& p = points.positions[i];
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(p[a]) || p[a] < box.min[a] - tolerance || p[a] > box.max[a] + tolerance) {
        error = "point " + std::to_string(i) + " lies outside the node box or is not finite";
        return false;
      }
      q[i * 4 + a] = quantizeCoordinate(p[a], box.min[a], box.max[a]);
    }
    const float r = points.radii[i], w = points.weights[i];
    if (!(r >= 0.0f) || !(w >= 0.0f) || !std::isfinite(r) || !std::isfinite(w) ||
        r / scale > static_cast<double>(kHalfMax) || w > kHalfMax) {
      error = "point " + std::to_string(i) + " has a radius or weight that is negative, not finite or too large";
      return false;
    }
    order[i] = {mortonCode3(q[i * 4], q[i * 4 + 1], q[i * 4 + 2]), static_cast<std::uint32_t>(i)};
  }
  std::sort(order.begin(), order.end());

  std::vector<std::uint16_t> positions(n * 4, 0), sizes(n * 2);
  std::vector<std::uint8_t> normals, colors, scalars;
  if (options.keep_normals) normals.assign(n * kNormalStride, 0);
  if (options.keep_colors) colors.resize(n * kColorStride);
  if (options.keep_scalars) scalars.resize(n * kScalarStride);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t i = order[k].second;
    std::memcpy(&positions[k * 4], &q[i * 4], 6);
    sizes[k * 2] = meshopt_quantizeHalf(static_cast<float>(points.radii[i] / scale));
    sizes[k * 2 + 1] = meshopt_quantizeHalf(points.weights[i]);
    if (options.keep_normals) {
      std::int32_t x = 0, y = 0;
      octEncode(points.normals[i], 8, x, y);
      normals[k * 4] = static_cast<std::uint8_t>(static_cast<std::int8_t>(x));
      normals[k * 4 + 1] = static_cast<std::uint8_t>(static_cast<std::int8_t>(y));
    }
    if (options.keep_colors) std::memcpy(&colors[k * 4], &points.colors[i], 4);
    if (options.keep_scalars) std::memcpy(&scalars[k * 4], &points.scalars[i], 4);
  }

  const auto encode = [&](const void* data, std::size_t stride, std::vector<std::uint8_t>& dst) {
    dst.resize(meshopt_encodeVertexBufferBound(n, stride));
    dst.resize(meshopt_encodeVertexBuffer(dst.data(), dst.size(), data, n, stride));
  };
  std::vector<std::uint8_t> streams[kStreams];
  encode(positions.data(), kPositionStride, streams[0]);
  encode(sizes.data(), kSizeStride, streams[1]);
  if (options.keep_normals) encode(normals.data(), kNormalStride, streams[2]);
  if (options.keep_colors) encode(colors.data(), kColorStride, streams[3]);
  if (options.keep_scalars) encode(scalars.data(), kScalarStride, streams[4]);
  std::vector<std::uint8_t> body;
  for (const auto& s : streams) body.insert(body.end(), s.begin(), s.end());
  if (body.size() > kMaxPayloadBodyBytes) {
    error = "encoded point payload of " + std::to_string(body.size()) + " bytes exceeds the limit";
    return false;
  }

  std::uint8_t flags = 0;
  if (options.keep_normals) flags |= kPayloadNormals;
  if (options.keep_colors) flags |= kPayloadColors;
  if (options.keep_scalars) flags |= kPayloadScalars;
  std::vector<std::uint8_t> compressed;
  if (options.compress) {
    if (!detail::compressBody(body, options.zstd_level, compressed, error)) return false;
    if (compressed.size() < body.size()) flags |= kPayloadZstd;
  }
  out.bytes.clear();
  ByteWriter w(out.bytes);
  w.put(static_cast<std::uint32_t>(n));
  w.put(flags);
  w.putZeros(3);
  for (const auto& s : streams) w.put(static_cast<std::uint32_t>(s.size()));
  w.put(std::uint32_t{0});
  const auto& kept = (flags & kPayloadZstd) ? compressed : body;
  w.putBytes(kept.data(), kept.size());
  out.vertex_count = static_cast<std::uint32_t>(n);
  out.triangle_count = 0;
  return true;
}

bool decodePointPayload(const std::uint8_t* data, std::size_t size, const PointExpectation& expect, NodePoints& out,
                        std::string& error) {
  if (size < kPointPayloadHeaderBytes) {
    error = at(size) + "point payload of " + std::to_string(size) + " bytes ends inside its " +
            std::to_string(kPointPayloadHeaderBytes) + "-byte header";
    return false;
  }
  const std::uint32_t n = load<std::uint32_t>(data, 0);
  const std::uint8_t flags = data[4];
  if (n != expect.point_count || n == 0 || n > kMaxLevelVertices) {
    error = at(0) + "point count " + std::to_string(n) + ", the hierarchy says " + std::to_string(expect.point_count);
    return false;
  }
  if (flags & ~kKnownPointPayloadFlags) {
    error = at(4) + "unknown point payload flags " + std::to_string(flags);
    return false;
  }
  const bool has[kStreams] = {true, true, (flags & kPayloadNormals) != 0, (flags & kPayloadColors) != 0,
                              (flags & kPayloadScalars) != 0};
  if (has[2] != expect.has_normals || has[3] != expect.has_colors || has[4] != expect.has_scalars) {
    error = at(4) + "payload attributes (normals " + std::to_string(has[2]) + ", colours " + std::to_string(has[3]) +
            ", scalars " + std::to_string(has[4]) + ") differ from the dataset's (normals " +
            std::to_string(expect.has_normals) + ", colours " + std::to_string(expect.has_colors) + ", scalars " +
            std::to_string(expect.has_scalars) + ")";
    return false;
  }
  if (data[5] != 0 || data[6] != 0 || data[7] != 0 || load<std::uint32_t>(data, 28) != 0) {
    error = at(data[5] != 0 || data[6] != 0 || data[7] != 0 ? 5 : 28) + "reserved bytes are not zero";
    return false;
  }
  constexpr std::size_t kStride[kStreams] = {kPositionStride, kSizeStride, kNormalStride, kColorStride, kScalarStride};
  std::uint32_t lengths[kStreams];
  std::uint64_t body_size = 0;
  for (std::size_t s = 0; s < kStreams; ++s) {
    lengths[s] = load<std::uint32_t>(data, 8 + 4 * s);
    body_size += lengths[s];
    // The vertex codec spends at least one byte per 64 points per byte of
    // stride: a stream too short for n points is refused before allocating.
    if ((lengths[s] != 0) != has[s] || (has[s] && n > 64 * (lengths[s] / kStride[s]) + 64)) {
      error = at(8 + 4 * s) + "stream " + std::to_string(s) + " of " + std::to_string(lengths[s]) +
              " bytes does not match the flags or cannot hold " + std::to_string(n) + " points";
      return false;
    }
  }
  if (body_size > kMaxPayloadBodyBytes) {
    error = at(8) + "body of " + std::to_string(body_size) + " bytes exceeds the limit of " +
            std::to_string(kMaxPayloadBodyBytes);
    return false;
  }
  std::vector<std::uint8_t> inflated;
  const std::uint8_t* body = nullptr;
  if (!detail::payloadBody(data + kPointPayloadHeaderBytes, size - kPointPayloadHeaderBytes, body_size,
                           (flags & kPayloadZstd) != 0, kPointPayloadHeaderBytes, inflated, body, error)) {
    return false;
  }
  const std::uint8_t* stream[kStreams];
  std::uint64_t offset[kStreams];
  for (std::size_t s = 0, off = 0; s < kStreams; off += lengths[s], ++s) stream[s] = body + off, offset[s] = off;
  const auto decode = [&](std::size_t s, void* dst, const char* what) {
    const int rc = meshopt_decodeVertexBuffer(dst, n, kStride[s], stream[s], lengths[s]);
    if (rc != 0) {
      error = at(kPointPayloadHeaderBytes + offset[s]) + what + " stream is malformed (meshoptimizer error " +
              std::to_string(rc) + ")";
    }
    return rc == 0;
  };

  NodePoints p;
  std::vector<std::uint16_t> q(std::size_t{n} * 4);
  if (!decode(0, q.data(), "position")) return false;
  std::vector<std::uint16_t> sizes(std::size_t{n} * 2);
  if (!decode(1, sizes.data(), "size")) return false;
  const Box3& b = expect.box;
  const double scale = pointRadiusScale(b);
  p.positions.resize(n);
  p.radii.resize(n);
  p.weights.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 x{dequantizeCoordinate(q[i * 4], b.min.x, b.max.x),
                       dequantizeCoordinate(q[i * 4 + 1], b.min.y, b.max.y),
                       dequantizeCoordinate(q[i * 4 + 2], b.min.z, b.max.z)};
    p.positions[i] = glm::vec3(x - expect.origin);
    const float r = halfToFloat(sizes[i * 2]), w = halfToFloat(sizes[i * 2 + 1]);
    // A hostile payload's NaN, infinite or negative sizes draw as nothing.
    p.radii[i] = r >= 0.0f && std::isfinite(r) ? static_cast<float>(r * scale) : 0.0f;
    p.weights[i] = w >= 0.0f && std::isfinite(w) ? w : 0.0f;
  }
  if (has[2]) {
    std::vector<std::uint8_t> raw(std::size_t{n} * kNormalStride);
    if (!decode(2, raw.data(), "normal")) return false;
    p.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const glm::vec3 normal =
          octDecode(static_cast<std::int8_t>(raw[i * 4]), static_cast<std::int8_t>(raw[i * 4 + 1]), 8);
      p.normals[i] = packNormal2101010(normal);
    }
  }
  if (has[3]) {
    p.colors.resize(n);
    if (!decode(3, p.colors.data(), "colour")) return false;
  }
  if (has[4]) {
    p.scalars.resize(n);
    if (!decode(4, p.scalars.data(), "scalar")) return false;
    for (float& s : p.scalars) {
      if (!std::isfinite(s)) s = 0.0f;
    }
  }
  out = std::move(p);
  return true;
}

}  // namespace tessera::dataset
