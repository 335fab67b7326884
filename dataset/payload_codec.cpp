// Encoding and validating decoding of one node level's payload
// (payload_codec.h, docs/dataset_format.md): positions quantized to 16 bits
// per axis in the node box, octahedral normals (Cigolle et al., "A Survey of
// Efficient Representations for Independent Unit Vectors", JCGT 2014),
// meshoptimizer's vertex and index codecs, optional zstd over the body.
// Cost: O(vertices + indices), linear in the payload size.
#include "dataset/payload_codec.h"

#include <algorithm>
#include <cmath>

#include <meshoptimizer.h>
#include <zstd.h>

#include "dataset/byte_io.h"
#include "dataset/dataset_format.h"
#include "dataset/payload_body.h"

namespace tessera::dataset {
namespace {

using detail::ByteWriter;
using detail::load;

static_assert(sizeof(Rgba8) == 4, "colours are decoded straight into Rgba8 arrays");

constexpr std::size_t kPositionStride = 8;
constexpr std::size_t kNormalStride = 4;
constexpr std::size_t kColorStride = 4;

std::string at(std::uint64_t offset) { return "payload byte " + std::to_string(offset) + ": "; }

float snormScale(int bits) { return static_cast<float>((1 << (bits - 1)) - 1); }

constexpr std::uint32_t kMaxValenceToReorder = 1024;

std::uint32_t maxValence(const std::vector<std::uint32_t>& indices, std::size_t vertex_count) {
  std::vector<std::uint32_t> valence(vertex_count, 0);
  std::uint32_t most = 0;
  for (std::uint32_t v : indices) most = std::max(most, ++valence[v]);
  return most;
}

}  // namespace

std::uint16_t quantizeCoordinate(double p, double min, double max) {
  const double extent = max - min;
  if (!(extent > 0.0)) return 0;
  const double q = std::round((p - min) / extent * 65535.0);
  return static_cast<std::uint16_t>(std::clamp(q, 0.0, 65535.0));
}

double dequantizeCoordinate(std::uint16_t q, double min, double max) {
  const double extent = max - min;
  if (!(extent > 0.0)) return min;
  return min + static_cast<double>(q) * (extent / 65535.0);
}

// std::lround for |x| < 2^31, inline (lroundf is a call into libm, once per
// normal component). From |x| = 1/2 up, x + 1/2 needs at most 25 significant
// bits, so it is exact in double and truncating it rounds half away from
// zero; under 1/2 the sum stays under 1 and both give 0.
std::int32_t roundHalfAway(float x) {
  const double d = static_cast<double>(x);
  return static_cast<std::int32_t>(d + (d >= 0.0 ? 0.5 : -0.5));
}

void octEncode(const glm::vec3& n, int bits, std::int32_t& x, std::int32_t& y) {
  const float l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  float u = 0.0f, v = 0.0f;
  if (std::isfinite(l1) && l1 > 0.0f) {
    u = n.x / l1, v = n.y / l1;
    if (n.z < 0.0f) {
      const float su = u >= 0.0f ? 1.0f : -1.0f, sv = v >= 0.0f ? 1.0f : -1.0f;
      const float nu = (1.0f - std::abs(v)) * su, nv = (1.0f - std::abs(u)) * sv;
      u = nu, v = nv;
    }
  }
  const float s = snormScale(bits);
  x = roundHalfAway(std::clamp(u, -1.0f, 1.0f) * s);
  y = roundHalfAway(std::clamp(v, -1.0f, 1.0f) * s);
}

glm::vec3 octDecode(std::int32_t x, std::int32_t y, int bits) {
  const float s = snormScale(bits);
  float u = std::max(static_cast<float>(x) / s, -1.0f), v = std::max(static_cast<float>(y) / s, -1.0f);
  const float z = 1.0f - std::abs(u) - std::abs(v);
  const float t = std::max(-z, 0.0f);
  u += u >= 0.0f ? -t : t;
  v += v >= 0.0f ? -t : t;
  const float len = std::sqrt(u * u + v * v + z * z);
  return glm::vec3(u, v, z) / len;  // len >= 1/sqrt(3): never zero
}

std::uint32_t packNormal2101010(const glm::vec3& n) {
  const auto component = [](float c) {
    const float clamped = std::isfinite(c) ? std::clamp(c, -1.0f, 1.0f) : 0.0f;
    return static_cast<std::uint32_t>(static_cast<int>(std::lround(clamped * 511.0f))) & 0x3ffu;
  };
  return component(n.x) | (component(n.y) << 10) | (component(n.z) << 20);
}

glm::vec3 unpackNormal2101010(std::uint32_t packed) {
  const auto component = [](std::uint32_t bits) {
    const int v = static_cast<int>(bits & 0x3ffu);
    return std::max(static_cast<float>(v >= 512 ? v - 1024 : v) / 511.0f, -1.0f);
  };
  return {component(packed), component(packed >> 10), component(packed >> 20)};
}

bool encodePayload(const MeshView& mesh, const Box3& box, const PayloadOptions& options, EncodedPayload& out,
                   std::string& error) {
  std::size_t n = mesh.vertex_count;
  const std::size_t index_count = mesh.index_count;
  if (n == 0 || n > kMaxLevelVertices) {
    error = "vertex count " + std::to_string(n) + " outside 1.." + std::to_string(kMaxLevelVertices);
    return false;
  }
  if (index_count == 0 || index_count % 3 != 0 || index_count / 3 > kMaxLevelTriangles) {
    error = "index count " + std::to_string(index_count) + " is not a list of 1.." +
            std::to_string(kMaxLevelTriangles) + " triangles";
    return false;
  }
  if (options.keep_normals && mesh.normals == nullptr) {
    error = "the dataset stores normals but this mesh has none";
    return false;
  }
  if (options.keep_colors && mesh.colors == nullptr) {
    error = "the dataset stores colours but this mesh has none";
    return false;
  }
  if (options.normal_bits != 8 && options.normal_bits != 16) {
    error = "normal_bits must be 8 or 16, not " + std::to_string(options.normal_bits);
    return false;
  }
  for (std::size_t i = 0; i < index_count; ++i) {
    if (mesh.indices[i] >= n) {
      error = "index " + std::to_string(i) + " is " + std::to_string(mesh.indices[i]) + ", vertex count is " +
              std::to_string(n);
      return false;
    }
  }

  // Streams, in input vertex order.
  const glm::dvec3 extent = box.max - box.min;
  const double tol = 1e-6 * std::max({extent.x, extent.y, extent.z}) + 1e-9;
  std::vector<std::uint16_t> positions(n * 4, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3& p = mesh.positions[i];
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(p[a]) || p[a] < box.min[a] - tol || p[a] > box.max[a] + tol) {
        error = "vertex " + std::to_string(i) + " has coordinate " + std::to_string(p[a]) + " on axis " + "xyz"[a] +
                ", outside the node box [" + std::to_string(box.min[a]) + ", " + std::to_string(box.max[a]) + "]";
        return false;
      }
      positions[i * 4 + a] = quantizeCoordinate(p[a], box.min[a], box.max[a]);
    }
  }
  std::vector<std::uint8_t> normals;
  if (options.keep_normals) {
    normals.assign(n * kNormalStride, 0);
    for (std::size_t i = 0; i < n; ++i) {
      std::int32_t x, y;
      octEncode(mesh.normals[i], options.normal_bits, x, y);
      if (options.normal_bits == 8) {
        normals[i * 4 + 0] = static_cast<std::uint8_t>(static_cast<std::int8_t>(x));
        normals[i * 4 + 1] = static_cast<std::uint8_t>(static_cast<std::int8_t>(y));
      } else {
        const auto x16 = static_cast<std::int16_t>(x), y16 = static_cast<std::int16_t>(y);
        std::memcpy(&normals[i * 4 + 0], &x16, 2);
        std::memcpy(&normals[i * 4 + 2], &y16, 2);
      }
    }
  }
  std::vector<Rgba8> colors;
  if (options.keep_colors) colors.assign(mesh.colors, mesh.colors + n);
  std::vector<std::uint32_t> indices(mesh.indices, mesh.indices + index_count);

  if (options.optimize_order) {
    // Triangle order for a 16-entry FIFO vertex cache: measured on the 4M
    // plant, the builder's encoding took 1.5 s of CPU against 1.9-2.1 s
    // with meshopt_optimizeVertexCache (which rescores every triangle of a
    // vertex each time one is emitted), and the dataset came out 0.3% smaller.
    // Meshes with a vertex of extreme valence (a pile of coincident
    // triangles, a million on three vertices) keep their order, as they did
    // when the rescoring made that quadratic.
    if (maxValence(indices, n) <= kMaxValenceToReorder) {
      meshopt_optimizeVertexCacheFifo(indices.data(), indices.data(), index_count, n, 16);
    }
    std::vector<std::uint32_t> remap(n);
    const std::size_t unique = meshopt_optimizeVertexFetchRemap(remap.data(), indices.data(), index_count, n);
    meshopt_remapIndexBuffer(indices.data(), indices.data(), index_count, remap.data());
    std::vector<std::uint16_t> p2(unique * 4);
    meshopt_remapVertexBuffer(p2.data(), positions.data(), n, kPositionStride, remap.data());
    positions.swap(p2);
    if (!normals.empty()) {
      std::vector<std::uint8_t> n2(unique * kNormalStride);
      meshopt_remapVertexBuffer(n2.data(), normals.data(), n, kNormalStride, remap.data());
      normals.swap(n2);
    }
    if (!colors.empty()) {
      std::vector<Rgba8> c2(unique);
      meshopt_remapVertexBuffer(c2.data(), colors.data(), n, kColorStride, remap.data());
      colors.swap(c2);
    }
    n = unique;
  }

  // Encoded streams.
  const auto encodeVertices = [&](const void* data, std::size_t stride, std::vector<std::uint8_t>& dst) {
    dst.resize(meshopt_encodeVertexBufferBound(n, stride));
    dst.resize(meshopt_encodeVertexBuffer(dst.data(), dst.size(), data, n, stride));
  };
  std::vector<std::uint8_t> pos_stream, nrm_stream, col_stream, idx_stream;
  encodeVertices(positions.data(), kPositionStride, pos_stream);
  if (!normals.empty()) encodeVertices(normals.data(), kNormalStride, nrm_stream);
  if (!colors.empty()) encodeVertices(colors.data(), kColorStride, col_stream);
  // Process-wide setting in meshoptimizer; every writer sets the same value.
  meshopt_encodeIndexVersion(1);
  idx_stream.resize(meshopt_encodeIndexBufferBound(index_count, n));
  idx_stream.resize(meshopt_encodeIndexBuffer(idx_stream.data(), idx_stream.size(), indices.data(), index_count));
  const std::uint64_t body_size = pos_stream.size() + nrm_stream.size() + col_stream.size() + idx_stream.size();
  if (body_size > kMaxPayloadBodyBytes) {
    error = "encoded payload of " + std::to_string(body_size) + " bytes exceeds the limit of " +
            std::to_string(kMaxPayloadBodyBytes);
    return false;
  }
  std::vector<std::uint8_t> body;
  body.reserve(body_size);
  for (const auto* s : {&pos_stream, &nrm_stream, &col_stream, &idx_stream})
    body.insert(body.end(), s->begin(), s->end());

  std::uint8_t flags = 0;
  if (!normals.empty()) flags |= kPayloadNormals;
  if (options.keep_normals && options.normal_bits == 16) flags |= kPayloadNormals16;
  if (!colors.empty()) flags |= kPayloadColors;
  std::vector<std::uint8_t> compressed;
  if (options.compress) {
    if (!detail::compressBody(body, options.zstd_level, compressed, error)) return false;
    if (compressed.size() < body.size()) flags |= kPayloadZstd;
  }

  out.bytes.clear();
  ByteWriter w(out.bytes);
  w.put(static_cast<std::uint32_t>(n));
  w.put(static_cast<std::uint32_t>(index_count));
  w.put(flags);
  w.putZeros(3);
  w.put(static_cast<std::uint32_t>(pos_stream.size()));
  w.put(static_cast<std::uint32_t>(nrm_stream.size()));
  w.put(static_cast<std::uint32_t>(col_stream.size()));
  w.put(static_cast<std::uint32_t>(idx_stream.size()));
  if (flags & kPayloadZstd) {
    w.putBytes(compressed.data(), compressed.size());
  } else {
    w.putBytes(body.data(), body.size());
  }
  out.vertex_count = static_cast<std::uint32_t>(n);
  out.triangle_count = static_cast<std::uint32_t>(index_count / 3);
  return true;
}

bool decodePayload(const std::uint8_t* data, std::size_t size, const PayloadExpectation& expect, NodeGeometry& out,
                   std::string& error) {
  if (size < kPayloadHeaderBytes) {
    error = at(size) + "payload of " + std::to_string(size) + " bytes ends inside its " +
            std::to_string(kPayloadHeaderBytes) + "-byte header";
    return false;
  }
  const std::uint32_t n = load<std::uint32_t>(data, 0);
  const std::uint32_t index_count = load<std::uint32_t>(data, 4);
  const std::uint8_t flags = data[8];
  if (n != expect.vertex_count || n == 0 || n > kMaxLevelVertices) {
    error = at(0) + "vertex count " + std::to_string(n) + ", the hierarchy says " + std::to_string(expect.vertex_count);
    return false;
  }
  if (index_count != std::uint64_t{expect.triangle_count} * 3 || index_count == 0 ||
      index_count / 3 > kMaxLevelTriangles) {
    error = at(4) + "index count " + std::to_string(index_count) + ", the hierarchy says " +
            std::to_string(expect.triangle_count) + " triangles";
    return false;
  }
  if (flags & ~kKnownPayloadFlags) {
    error = at(8) + "unknown payload flags " + std::to_string(flags);
    return false;
  }
  const bool has_normals = (flags & kPayloadNormals) != 0, has_colors = (flags & kPayloadColors) != 0;
  if (has_normals != expect.has_normals || has_colors != expect.has_colors ||
      (!has_normals && (flags & kPayloadNormals16))) {
    error = at(8) + "payload attributes (normals " + std::to_string(has_normals) + ", colours " +
            std::to_string(has_colors) + ") differ from the dataset's (normals " + std::to_string(expect.has_normals) +
            ", colours " + std::to_string(expect.has_colors) + ")";
    return false;
  }
  if (data[9] != 0 || data[10] != 0 || data[11] != 0) {
    error = at(9) + "reserved bytes are not zero";
    return false;
  }
  const std::uint32_t lengths[4] = {load<std::uint32_t>(data, 12), load<std::uint32_t>(data, 16),
                                    load<std::uint32_t>(data, 20), load<std::uint32_t>(data, 24)};
  if (lengths[0] == 0 || (lengths[1] != 0) != has_normals || (lengths[2] != 0) != has_colors || lengths[3] == 0) {
    error = at(12) + "stream lengths " + std::to_string(lengths[0]) + ", " + std::to_string(lengths[1]) + ", " +
            std::to_string(lengths[2]) + ", " + std::to_string(lengths[3]) + " do not match the flags";
    return false;
  }
  const std::uint64_t body_size = std::uint64_t{lengths[0]} + lengths[1] + lengths[2] + lengths[3];
  if (body_size > kMaxPayloadBodyBytes) {
    error = at(12) + "body of " + std::to_string(body_size) + " bytes exceeds the limit of " +
            std::to_string(kMaxPayloadBodyBytes);
    return false;
  }
  // Cap every count by what its stream can possibly encode before allocating:
  // the vertex codec spends at least one header byte per 64 vertices per byte
  // of stride, the index codec at least one byte per triangle.
  const auto vertexCap = [](std::uint64_t bytes, std::size_t stride) { return 64 * (bytes / stride) + 64; };
  if (n > vertexCap(lengths[0], kPositionStride) || (has_normals && n > vertexCap(lengths[1], kNormalStride)) ||
      (has_colors && n > vertexCap(lengths[2], kColorStride)) || index_count / 3 > lengths[3]) {
    error = at(12) + "streams of " + std::to_string(lengths[0]) + ", " + std::to_string(lengths[1]) + ", " +
            std::to_string(lengths[2]) + ", " + std::to_string(lengths[3]) + " bytes cannot hold " + std::to_string(n) +
            " vertices and " + std::to_string(index_count) + " indices";
    return false;
  }

  std::vector<std::uint8_t> inflated;
  const std::uint8_t* body = nullptr;
  if (!detail::payloadBody(data + kPayloadHeaderBytes, size - kPayloadHeaderBytes, body_size,
                           (flags & kPayloadZstd) != 0, kPayloadHeaderBytes, inflated, body, error)) {
    return false;
  }

  const std::uint8_t* streams[4];
  std::uint64_t stream_offset[4];
  {
    std::uint64_t off = 0;
    for (int s = 0; s < 4; ++s) streams[s] = body + off, stream_offset[s] = off, off += lengths[s];
  }
  // Offsets in messages count in the (decompressed) body after the header.
  const auto bad = [&](int s, const char* what, int code) {
    error = at(kPayloadHeaderBytes + stream_offset[s]) + what + " stream is malformed (meshoptimizer error " +
            std::to_string(code) + ")";
    return false;
  };

  NodeGeometry g;
  std::vector<std::uint16_t> q(std::size_t{n} * 4);
  if (int rc = meshopt_decodeVertexBuffer(q.data(), n, kPositionStride, streams[0], lengths[0]); rc != 0) {
    return bad(0, "position", rc);
  }
  g.positions.resize(n);
  const Box3& b = expect.box;
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 p{dequantizeCoordinate(q[i * 4 + 0], b.min.x, b.max.x),
                       dequantizeCoordinate(q[i * 4 + 1], b.min.y, b.max.y),
                       dequantizeCoordinate(q[i * 4 + 2], b.min.z, b.max.z)};
    g.positions[i] = glm::vec3(p - expect.origin);
  }
  if (has_normals) {
    std::vector<std::uint8_t> raw(std::size_t{n} * kNormalStride);
    if (int rc = meshopt_decodeVertexBuffer(raw.data(), n, kNormalStride, streams[1], lengths[1]); rc != 0) {
      return bad(1, "normal", rc);
    }
    const int bits = (flags & kPayloadNormals16) ? 16 : 8;
    g.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      std::int32_t x, y;
      if (bits == 8) {
        x = static_cast<std::int8_t>(raw[i * 4]), y = static_cast<std::int8_t>(raw[i * 4 + 1]);
      } else {
        std::int16_t x16, y16;
        std::memcpy(&x16, &raw[i * 4], 2), std::memcpy(&y16, &raw[i * 4 + 2], 2);
        x = x16, y = y16;
      }
      g.normals[i] = packNormal2101010(octDecode(x, y, bits));
    }
  }
  if (has_colors) {
    g.colors.resize(n);
    if (int rc = meshopt_decodeVertexBuffer(g.colors.data(), n, kColorStride, streams[2], lengths[2]); rc != 0) {
      return bad(2, "colour", rc);
    }
  }
  g.indices.resize(index_count);
  if (int rc = meshopt_decodeIndexBuffer(g.indices.data(), index_count, sizeof(std::uint32_t), streams[3], lengths[3]);
      rc != 0) {
    return bad(3, "index", rc);
  }
  for (std::size_t i = 0; i < index_count; ++i) {
    if (g.indices[i] >= n) {
      error = at(kPayloadHeaderBytes + stream_offset[3]) + "index " + std::to_string(i) + " is " +
              std::to_string(g.indices[i]) + ", vertex count is " + std::to_string(n);
      return false;
    }
  }
  out = std::move(g);
  return true;
}

namespace detail {

bool compressBody(const std::vector<std::uint8_t>& body, int level, std::vector<std::uint8_t>& out,
                  std::string& error) {
  out.resize(ZSTD_compressBound(body.size()));
  const std::size_t written = ZSTD_compress(out.data(), out.size(), body.data(), body.size(), level);
  if (ZSTD_isError(written)) {
    error = std::string("zstd: ") + ZSTD_getErrorName(written);
    return false;
  }
  out.resize(written);
  return true;
}

bool payloadBody(const std::uint8_t* src, std::size_t src_size, std::uint64_t body_size, bool zstd,
                 std::size_t header_bytes, std::vector<std::uint8_t>& inflated, const std::uint8_t*& body,
                 std::string& error) {
  body = src;
  if (!zstd) {
    if (src_size == body_size) return true;
    error = at(header_bytes) + "body of " + std::to_string(src_size) + " bytes, the stream lengths add up to " +
            std::to_string(body_size);
    return false;
  }
  // zstd blocks hold at most 128 KiB each behind a 3-byte header.
  if (body_size / 131072 > src_size / 3 + 1) {
    error = at(header_bytes) + "a " + std::to_string(src_size) + "-byte zstd frame cannot inflate to " +
            std::to_string(body_size) + " bytes";
    return false;
  }
  const std::size_t frame_size = ZSTD_findFrameCompressedSize(src, src_size);
  if (!ZSTD_isError(frame_size) && frame_size != src_size) {
    error =
        at(header_bytes + frame_size) + std::to_string(src_size - frame_size) + " trailing bytes after the zstd frame";
    return false;
  }
  const unsigned long long content = ZSTD_getFrameContentSize(src, src_size);
  if (content != body_size) {
    error = at(header_bytes) + "zstd frame " +
            (content == ZSTD_CONTENTSIZE_ERROR     ? std::string("is malformed")
             : content == ZSTD_CONTENTSIZE_UNKNOWN ? std::string("does not state its size")
                                                   : "holds " + std::to_string(content) + " bytes") +
            ", the streams need " + std::to_string(body_size);
    return false;
  }
  inflated.resize(body_size);
  const std::size_t got = ZSTD_decompress(inflated.data(), inflated.size(), src, src_size);
  if (ZSTD_isError(got) || got != body_size) {
    error = at(header_bytes) + "zstd: " + (ZSTD_isError(got) ? std::string(ZSTD_getErrorName(got)) : "short frame");
    return false;
  }
  body = inflated.data();
  return true;
}

}  // namespace detail

}  // namespace tessera::dataset
